// Direct multiple shooting (IPOPT, CVODES sensitivities) and single shooting
// (NLopt SLSQP) on one discretisation: piecewise-constant controls, exact flow.
//
// Here the in-process tests; the tests that run the statlin binary and the long tests are in
// tests/cli/test_direct_multiple_shooting.cpp and
// tests/regression/test_direct_multiple_shooting.cpp.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include "core/derivative_check.hpp"
#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "support/direct_multiple_shooting_support.hpp"

namespace statlin::testing {
namespace {

// With x'' = u from (0,0) to (1,0) in tf = 1, the best constant u_k on K
// intervals of length h minimises sum h u_k^2/2 under sum h u_k = 0 and
// sum h u_k (1 - t_k') = 1 (t_k' the midpoints): u_k = b (t_k' - 1/2) with
// b = -12/(1 - h^2), cost 6/(1 - h^2), and costate lambda1 = -b,
// lambda2 = b (t - 1/2): an O(h^2) approach to the analytic 6 and
// (12, 6 - 12 t), the exact values of the discrete problem.
TEST(MultipleShooting, DoubleIntegratorCostAndCostateConvergeAtSecondOrder) {
  const auto p = load_problem("double_integrator", {});
  const DoubleIntegrator model(p.config);
  const auto exact = model.analytic_solution(1.0);
  std::vector<double> cost_error, costate_error;
  for (int K : {10, 20}) {
    const DirectSolution sol = shoot(p, K);
    ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
    const double h = 1.0 / K;
    EXPECT_NEAR(sol.cost.total, 6.0 / (1 - h * h), 1e-6);
    cost_error.push_back(sol.cost.total - 6.0);
    double e = 0.0;
    for (int k = 0; k <= K; ++k) {
      const double t = sol.s[k];
      e = std::max(e, (sol.costate.col(k) - exact.costate(t)).cwiseAbs().maxCoeff());
      const double b = -12.0 / (1 - h * h);
      EXPECT_NEAR(sol.costate(0, k), -b, 1e-4) << "node " << k;
      EXPECT_NEAR(sol.costate(1, k), b * (t - 0.5), 1e-4) << "node " << k;
    }
    costate_error.push_back(e);
  }
  EXPECT_NEAR(cost_error[0] / cost_error[1], 4.0, 0.1);
  EXPECT_NEAR(costate_error[0] / costate_error[1], 4.0, 0.2);
  EXPECT_LT(costate_error[1], 0.04);
}

// On the double integrator (known discrete optimum, see above) the Newton
// iteration with the difference Hessian reaches the same cost as L-BFGS, in
// fewer iterations.
TEST(MultipleShooting, DifferenceHessianSolvesTheDoubleIntegrator) {
  const auto p = load_problem("double_integrator", {});
  MultipleShootingOptions o;
  o.intervals = 10;
  const DirectSolution lbfgs = solve_multiple_shooting(p.ocp, o);
  o.difference_hessian = true;
  const DirectSolution newton = solve_multiple_shooting(p.ocp, o);
  print("L-BFGS", lbfgs);
  print("difference Hessian", newton);
  ASSERT_TRUE(newton.summary.converged) << newton.summary.report();
  ASSERT_TRUE(lbfgs.summary.converged) << lbfgs.summary.report();
  const double h = 0.1;
  EXPECT_NEAR(newton.cost.total, 6.0 / (1 - h * h), 1e-6);
  EXPECT_LT(newton.summary.iterations, lbfgs.summary.iterations);
}

}  // namespace
}  // namespace statlin::testing
