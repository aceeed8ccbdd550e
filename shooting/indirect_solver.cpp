#include "shooting/indirect_solver.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <utility>

#include "core/clock.hpp"
#include "core/errors.hpp"

namespace statlin {

// ---- the indirect method ------------------------------------------------------

IndirectGuess guess_from_direct(const DirectSolution& direct) {
  IndirectGuess g;
  g.costate0 =
      direct.costate0.size() > 0 ? direct.costate0 : Eigen::VectorXd(direct.costate.col(0));
  g.tf = direct.tf;
  g.s = direct.s;
  g.z = direct.z;
  g.costate = direct.costate;
  g.u = direct.u;
  return g;
}

namespace {

// Quadrature weights (sum 1) for the extremal's uniform samples: Simpson on
// each arc when it has an odd number of them, the trapezoidal rule otherwise;
// the samples added to resolve u* for output (Extremal::added) weigh 0.
std::vector<double> extremal_weights(const Extremal& e) {
  std::vector<double> w(e.s.size(), 0.0);
  std::vector<std::size_t> uniform;
  for (std::size_t i = 0; i < e.s.size(); ++i)
    if (e.added.empty() || !e.added[i]) uniform.push_back(i);
  std::size_t begin = 0;
  while (begin < uniform.size()) {
    std::size_t end = begin;
    while (end + 1 < uniform.size() && e.arc[uniform[end + 1]] == e.arc[uniform[begin]]) ++end;
    const std::size_t m = end - begin;  // intervals
    const double h = m > 0 ? (e.s[uniform[end]] - e.s[uniform[begin]]) / m : 0.0;
    for (std::size_t i = 0; i <= m; ++i) {
      double c;
      if (m % 2 == 0 && m > 0)
        c = (i == 0 || i == m) ? 1.0 / 3 : (i % 2 == 1 ? 4.0 / 3 : 2.0 / 3);
      else
        c = (i == 0 || i == m) ? 0.5 : 1.0;
      w[uniform[begin + i]] = c * h;
    }
    begin = end + 1;
  }
  return w;
}

}  // namespace

IndirectSolution solve_indirect(std::shared_ptr<const Ocp> ocp, const IndirectGuess& guess,
                                const IndirectOptions& options) {
  const auto t0 = Clock::now();
  ShootingFunction shooting(ocp, options.shooting);
  const int nz = ocp->nz();
  if (guess.costate0.size() != nz && guess.unknowns.size() != shooting.size())
    throw InputError("initial costate: expected " + std::to_string(nz) + " values, got " +
                     std::to_string(guess.costate0.size()));
  const double tf0 = std::isnan(guess.tf) ? ocp->data().tf.value : guess.tf;
  if (guess.u.size() > 0) shooting.set_control_guess(guess.s, guess.u);
  const bool trajectory = !guess.s.empty() && guess.z.cols() == static_cast<int>(guess.s.size()) &&
                          guess.costate.cols() == guess.z.cols() && guess.costate.allFinite();
  Eigen::VectorXd x0;
  if (guess.unknowns.size() == shooting.size())
    x0 = guess.unknowns;
  else if (shooting.arcs() > 1 && trajectory)
    x0 = shooting.unknowns(guess.costate0, tf0, guess.s, guess.z, guess.costate);
  else
    x0 = shooting.unknowns(guess.costate0, tf0);
  shooting.set_typical_magnitudes(x0);

  ShootingSystem system(shooting);
  // Clamped: beyond ~9e9 s the cast to nanoseconds would overflow.
  const double wall_s = std::min(options.newton.max_wall_s, 1e7);
  shooting.set_deadline(
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wall_s)));
  NewtonOptions newton = options.newton;
  // Where the maximisation restarts (several maxima of H~), the search for
  // them costs most of S, and S with its Jacobian ~1.2x S alone.
  if (options.shooting.branch_switching && shooting.hamiltonian().has_restarts())
    newton.jacobian_with_every_residual = true;
  NewtonResult r = solve_nonlinear_system(system, x0, newton);
  if (!r.summary.converged && options.refine_integration && r.residual.size() == x0.size() &&
      r.summary.scaled_residual <= 1e3 * options.newton.tolerance) {
    // Same metric (scalings) as the first solve, so that the tolerance means the same.
    const double rtol = options.shooting.rtol / 100, atol = options.shooting.atol / 100;
    shooting.set_tolerances(rtol, atol);
    NewtonOptions polish = newton;
    polish.unknown_scale = r.unknown_scale;
    polish.equation_scale = r.equation_scale;
    polish.nlopt_fallback = false;
    NewtonResult p = solve_nonlinear_system(system, r.x, polish);
    NewtonSummary& a = r.summary;
    const NewtonSummary& b = p.summary;
    a.converged = b.converged;
    std::ostringstream at;
    at << "; polished at rtol " << rtol << ": ";
    a.termination += at.str() + b.termination;
    a.iterations += b.iterations;
    a.kinsol_runs += b.kinsol_runs;
    a.residual_evaluations += b.residual_evaluations;
    a.jacobian_evaluations += b.jacobian_evaluations;
    a.recoverable_failures += b.recoverable_failures;
    a.residual_history.insert(a.residual_history.end(), b.residual_history.begin(),
                              b.residual_history.end());
    if (b.scaled_residual <= a.scaled_residual || b.converged) {
      a.residual = b.residual;
      a.scaled_residual = b.scaled_residual;
      a.worst_equation = b.worst_equation;
      a.worst_equation_name = b.worst_equation_name;
      r.x = p.x;
      r.residual = p.residual;
    }
    if (!b.last_failure.empty()) a.last_failure = b.last_failure;
    a.evaluation_s += b.evaluation_s;
  }

  IndirectSolution sol;
  sol.unknowns = r.x;
  sol.residual = r.residual;
  sol.costate0 = shooting.costate0(r.x);
  sol.tf = shooting.tf(r.x);
  sol.unknown_names = shooting.unknown_names();
  sol.equation_names = shooting.equation_names();
  sol.summary = std::move(r.summary);
  // The final extremal gets a budget of its own (a quarter of the limit, at
  // least 10 s): an iterate stopped by the limit is still written out.
  shooting.set_deadline(Clock::now() +
                        std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(std::max(10.0, 0.25 * wall_s))));
  try {
    sol.extremal =
        shooting.extremal(r.x, options.output_points_per_arc, options.output_control_tol);
    sol.cost =
        cost_split(*ocp, sol.tf, sol.extremal.z, sol.extremal.u, extremal_weights(sol.extremal));
  } catch (const SolverError& e) {
    sol.summary.last_failure = std::string("the final extremal: ") + e.what();
  }
  sol.summary.wall_s = seconds_since(t0);
  return sol;
}

