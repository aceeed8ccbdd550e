// The trapezoid with the control held on each interval (Scheme::trapezoidal_hold):
// its solutions are the piecewise-constant controls that CVODES re-integrates
// and the Monte Carlo applies, so its states agree with the re-integration to
// the scheme's order, and on the feedback problems (where node-wise controls
// chatter between the branches of the thrust angle and the re-integrated mean
// misses the target by ~100 m at 150 nodes) the SL of the solution agrees with
// Monte Carlo on the true SDE.
//
// Here the in-process tests; the long tests are in tests/regression/test_direct_hold.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "io/solution_file.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "support/direct_hold_support.hpp"

namespace statlin::testing {
namespace {

// x'' = u with u constant on an interval: the trapezoid integrates v' = u and
// x' = v (linear in t) exactly, so the NLP states are the re-integrated ones.
TEST(TrapezoidalHold, IsExactForPiecewiseConstantControlsOnTheDoubleIntegrator) {
  const auto p = load_problem("double_integrator", {});
  const DirectSolution sol = solve_hold(p, 21);
  ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
  EXPECT_EQ(sol.scheme, "trapezoidal-hold");
  EXPECT_EQ(sol.control_interpolation, Interpolation::piecewise_constant);
  // The last node repeats the last interval's control.
  EXPECT_EQ(sol.u(0, 20), sol.u(0, 19));
  const SolutionChecks c = check_solution(p.ocp, sol);
  ASSERT_TRUE(c.reintegration_error.empty()) << c.reintegration_error;
  EXPECT_LT(c.max_state_gap, 1e-8);
  // The discrete problem is an LQ problem with its own closed form: minimise
  // sum h u_k^2 / 2 subject to sum h u_k = 0 and sum h u_k (1 - c_k) = 1
  // (c_k the interval midpoints), so u_k = alpha + beta c_k with
  // beta = -1 / sum h (c_k - 1/2)^2, alpha = -beta / 2 (-> 6 - 12 t as h -> 0).
  const int K = 20;
  const double h = 1.0 / K;
  double S = 0.0;
  for (int k = 0; k < K; ++k) S += h * std::pow((k + 0.5) * h - 0.5, 2);
  const double beta = -1.0 / S, alpha = -beta / 2;
  double cost = 0.0;
  for (int k = 0; k < K; ++k) {
    const double u = alpha + beta * (k + 0.5) * h;
    EXPECT_NEAR(sol.u(0, k), u, 1e-8) << "interval " << k;
    cost += h * u * u / 2;
  }
  EXPECT_NEAR(sol.cost.total, cost, 1e-8);
  EXPECT_GT(cost, 6.0);  // above the continuous optimum int (6 - 12 t)^2 / 2
}

// Costates from the defect multipliers keep the indirect convention (docs/methods.md
// §1) and converge to the analytic ones.
TEST(TrapezoidalHold, CostateConvergesOnTheDoubleIntegrator) {
  const auto p = load_problem("double_integrator", {});
  const DoubleIntegrator model(p.config);
  const auto exact = model.analytic_solution(1.0);
  std::vector<double> errors;
  for (int nodes : {11, 21, 41}) {
    const DirectSolution sol = solve_hold(p, nodes);
    ASSERT_TRUE(sol.summary.converged);
    double e = 0.0;
    for (std::size_t k = 0; k < sol.s.size(); ++k)
      e = std::max(e, (sol.costate.col(k) - exact.costate(sol.s[k])).cwiseAbs().maxCoeff());
    errors.push_back(e);
  }
  for (std::size_t i = 1; i < errors.size(); ++i) {
    const double rate = std::log2(errors[i - 1] / errors[i]);
    RecordProperty("costate_rate_" + std::to_string(i), std::to_string(rate));
    EXPECT_GT(rate, 1.8) << errors[i - 1] << " -> " << errors[i];  // observed 2.0
  }
  EXPECT_LT(errors.back(), 0.01 * 12.0);
}

// A held solution starts multiple shooting on its own grid at its own held
// controls (not at the average of two neighbouring ones, which on Problem 7
// put the start 1.6e3 from feasible), and the guess helpers keep a held
// control constant up to the next node.
TEST(TrapezoidalHold, MultipleShootingStartsFromTheHeldControls) {
  const auto p = load_problem("double_integrator", {});
  const int nodes = 11;
  const DirectSolution sol = solve_hold(p, nodes);
  ASSERT_TRUE(sol.summary.converged);
  const InitialGuess g = initial_guess_from(sol);
  ASSERT_EQ(g.control_interpolation, Interpolation::piecewise_constant);
  const double h = 1.0 / (nodes - 1);
  EXPECT_EQ(guess_control(g, 3.9 * h)(0), sol.u(0, 3));
  EXPECT_NE(sol.u(0, 3), sol.u(0, 4));
  InitialGuess linear = g;
  linear.control_interpolation = Interpolation::piecewise_linear;
  EXPECT_NEAR(guess_control(linear, 3.5 * h)(0), (sol.u(0, 3) + sol.u(0, 4)) / 2, 1e-14);

  MultipleShootingOptions o;
  o.intervals = nodes - 1;
  MultipleShootingNlp nlp(p.ocp, o, g);
  Eigen::VectorXd x(nlp.num_variables());
  nlp.initial_point(x.data());
  for (int k = 0; k < o.intervals; ++k) EXPECT_EQ(x(nlp.u_index(k)), sol.u(0, k)) << k;
  // The held trapezoid is exact here, so the start is feasible to rounding.
  Eigen::VectorXd gx(nlp.num_constraints());
  nlp.constraints(x.data(), gx.data());
  EXPECT_LT(gx.head(nlp.num_continuity_rows()).cwiseAbs().maxCoeff(), 1e-8);
}

}  // namespace
}  // namespace statlin::testing
