// Direct collocation: checked against closed-form solutions (double
// integrator), against CVODES re-integration (discretisation error at the
// scheme's order), and on the paper's open-loop descent at a coarse grid.
//
// Here the in-process tests; the long tests are in tests/regression/test_direct_collocation.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "direct/collocation.hpp"
#include "io/solution_file.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "support/direct_collocation_support.hpp"

namespace statlin::testing {
namespace {

// Max over nodes of |lambda - lambda_analytic|.
double costate_error(const DirectSolution& sol, const DoubleIntegrator::Solution& exact) {
  double e = 0.0;
  for (std::size_t k = 0; k < sol.s.size(); ++k)
    e = std::max(e, (sol.costate.col(k) - exact.costate(sol.s[k] * sol.tf)).cwiseAbs().maxCoeff());
  return e;
}

TEST(DirectCollocation, TrapezoidalCostateConvergesAtSecondOrderOnTheDoubleIntegrator) {
  const auto p = load_problem("double_integrator", {});
  const DoubleIntegrator model(p.config);
  const auto exact = model.analytic_solution(1.0);
  std::vector<double> errors;
  for (int nodes : {11, 21, 41}) {
    const DirectSolution sol = solve(p, nodes, Scheme::trapezoidal);
    ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
    errors.push_back(costate_error(sol, exact));
  }
  // Halving h divides the error by ~4 (observed rates ~2.0).
  for (std::size_t i = 1; i < errors.size(); ++i) {
    const double rate = std::log2(errors[i - 1] / errors[i]);
    RecordProperty("costate_rate_" + std::to_string(i), std::to_string(rate));
    EXPECT_GT(rate, 1.8) << "costate errors " << errors[i - 1] << " -> " << errors[i];
  }
  EXPECT_LT(errors.back(), 3e-3 * 12.0);  // 0.3% of max|lambda| = 12 at N = 41
  // lambda(0) carries the sign and scale of docs/methods.md: (12, 6) for x(0)=(0,0) -> (1,0), tf=1.
  const DirectSolution fine = solve(p, 81, Scheme::trapezoidal);
  EXPECT_NEAR(fine.costate0(0), 12.0, 0.05);
  EXPECT_NEAR(fine.costate0(1), 6.0, 0.05);
}

TEST(DirectCollocation, HermiteSimpsonIsExactForTheCubicDoubleIntegratorSolution) {
  const auto p = load_problem("double_integrator", {});
  const DoubleIntegrator model(p.config);
  const auto exact = model.analytic_solution(1.0);
  const DirectSolution sol = solve(p, 11, Scheme::hermite_simpson);
  ASSERT_TRUE(sol.summary.converged);
  for (std::size_t k = 0; k < sol.s.size(); ++k) {
    const double t = sol.s[k];
    EXPECT_NEAR(sol.u(0, k), exact.control(t), 1e-7);
    EXPECT_LT((sol.z.col(k) - exact.state(t)).cwiseAbs().maxCoeff(), 1e-8);
  }
  EXPECT_NEAR(sol.cost.total, 6.0, 1e-8);  // int u^2/2 = 6 / tf^3
}

TEST(DirectCollocation, FreeFinalTimeMatchesTheClosedForm) {
  const auto p = load_problem("double_integrator", {"tf_free=true", "time_weight=1.0", "tf=1.5"});
  const DirectSolution sol = solve(p, 21, Scheme::hermite_simpson);
  ASSERT_TRUE(sol.summary.converged);
  EXPECT_NEAR(sol.tf, std::pow(18.0, 0.25), 1e-6);
  // Free tf: H(tf) = lambda.F - l = 0 along the extremal (autonomous), here at t = 0.
  const DoubleIntegrator model(p.config);
  const double u0 = sol.u(0, 0);
  const double H0 = sol.costate(1, 0) * u0 - (1.0 + 0.5 * u0 * u0);
  EXPECT_NEAR(H0, 0.0, 1e-3);
}

// The gap between the NLP states and CVODES under the NLP's own control is the
// discretisation error: O(h^2) for trapezoidal collocation.
TEST(DirectCollocation, ReintegrationGapFallsAtTheSchemeOrder) {
  const auto p = load_problem("linear_oscillator", {});
  std::vector<double> gaps;
  for (int nodes : {11, 21, 41}) {
    const DirectSolution sol = solve(p, nodes, Scheme::trapezoidal);
    ASSERT_TRUE(sol.summary.converged);
    gaps.push_back(check_solution(p.ocp, sol).max_state_gap);
  }
  for (std::size_t i = 1; i < gaps.size(); ++i) {
    const double rate = std::log2(gaps[i - 1] / gaps[i]);
    EXPECT_GT(rate, 1.7) << gaps[i - 1] << " -> " << gaps[i];
  }
}

// IPOPT reads ./ipopt.opt by default, after statlin has set its options: a
// stray file would change results depending on where statlin runs.
TEST(DirectCollocation, AnIpoptOptFileInTheWorkingDirectoryIsIgnored) {
  const auto p = load_problem("double_integrator", {"tf_free=true", "time_weight=1.0", "tf=1.5"});
  const DirectSolution reference = solve(p, 21, Scheme::trapezoidal);
  ASSERT_TRUE(reference.summary.converged);
  ASSERT_GT(reference.summary.iterations, 1);
  const auto dir = std::filesystem::temp_directory_path() / "statlin-ipopt-opt-test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "ipopt.opt") << "max_iter 1\nmumps_pivot_order 5\n";
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir);
  const DirectSolution again = solve(p, 21, Scheme::trapezoidal);
  std::filesystem::current_path(cwd);
  std::filesystem::remove_all(dir);
  EXPECT_TRUE(again.summary.converged) << again.summary.report();
  EXPECT_EQ(again.summary.iterations, reference.summary.iterations);
  EXPECT_EQ(again.tf, reference.tf);
  EXPECT_EQ((again.z - reference.z).cwiseAbs().maxCoeff(), 0.0);
}

// The cause of make paper's run-to-run differences (docs/studies/reproducibility.md):
// MUMPS' automatic ordering (ICNTL(7) = 7) picks METIS (5) on the larger
// feedback NLPs, and METIS orderings vary between runs (the same 150-node
// solve of Problem 8 took 127 to 173 IPOPT iterations). Neither may be the
// default; scripts/check-paper-reproducible.sh checks the whole paper.
TEST(DirectCollocation, TheDefaultMumpsOrderingIsARepeatableOne) {
  const int order = IpoptOptions{}.mumps_pivot_order;
  EXPECT_NE(order, 5) << "METIS orderings vary from run to run";
  EXPECT_NE(order, 7) << "MUMPS' automatic choice picks METIS on large NLPs";
}

}  // namespace
}  // namespace statlin::testing
