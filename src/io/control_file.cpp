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
  std::vector<double> t;
  Eigen::MatrixXd u(ocp.nu(), static_cast<Eigen::Index>(table.rows.size()));
  for (std::size_t k = 0; k < table.rows.size(); ++k) {
    t.push_back(table.rows[k][0]);
    for (int i = 0; i < ocp.nu(); ++i) u(i, static_cast<Eigen::Index>(k)) = table.rows[k][i + 1];
  }
  return control_from_samples(t, u, ocp, path);
}

ControlFile control_from_samples(const std::vector<double>& t, const Eigen::MatrixXd& u,
                                 const Ocp& ocp, const std::string& source) {
  const std::size_t K = t.size();
  if (u.rows() != ocp.nu() || static_cast<std::size_t>(u.cols()) != K)
    throw InputError(source + ": expected " + std::to_string(ocp.nu()) + " controls at each of " +
                     std::to_string(K) + " times");
  if (K < 2) throw InputError(source + ": needs at least two rows");
  if (!u.allFinite()) throw InputError(source + ": a control is not finite");
  if (std::abs(t[0]) > 0.0) throw InputError(source + ": the first time must be 0");
  // Row numbers as in the file: the header is line 1.
  for (std::size_t k = 1; k < K; ++k)
    if (!(t[k] > t[k - 1]) || !std::isfinite(t[k]))
      throw InputError(source + ":" + std::to_string(k + 2) + ": time grid is not increasing");
  const double tf = t.back();
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_linear;
  law.values = u;
  for (std::size_t k = 0; k < K; ++k) law.knots.push_back(t[k] / tf);
  law.knots.back() = 1.0;
  return {law, tf};
}

}  // namespace statlin
