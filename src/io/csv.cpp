#include "io/csv.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/errors.hpp"

namespace statlin {

namespace {
std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) cells.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}
}  // namespace

CsvTable read_csv(const std::string& path, bool allow_nan) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read file");
  CsvTable table;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (trim(line).empty()) continue;
    if (table.header.empty()) {
      table.header = split(line);
      continue;
    }
    const auto cells = split(line);
    if (cells.size() != table.header.size())
      throw InputError(path + ":" + std::to_string(lineno) + ": expected " +
                       std::to_string(table.header.size()) + " columns, got " +
                       std::to_string(cells.size()));
    std::vector<double> row;
    for (const auto& c : cells) {
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      if (c.empty() || end == nullptr || *end != '\0' ||
          !(std::isfinite(v) || (allow_nan && std::isnan(v))))
        throw InputError(path + ":" + std::to_string(lineno) + ": not a finite number: '" + c +
                         "'");
      row.push_back(v);
    }
    table.rows.push_back(std::move(row));
  }
  if (table.header.empty()) throw InputError(path + ": empty file");
  return table;
}

namespace {
std::string csv_table(const std::string* label_column, const std::vector<std::string>* labels,
                      const std::vector<std::string>& header,
                      const std::vector<std::vector<double>>& rows, int significant_digits) {
  if (significant_digits < 1 || significant_digits > 17)
    throw std::logic_error("format_csv: 1 to 17 significant digits");
  std::string out = label_column ? *label_column : "";
  for (std::size_t i = 0; i < header.size(); ++i) out += (i || label_column ? "," : "") + header[i];
  out += "\n";
  char buf[40];
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (labels) out += labels->at(r);
    const auto& row = rows[r];
    for (std::size_t i = 0; i < row.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.*g", significant_digits, row[i]);
      if (i || labels) out += ",";
      out += buf;
    }
    out += "\n";
  }
  return out;
}
}  // namespace

std::string format_csv(const std::vector<std::string>& header,
                       const std::vector<std::vector<double>>& rows, int significant_digits) {
  return csv_table(nullptr, nullptr, header, rows, significant_digits);
}

std::string format_csv(const std::string& label_column, const std::vector<std::string>& labels,
                       const std::vector<std::string>& header,
                       const std::vector<std::vector<double>>& rows, int significant_digits) {
  if (labels.size() != rows.size()) throw std::logic_error("format_csv: a label per row");
  return csv_table(&label_column, &labels, header, rows, significant_digits);
}

}  // namespace statlin
