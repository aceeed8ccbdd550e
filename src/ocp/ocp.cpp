#include "ocp/ocp.hpp"

#include <string>

#include "core/errors.hpp"
#include "moments/packing.hpp"

namespace statlin {

void validate_problem_data(const Ocp& ocp) {
  const ProblemData& d = ocp.data();
  const int nx = ocp.nx(), nu = ocp.nu();
  const std::string where = "problem '" + d.name + "': data().";
  auto fail = [&](const std::string& what) { throw InputError(where + what); };
  auto vector_size = [&](const Eigen::VectorXd& v, int n, const char* name) {
    if (v.size() != n)
      fail(std::string(name) + " has " + std::to_string(v.size()) + " entries, expected " +
           std::to_string(n));
  };
  auto square = [&](const Eigen::MatrixXd& M, const char* name, const char* why) {
    if (M.rows() != nx || M.cols() != nx)
      fail(std::string(name) + " is " + std::to_string(M.rows()) + " x " +
           std::to_string(M.cols()) + ", expected nx x nx = " + std::to_string(nx) + " x " +
           std::to_string(nx) + " (" + why + ")");
  };
  vector_size(d.m0, nx, "m0");
  vector_size(d.u_lower, nu, "u_lower");
  vector_size(d.u_upper, nu, "u_upper");
  vector_size(d.u_guess, nu, "u_guess");
  if (static_cast<int>(d.state_names.size()) != nx)
    fail("state_names has " + std::to_string(d.state_names.size()) +
         " names, expected nx = " + std::to_string(nx));
  if (static_cast<int>(d.control_names.size()) != nu)
    fail("control_names has " + std::to_string(d.control_names.size()) +
         " names, expected nu = " + std::to_string(nu));
  if (d.solver_control_form && static_cast<int>(d.solver_control_form->control_names.size()) != nu)
    fail("solver_control_form has " + std::to_string(d.solver_control_form->control_names.size()) +
         " names, expected nu = " + std::to_string(nu));
  if (d.flight_tolerance.size() != 0) vector_size(d.flight_tolerance, nx, "flight_tolerance");
  if (d.control_periods.size() != 0) vector_size(d.control_periods, nu, "control_periods");
  if (!d.path_constraint_names.empty() &&
      static_cast<int>(d.path_constraint_names.size()) != ocp.nc())
    fail("path_constraint_names has " + std::to_string(d.path_constraint_names.size()) +
         " names, expected nc = " + std::to_string(ocp.nc()) + " (or none)");
  for (const TargetComponent& t : d.target)
    if (t.index < 0 || t.index >= nx)
      fail("target names state " + std::to_string(t.index) + ", outside 0.." +
           std::to_string(nx - 1));
  if (ocp.has_moments()) {
    square(d.P0, "P0", "the initial covariance");
    square(d.Q, "Q", "tr(Q P) is added to the running cost; Zero(nx, nx) for none");
    square(d.Qf, "Qf", "tr(Qf P(tf)) is added to the terminal cost; Zero(nx, nx) for none");
  }
  const int nw_max = ocp.nw_max();
  if (d.nw && (*d.nw < 0 || *d.nw > nw_max))
    fail("nw = " + std::to_string(*d.nw) + " lies outside 0..nw_max = " + std::to_string(nw_max));
  if (!ocp.has_moments()) return;
  // Monte Carlo draws increments for the first nw columns only: a nonzero
  // entry beyond them is noise the SL has and the simulation would not.
  const int nw = ocp.nw();
  Eigen::VectorXd G(static_cast<Eigen::Index>(nx) * nw_max);
  ocp.dispersion(d.m0.data(), d.u_guess.data(), G.data());
  for (int i = 0; i < nx; ++i)
    for (int w = nw; w < nw_max; ++w)
      if (G(i * nw_max + w) != 0.0)
        fail("nw = " + std::to_string(nw) + ", but G(" + std::to_string(i) + ", " +
             std::to_string(w) + ") = " + std::to_string(G(i * nw_max + w)) +
             " at (m0, u_guess) (G is row-major nx x nw_max): Monte Carlo would drop that "
             "noise; leave nw unset to use every column");
}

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
