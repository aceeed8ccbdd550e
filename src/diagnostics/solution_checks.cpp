#include "diagnostics/solution_checks.hpp"

#include <cmath>
#include <limits>
#include <vector>

#include "core/errors.hpp"

namespace statlin {

SolutionChecks check_solution(std::shared_ptr<const Ocp> ocp, const DirectSolution& solution) {
  SolutionChecks c;
  IntegratorOptions opt;
  opt.rtol = 1e-10;
  opt.atol = 1e-10;
  CvodesIntegrator integrator(ocp, opt);
  const int N = static_cast<int>(solution.s.size()), nx = ocp->nx(), nz = ocp->nz();
  try {
    c.reintegrated = integrator.integrate(ocp->initial_state(), solution.tf,
                                          control_law_of(solution), solution.s);
  } catch (const SolverError& e) {
    c.reintegration_error = e.what();
    c.max_state_gap = std::numeric_limits<double>::infinity();
    c.final_mean_gap = Eigen::VectorXd::Constant(nx, std::numeric_limits<double>::quiet_NaN());
  }
  for (int k = 0; k < N && c.reintegration_error.empty(); ++k)
    for (int i = 0; i < nz; ++i) {
      const double a = solution.z(i, k), b = c.reintegrated.z(i, k);
      c.max_state_gap = std::max(c.max_state_gap, std::abs(a - b) / std::max(1.0, std::abs(b)));
    }
  if (c.reintegration_error.empty())
    c.final_mean_gap = solution.z.col(N - 1).head(nx) - c.reintegrated.z.col(N - 1).head(nx);
  c.error_indicator = error_indicator(*ocp, solution);
  return c;
}

double drift_jacobian_bound(const Ocp& ocp, const double* z, const double* u) {
  const int nx = ocp.nx();
  Eigen::VectorXd ue(ocp.nu());
  ocp.export_control(z, u, ue.data());
  const Eigen::VectorXd m = Eigen::Map<const Eigen::VectorXd>(z, nx);
  const Eigen::VectorXd sd = ocp.covariance(z).diagonal().cwiseMax(0.0).cwiseSqrt();
  Eigen::VectorXd x(nx), bp(nx), bm(nx);
  Eigen::MatrixXd J(nx, nx);
  double bound = 0.0;
  for (int p = -1; p < 2 * nx; ++p) {  // the centre, then m +- 3 sigma_i e_i
    x = m;
    if (p >= 0) {
      const int i = p / 2;
      if (sd(i) == 0.0) continue;
      x(i) += (p % 2 == 0 ? 3.0 : -3.0) * sd(i);
    }
    for (int j = 0; j < nx; ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(x(j)));
      const double xj = x(j);
      x(j) = xj + h;
      ocp.sde_drift(x.data(), ue.data(), bp.data());
      x(j) = xj - h;
      ocp.sde_drift(x.data(), ue.data(), bm.data());
      x(j) = xj;
      J.col(j) = (bp - bm) / (2 * h);
    }
    bound = std::max(bound, Eigen::JacobiSVD<Eigen::MatrixXd>(J).singularValues()(0));
  }
  return bound;
}

double error_indicator(const Ocp& ocp, const DirectSolution& solution) {
  const int N = static_cast<int>(solution.s.size());
  if (!ocp.has_moments() || N < 2) return 0.0;
  std::vector<double> integrand(N);
  for (int k = 0; k < N; ++k) {
    const double* z = solution.z.col(k).data();
    const Eigen::MatrixXd P = ocp.covariance(z);
    const double normP =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().cwiseAbs().maxCoeff();
    integrand[k] = drift_jacobian_bound(ocp, z, solution.u.col(k).data()) * normP;
  }
  double sum = 0.0;
  for (int k = 0; k + 1 < N; ++k)
    sum +=
        0.5 * (integrand[k] + integrand[k + 1]) * (solution.s[k + 1] - solution.s[k]) * solution.tf;
  return sum;
}

}  // namespace statlin
