// Direct collocation: checked against closed-form solutions (double
// integrator), against CVODES re-integration (discretisation error at the
// scheme's order), and on the paper's open-loop descent at a coarse grid.
//
// Here the long tests; the in-process tests are in tests/unit/test_direct_collocation.cpp.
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

TEST(DirectCollocation, OpenLoopPoweredDescentAtACoarseGrid) {
  const auto p = load_problem("powered_descent_open_loop_as_printed", {});
  const auto& params = p.config;
  const double umin = params.number("umin"), umax = params.number("umax");
  const DirectSolution coarse = solve(p, 30, Scheme::trapezoidal);
  ASSERT_TRUE(coarse.summary.converged) << coarse.summary.report();
  const Eigen::VectorXd zf = coarse.z.col(coarse.z.cols() - 1);
  for (int i = 0; i < 4; ++i) EXPECT_LE(std::abs(zf(i)), 1e-6) << "target component " << i;
  for (int k = 0; k < coarse.u.cols(); ++k) {
    const double n2 = coarse.u.col(k).squaredNorm();
    EXPECT_GE(n2, umin * umin - 1e-8);
    EXPECT_LE(n2, umax * umax + 1e-8);
  }
  // The minimum-time landing at full thrust (the printed weights make the
  // covariance terms dominate, and only a shorter flight reduces them).
  EXPECT_NEAR(coarse.tf, 25.9, 0.1);
  const DirectSolution fine = solve(p, 60, Scheme::trapezoidal);
  ASSERT_TRUE(fine.summary.converged);
  EXPECT_LT(std::abs(fine.cost.total - coarse.cost.total) / std::abs(fine.cost.total), 5e-3);
  // The cost split adds up and the fuel term is -mu(tf).
  const auto& c = fine.cost;
  EXPECT_NEAR(c.total, c.fuel + c.terminal_cov + c.running_cov + c.regularization,
              1e-9 * std::abs(c.total));
  EXPECT_NEAR(c.fuel, -fine.z(4, fine.z.cols() - 1), 1e-9 * std::abs(c.fuel));
}

// The default config's reading of Problem 5 (mass std 400 kg, u_z >= 0)
// reproduces the paper's Fig. 2 numbers at a coarse grid: tf 26.4 s and final
// std (29.7 m, 58.6 m, 1.3 m/s, 5.2 m/s), here within 0.2 s and 5%.
TEST(DirectCollocation, DefaultOpenLoopReadingReproducesThePaper) {
  const auto p = load_problem("powered_descent_open_loop", {});
  const DirectSolution sol = solve(p, 40, Scheme::trapezoidal);
  ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
  EXPECT_NEAR(sol.tf, 26.4, 0.2);
  const Eigen::VectorXd zf = sol.z.col(sol.z.cols() - 1);
  const Eigen::VectorXd std = p.ocp->covariance(zf.data()).diagonal().cwiseSqrt();
  const double paper[4] = {29.7, 58.6, 1.3, 5.2};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(std(i), paper[i], 0.05 * paper[i]) << "state " << i;
  for (int i = 0; i < 4; ++i) EXPECT_LE(std::abs(zf(i)), 1e-6) << "target component " << i;
  EXPECT_GE(sol.u.row(1).minCoeff(), -1e-9);  // u_z >= 0
}

// The u_z >= 0 reading: a box bound that the solution respects and that costs
// flight time against the unconstrained minimum-time landing.
TEST(DirectCollocation, ThrustUpOnlyReadingIsABoxBound) {
  const auto free_thrust = load_problem("powered_descent_open_loop", {"thrust_up_only=false"});
  const auto up_only = load_problem("powered_descent_open_loop", {"thrust_up_only=true"});
  const DirectSolution a = solve(free_thrust, 30, Scheme::trapezoidal);
  const DirectSolution b = solve(up_only, 30, Scheme::trapezoidal);
  ASSERT_TRUE(a.summary.converged && b.summary.converged);
  EXPECT_LT(a.u.row(1).minCoeff(), -0.1);  // the free optimum thrusts downwards first
  EXPECT_GE(b.u.row(1).minCoeff(), -1e-8);
  EXPECT_GT(b.tf, a.tf + 0.2);
}

}  // namespace
}  // namespace statlin::testing
