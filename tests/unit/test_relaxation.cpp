// The relaxed problem (ocp/relaxed_ocp.hpp, direct/relaxation.hpp): chattering
// between two controls. Its derivatives are checked with every problem's in
// test_node_hessian.cpp; here what it means.
//
// Here the in-process tests; the tests that run the statlin binary and the long tests are in
// tests/cli/test_relaxation.cpp and tests/regression/test_relaxation.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include "direct/collocation.hpp"
#include "direct/relaxation.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// An original guess that alternates between two controls on a fine grid
// becomes, on a coarse grid, the pair of controls with the fraction of time
// spent on each; where it does not alternate, (u, u, 1/2).
TEST(Relaxation, GuessFromAChatteringControlRecoversTheMixture) {
  const auto p = load_problem("double_integrator", {});
  const RelaxedOcp relaxed(p.ocp);
  ASSERT_EQ(relaxed.nu(), 3);
  InitialGuess fine;
  const int M = 41;  // 40 intervals: 4 per coarse interval below
  fine.control_interpolation = Interpolation::piecewise_constant;
  fine.tf = 1.0;
  fine.z = Eigen::MatrixXd::Zero(p.ocp->nz(), M);
  fine.u.resize(1, M);
  for (int j = 0; j < M; ++j) {
    fine.s.push_back(static_cast<double>(j) / (M - 1));
    // First half: 3 of every 4 intervals at +2, one at -1; second half: 0.5.
    fine.u(0, j) = j < 20 ? (j % 4 == 1 ? -1.0 : 2.0) : 0.5;
  }
  const InitialGuess g = relaxed_guess(relaxed, fine, 11);
  ASSERT_EQ(g.u.cols(), 11);
  EXPECT_EQ(g.control_interpolation, Interpolation::piecewise_constant);
  for (int k = 0; k < 5; ++k) {
    // Seeds in order of appearance: the +2 control is u_a.
    EXPECT_DOUBLE_EQ(g.u(0, k), 2.0) << k;
    EXPECT_DOUBLE_EQ(g.u(1, k), -1.0) << k;
    EXPECT_DOUBLE_EQ(g.u(2, k), 0.75) << k;
  }
  for (int k = 5; k < 10; ++k) {
    EXPECT_DOUBLE_EQ(g.u(0, k), 0.5) << k;
    EXPECT_DOUBLE_EQ(g.u(1, k), 0.5) << k;
    EXPECT_DOUBLE_EQ(g.u(2, k), 0.5) << k;
  }
  EXPECT_EQ(g.u.col(10), g.u.col(9));
}

// Convex in u (l = u^2 / 2, F linear in u): chattering gains nothing (Jensen),
// so the relaxed optimum costs what the original's does, on the same grid.
TEST(Relaxation, ConvexProblemHasNoRelaxationGap) {
  const auto p = load_problem("double_integrator", {});
  DirectOptions o;
  o.nodes = 21;
  o.scheme = Scheme::trapezoidal_hold;
  const DirectSolution original = solve_collocation(p.ocp, o);
  ASSERT_TRUE(original.summary.converged);
  const auto relaxed = std::make_shared<const RelaxedOcp>(p.ocp);
  // A start that really mixes: u_a = u + 1, u_b = u - 1 at alpha = 1/2.
  InitialGuess g = relaxed_guess(*relaxed, initial_guess_from(original), o.nodes);
  g.u.row(0).array() += 1.0;
  g.u.row(1).array() -= 1.0;
  const DirectSolution r = solve_collocation(relaxed, o, &g);
  ASSERT_TRUE(r.summary.converged) << r.summary.report();
  EXPECT_NEAR(r.cost.total, original.cost.total, 1e-7 * original.cost.total);
  // Wherever both controls carry weight they coincide.
  for (int k = 0; k + 1 < o.nodes; ++k) {
    const double alpha = r.u(2, k);
    if (alpha > 1e-3 && alpha < 1 - 1e-3) {
      EXPECT_NEAR(r.u(0, k), r.u(1, k), 1e-4) << k;
    }
    const double u_mean = alpha * r.u(0, k) + (1 - alpha) * r.u(1, k);
    EXPECT_NEAR(u_mean, original.u(0, k), 1e-4) << k;
  }
}

}  // namespace
}  // namespace statlin::testing
