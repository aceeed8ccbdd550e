#include "io/control_file.hpp"

#include <cmath>

#include "core/errors.hpp"
#include "io/csv.hpp"

namespace statlin {

ControlFile read_control_file(const std::string& path, const Ocp& ocp) {
  const CsvTable table = read_csv(path);
  const auto expected = ocp.control_column_names();
  std::string want = "t";
  for (const auto& c : expected) want += "," + c;
  bool ok = table.header.size() == expected.size() + 1 && table.header[0] == "t";
  for (std::size_t i = 0; ok && i < expected.size(); ++i) ok = table.header[i + 1] == expected[i];
  if (!ok) throw InputError(path + ": header must be '" + want + "'");
  if (table.rows.size() < 2) throw InputError(path + ": needs at least two rows");
  const std::size_t K = table.rows.size();
  if (std::abs(table.rows[0][0]) > 0.0) throw InputError(path + ": the first time must be 0");
  for (std::size_t k = 1; k < K; ++k)
    if (!(table.rows[k][0] > table.rows[k - 1][0]))
      throw InputError(path + ":" + std::to_string(k + 2) + ": time grid is not increasing");
  const double tf = table.rows.back()[0];
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_linear;
  law.values.resize(ocp.nu(), static_cast<Eigen::Index>(K));
  for (std::size_t k = 0; k < K; ++k) {
    law.knots.push_back(table.rows[k][0] / tf);
    for (int i = 0; i < ocp.nu(); ++i)
      law.values(i, static_cast<Eigen::Index>(k)) = table.rows[k][i + 1];
  }
  law.knots.back() = 1.0;
  return {law, tf};
}

}  // namespace statlin
