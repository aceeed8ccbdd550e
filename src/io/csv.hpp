#pragma once
// Minimal CSV: a header row of names, then rows of numbers.
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace statlin {

struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
};

// Throws InputError naming the file (and line) for anything malformed; a
// non-finite number is malformed unless `allow_nan` (then "nan" marks a value
// that does not exist, e.g. the tf of a rejected continuation step).
CsvTable read_csv(const std::string& path, bool allow_nan = false);

// The one CSV writer: a header row, then rows of numbers, each as printf's
// "%.<significant_digits>g" ("nan", "inf" for non-finite values). 17 digits
// round-trip exactly; a file whose contract has fewer keeps its own count.
std::string format_csv(const std::vector<std::string>& header,
                       const std::vector<std::vector<double>>& rows, int significant_digits = 17);

// The same with a first column of text: `label_column` in the header, then
// labels[r] before the numbers of row r.
std::string format_csv(const std::string& label_column, const std::vector<std::string>& labels,
                       const std::vector<std::string>& header,
                       const std::vector<std::vector<double>>& rows, int significant_digits = 17);

}  // namespace statlin
