#include "diagnostics/solution_checks.hpp"

#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "core/errors.hpp"

namespace statlin {

namespace {

constexpr double kFlightStdTolerance = 5e-3;  // relative, on the final standard deviations

std::string number(double x) {
  std::ostringstream s;
  s << std::setprecision(3) << x;
  return s.str();
}

void judge_flight(const Ocp& ocp, const DirectSolution& solution, SolutionChecks& c) {
  if (!c.reintegration_error.empty()) {
    c.flies = false;
    c.flight = "the law could not be re-integrated: " + c.reintegration_error;
    return;
  }
  const ProblemData& d = ocp.data();
  const int N = static_cast<int>(solution.s.size()), nx = ocp.nx();
  Eigen::VectorXd tol = d.flight_tolerance;
  if (tol.size() != nx) {
    tol.resize(nx);
    for (int i = 0; i < nx; ++i)
      tol(i) = 1e-4 * std::max(1.0, solution.z.row(i).cwiseAbs().maxCoeff());
  }
  const double* z_solver = solution.z.col(N - 1).data();
  const double* z_flown = c.reintegrated.z.col(N - 1).data();
  const Eigen::VectorXd sd_solver = ocp.covariance(z_solver).diagonal().cwiseMax(0.0).cwiseSqrt();
  const Eigen::VectorXd sd_flown = ocp.covariance(z_flown).diagonal().cwiseMax(0.0).cwiseSqrt();
  // Target components against the target (which the solver's final mean
  // meets to its constraint tolerance), the others against the solver's.
  std::vector<std::string> misses;
  const auto& names = d.state_names;
  std::vector<bool> targeted(static_cast<std::size_t>(nx), false);
  for (const TargetComponent& t : d.target) {
    targeted[static_cast<std::size_t>(t.index)] = true;
    const double miss = z_flown[t.index] - t.value;
    if (!(std::abs(miss) <= tol(t.index)))
      misses.push_back("target " + names[t.index] + " missed by " + number(miss));
  }
  for (int i = 0; i < nx; ++i) {
    const double gap = z_flown[i] - z_solver[i];
    if (!targeted[static_cast<std::size_t>(i)] && !(std::abs(gap) <= tol(i)))
      misses.push_back("final mean " + names[i] + " " + number(gap) + " from the solver's");
  }
  for (int i = 0; i < nx; ++i)
    if (sd_solver(i) > 0) {
      const double rel = sd_flown(i) / sd_solver(i) - 1;
      if (!(std::abs(rel) <= kFlightStdTolerance))
        misses.push_back("final std " + names[i] + " " + number(100 * rel) + "% from the solver's");
    }
  std::ostringstream tols;
  for (int i = 0; i < nx; ++i) tols << (i ? ", " : "") << names[i] << " " << number(tol(i));
  c.flies = misses.empty();
  if (c.flies) {
    c.flight =
        "the law re-integrated by CVODES meets the target and the solver's final mean "
        "within (" +
        tols.str() + ") and its final standard deviations within 0.5%";
    return;
  }
  std::string list;
  for (const auto& m : misses) list += (list.empty() ? "" : "; ") + m;
  c.flight = "the law re-integrated by CVODES does not land where the solver says (" + list +
             "; tolerances " + tols.str() +
             ", std 0.5%): the solver's states are not those of its law between samples (a mesh "
             "too coarse for the transcription, or a control that jumps or chatters between "
             "samples, which interpolation does not reproduce)";
}

}  // namespace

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
  judge_flight(*ocp, solution, c);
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
