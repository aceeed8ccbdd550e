#include "ocp/ocp.hpp"

#include "moments/packing.hpp"

namespace statlin {

void Ocp::control_hessian(const double* z, const double* u, double a, const double* mu,
                          const double* rho, double* Huu) const {
  const int n = nz() + nu();
  Eigen::MatrixXd H(n, n);
  node_hessian(z, u, a, mu, rho, H.data());
  Eigen::Map<Eigen::MatrixXd>(Huu, nu(), nu()) = H.bottomRightCorner(nu(), nu());
}

Eigen::VectorXd Ocp::initial_state() const {
  const ProblemData& d = data();
  Eigen::VectorXd z(nz());
  z.head(nx()) = d.m0;
  if (has_moments()) {
    const Eigen::MatrixXd P0 = d.P0;  // column-major; symmetric, so row-major packing is the same
    pack_upper(P0.data(), nx(), z.data() + nx());
  }
  return z;
}

Eigen::MatrixXd Ocp::export_controls(const Eigen::MatrixXd& z, const Eigen::MatrixXd& u) const {
  Eigen::MatrixXd out(u.rows(), u.cols());
  for (Eigen::Index k = 0; k < u.cols(); ++k)
    export_control(z.col(k).data(), u.col(k).data(), out.col(k).data());
  return out;
}

Eigen::MatrixXd Ocp::import_controls(const Eigen::MatrixXd& z, const Eigen::MatrixXd& u) const {
  Eigen::MatrixXd out(u.rows(), u.cols());
  for (Eigen::Index k = 0; k < u.cols(); ++k)
    import_control(z.col(k).data(), u.col(k).data(), out.col(k).data());
  return out;
}

Eigen::VectorXd Ocp::mean(const double* z) const {
  return Eigen::Map<const Eigen::VectorXd>(z, nx());
}

Eigen::MatrixXd Ocp::covariance(const double* z) const {
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(nx(), nx());
  if (has_moments()) unpack_symmetric(z + nx(), nx(), P.data());
  return P;
}

std::vector<std::string> Ocp::state_column_names() const {
  const auto& names = data().state_names;
  std::vector<std::string> cols;
  for (const auto& s : names) cols.push_back("m_" + s);
  if (has_moments())
    for (std::size_t i = 0; i < names.size(); ++i)
      for (std::size_t j = i; j < names.size(); ++j)
        cols.push_back("P_" + names[i] + "_" + names[j]);
  return cols;
}

std::vector<std::string> Ocp::control_column_names() const {
  std::vector<std::string> cols;
  for (const auto& s : data().control_names) cols.push_back(data().control_prefix + s);
  return cols;
}

}  // namespace statlin
