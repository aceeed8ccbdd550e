#include "solution/solution.hpp"

#include <algorithm>
#include <sstream>

#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"

namespace statlin {

std::string NlpSummary::report() const {
  std::ostringstream s;
  s << solver << ": " << termination << " after " << iterations << " iterations, " << wall_s
    << " s (" << function_eval_s << " s in function and derivative evaluation)\n"
    << "  objective " << objective << ", constraint violation " << constraint_violation
    << ", dual infeasibility " << dual_infeasibility;
  return s.str();
}

ControlLaw law_through_nodes(const std::vector<double>& s, const Eigen::MatrixXd& u,
                             Interpolation interpolation) {
  ControlLaw law;
  law.interpolation = interpolation;
  law.knots = s;
  law.values = interpolation == Interpolation::piecewise_constant
                   ? Eigen::MatrixXd(u.leftCols(u.cols() - 1))
                   : u;
  return law;
}

ControlLaw control_law_of(const DirectSolution& solution) {
  return law_through_nodes(solution.s, solution.u, solution.control_interpolation);
}

InitialGuess initial_guess_from(const DirectSolution& solution) {
  InitialGuess g;
  g.s = solution.s;
  g.z = solution.z;
  g.u = solution.u;
  g.tf = solution.tf;
  g.control_interpolation = solution.control_interpolation;
  return g;
}

namespace {

// The guess interval k with s_k <= s < s_{k+1} (the last one includes s = 1)
// and the position th in [0, 1] of s on it.
std::pair<int, double> guess_interval(const InitialGuess& g, double s) {
  const auto& S = g.s;
  if (S.size() < 2) return {0, 0.0};
  const int k = interval_of(S, s);
  return {k, std::clamp((s - S[k]) / (S[k + 1] - S[k]), 0.0, 1.0)};
}

}  // namespace

Eigen::VectorXd guess_state(const InitialGuess& guess, double s) {
  const auto [k, th] = guess_interval(guess, s);
  if (guess.s.size() < 2) return guess.z.col(0);
  return (1 - th) * guess.z.col(k) + th * guess.z.col(k + 1);
}

Eigen::VectorXd guess_control(const InitialGuess& guess, double s) {
  const auto [k, th] = guess_interval(guess, s);
  if (guess.s.size() < 2 || guess.control_interpolation == Interpolation::piecewise_constant)
    return guess.u.col(k);
  return (1 - th) * guess.u.col(k) + th * guess.u.col(k + 1);
}

InitialGuess default_initial_guess(std::shared_ptr<const Ocp> ocp, int points) {
  const ProblemData& d = ocp->data();
  InitialGuess g;
  g.tf = d.tf.value;
  g.s = uniform_grid(points);
  g.u = d.u_guess.replicate(1, points);
  const Eigen::VectorXd z0 = ocp->initial_state();
  try {
    CvodesIntegrator integrator(ocp);
    g.z = integrator.integrate(z0, g.tf, ControlLaw::constant(d.u_guess), g.s).z;
  } catch (const SolverError&) {
    g.z = z0.replicate(1, points);
  }
  return g;
}

CostSplit cost_split(const Ocp& ocp, double tf, const Eigen::MatrixXd& z, const Eigen::MatrixXd& u,
                     const std::vector<double>& weights) {
  CostSplit c;
  for (int p = 0; p < z.cols(); ++p) {
    const auto t = ocp.running_terms(z.col(p).data(), u.col(p).data());
    c.fuel += tf * weights[p] * t.L;
    c.running_cov += tf * weights[p] * t.trQP;
    c.regularization += tf * weights[p] * t.R;
  }
  const auto f = ocp.terminal_terms(z.col(z.cols() - 1).data());
  c.fuel += f.psi;
  c.terminal_cov = f.trQfP;
  c.total = c.fuel + c.running_cov + c.regularization + c.terminal_cov;
  return c;
}

ControlLaw exported_law(const Ocp& solver_form, const StoredSolution& stored, int refinement) {
  const Eigen::MatrixXd& z = stored.guess.z;
  const Eigen::MatrixXd& u = stored.guess.u;
  const std::vector<double>& s = stored.guess.s;
  const auto N = static_cast<Eigen::Index>(s.size());
  if (N < 2 || z.cols() != N || u.cols() != N || refinement < 2) return stored.law;
  const Eigen::MatrixXd v = solver_form.import_controls(z, u);
  if ((v - u).cwiseAbs().maxCoeff() <= 1e-14 * std::max(1.0, u.cwiseAbs().maxCoeff()))
    return stored.law;
  const bool constant = stored.law.interpolation == Interpolation::piecewise_constant;
  const Eigen::Index M = (N - 1) * refinement + 1;
  std::vector<double> knots(static_cast<std::size_t>(M));
  Eigen::MatrixXd zf(z.rows(), M), vf(v.rows(), M);
  for (Eigen::Index k = 0; k + 1 < N; ++k)
    for (int j = 0; j < refinement; ++j) {
      const double w = static_cast<double>(j) / refinement;
      const Eigen::Index i = k * refinement + j;
      knots[static_cast<std::size_t>(i)] = s[k] + w * (s[k + 1] - s[k]);
      zf.col(i) = (1 - w) * z.col(k) + w * z.col(k + 1);
      vf.col(i) = constant ? Eigen::VectorXd(v.col(k))
                           : Eigen::VectorXd((1 - w) * v.col(k) + w * v.col(k + 1));
    }
  knots.back() = 1.0;
  zf.col(M - 1) = z.col(N - 1);
  vf.col(M - 1) = constant ? v.col(N - 2) : v.col(N - 1);
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_linear;
  law.knots = std::move(knots);
  law.values = solver_form.export_controls(zf, vf);
  law.validate();
  return law;
}

}  // namespace statlin
