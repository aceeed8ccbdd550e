// The one CSV writer (io/csv.hpp): its number format is part of every CSV
// file's contract, so a writer that used its own stream settings can move onto
// it only if the bytes stay the same.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "io/csv.hpp"

namespace statlin::testing {
namespace {

const std::vector<double> kValues = {0.0,
                                     1.0,
                                     -2.5,
                                     0.1,
                                     1.0 / 3.0,
                                     6.02214076e23,
                                     -1.602176634e-19,
                                     123456789012345.0,
                                     std::numeric_limits<double>::infinity(),
                                     -std::numeric_limits<double>::infinity(),
                                     std::nan("")};

// What an std::ostream with `precision(digits)` and the default float field
// writes: the format of the hand-written CSV writers before format_csv.
std::string stream_csv(const std::vector<double>& row, int digits) {
  std::ostringstream out;
  out.precision(digits);
  out << "a";
  for (std::size_t i = 1; i < row.size(); ++i) out << ",c" << i;
  out << "\n";
  for (std::size_t i = 0; i < row.size(); ++i) out << (i ? "," : "") << row[i];
  out << "\n";
  return out.str();
}

std::vector<std::string> header_for(std::size_t columns) {
  std::vector<std::string> h{"a"};
  for (std::size_t i = 1; i < columns; ++i) h.push_back("c" + std::to_string(i));
  return h;
}

TEST(Csv, FormatMatchesAStreamOfTheSamePrecision) {
  for (int digits : {6, 12, 17}) {
    SCOPED_TRACE("digits = " + std::to_string(digits));
    EXPECT_EQ(format_csv(header_for(kValues.size()), {kValues}, digits),
              stream_csv(kValues, digits));
  }
}

TEST(Csv, DefaultIsSeventeenDigitsAndRoundTrips) {
  const std::vector<double> finite(kValues.begin(), kValues.begin() + 8);
  const std::string text = format_csv(header_for(finite.size()), {finite});
  EXPECT_EQ(text, format_csv(header_for(finite.size()), {finite}, 17));
  std::istringstream in(text.substr(text.find('\n') + 1));
  std::string cell;
  for (double v : finite) {
    ASSERT_TRUE(std::getline(in, cell, v == finite.back() ? '\n' : ','));
    EXPECT_EQ(std::strtod(cell.c_str(), nullptr), v) << cell;
  }
}

TEST(Csv, LabelColumnComesFirst) {
  EXPECT_EQ(format_csv("method", {"direct", "indirect"}, {"tf", "cost"}, {{1.5, 2}, {0.25, 3}}),
            "method,tf,cost\ndirect,1.5,2\nindirect,0.25,3\n");
  EXPECT_EQ(format_csv("method", {"direct"}, {"tf"}, {{1.0 / 3.0}}, 3),
            "method,tf\ndirect,0.333\n");
}

}  // namespace
}  // namespace statlin::testing