DirectSolution as_direct_solution(const IndirectSolution& is) {
  DirectSolution d;
  d.method = "indirect";
  d.scheme = "shooting";
  d.tf = is.tf;
  d.cost = is.cost;
  d.control_interpolation = Interpolation::piecewise_linear;
  const Extremal& e = is.extremal;
  // An interior node is sampled twice, at the end of one arc and the start of
  // the next. One sample is kept where the two controls agree; where they do
  // not (the next arc starts on another representative of the thrust angle,
  // 2 pi apart, or on another maximum of H) both, the second 1e-9 later, so
  // that interpolating the samples does not sweep the control between them
  // over a whole interval (Problem 7's plan then missed its target by meters).
  constexpr double kSecondSide = 1e-9;  // normalised time
  std::vector<int> keep;
  std::vector<double> s_kept;
  for (int k = 0; k < static_cast<int>(e.s.size()); ++k) {
    if (keep.empty() || e.s[k] > s_kept.back()) {
      keep.push_back(k);
      s_kept.push_back(e.s[k]);
      continue;
    }
    const Eigen::VectorXd du = e.u.col(k) - e.u.col(keep.back());
    const double scale = std::max(1.0, e.u.col(k).cwiseAbs().maxCoeff());
    const bool next_later =
        k + 1 >= static_cast<int>(e.s.size()) || e.s[k + 1] > s_kept.back() + 2 * kSecondSide;
    if (du.cwiseAbs().maxCoeff() > 1e-9 * scale && next_later) {
      keep.push_back(k);
      s_kept.push_back(s_kept.back() + kSecondSide);
    }
  }
  const auto n = static_cast<Eigen::Index>(keep.size());
  d.z.resize(e.z.rows(), n);
  d.u.resize(e.u.rows(), n);
  d.costate.resize(e.costate.rows(), n);
  for (Eigen::Index k = 0; k < n; ++k) {
    d.s.push_back(s_kept[k]);
    d.z.col(k) = e.z.col(keep[k]);
    d.u.col(k) = e.u.col(keep[k]);
    d.costate.col(k) = e.costate.col(keep[k]);
  }
  d.costate0 = is.costate0;
  d.summary.solver = is.summary.solver;
  // Without an extremal there is no solution to use, whatever Newton said.
  d.summary.converged = is.summary.converged && !e.s.empty();
  d.summary.termination = is.summary.termination;
  // The report prints "<solver>: <termination>"; do not say the solver twice.
  const std::string prefix = is.summary.solver + ": ";
  if (d.summary.termination.rfind(prefix, 0) == 0)
    d.summary.termination = d.summary.termination.substr(prefix.size());
  if (e.s.empty() && !is.summary.last_failure.empty())
    d.summary.termination += "; " + is.summary.last_failure;
  if (!is.summary.converged && !is.summary.worst_equation_name.empty())
    d.summary.termination += "; worst equation: " + is.summary.worst_equation_name;
  d.summary.iterations = is.summary.iterations;
  d.summary.wall_s = is.summary.wall_s;
  d.summary.function_eval_s = is.summary.evaluation_s;
  d.summary.objective = is.cost.total;
  d.summary.constraint_violation = is.summary.residual;
  d.summary.dual_infeasibility = 0.0;
  return d;
}

}  // namespace statlin
