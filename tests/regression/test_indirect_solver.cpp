// The indirect solver (shooting/indirect_solver.hpp): KINSOL on the shooting
// equations, checked against the double integrator's closed form (fixed and
// free tf, single and multiple shooting); recovery from residuals that cannot
// be evaluated; the NLopt fallback; and Problem 5 from a coarse direct solution.
//
// Here the long tests; the in-process tests are in tests/unit/test_indirect_solver.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "diagnostics/solution_checks.hpp"
#include "direct/collocation.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "shooting/indirect_solver.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {
namespace {

using testing::sci;

// The indirect plan as written (the extremal's samples, interpolated linearly,
// solution.json's law) flies: re-integrated by CVODES (check_solution, the
// table's "plan flown") it lands within the problem's flight tolerance.
// Problem 5 with u_z free, whose thrust turns through about 1.2 rad within
// 0.5 s: 101 uniform samples landed 11.8 m and 15.2 m off, 0.49 and 0.52 m/s.
TEST(IndirectSolver, TheWrittenPlanOfProblemFiveWithUzFreeFlies) {
  const auto p = load_problem("powered_descent_open_loop", {"thrust_up_only=false"});
  DirectOptions d;
  d.nodes = 41;
  const DirectSolution direct = solve_collocation(p.ocp, d);
  ASSERT_TRUE(direct.summary.converged) << direct.summary.report();
  const IndirectSolution sol = solve_indirect(p.ocp, guess_from_direct(direct));
  ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
  const DirectSolution written = as_direct_solution(sol);
  const SolutionChecks c = check_solution(p.ocp, written);
  EXPECT_TRUE(c.flies) << c.flight;
  IndirectOptions uniform;
  uniform.output_control_tol = 0.0;  // the uniform samples alone do not fly
  const IndirectSolution coarse = solve_indirect(p.ocp, guess_from_direct(direct), uniform);
  ASSERT_TRUE(coarse.summary.converged);
  EXPECT_FALSE(check_solution(p.ocp, as_direct_solution(coarse)).flies);
  EXPECT_GT(written.s.size(), as_direct_solution(coarse).s.size());
  ::testing::Test::RecordProperty("samples", static_cast<int>(written.s.size()));
}

// Problem 5 with the log barrier eps_b = 0.1 from collocation at N = 20: the
// direct multipliers are close enough for Newton. The solution is a strict
// maximum of H~ at every sample (1000 admissible controls each), and its tf
// and cost agree with the direct ones within the coarse grid's error.
TEST(IndirectSolver, OpenLoopDescentFromACoarseDirectSolution) {
  const auto p = load_problem("powered_descent_open_loop_as_printed", {"eps_b=0.1"});
  DirectOptions d;
  d.nodes = 20;
  const DirectSolution direct = solve_collocation(p.ocp, d);
  ASSERT_TRUE(direct.summary.converged) << direct.summary.report();
  IndirectOptions o;
  o.output_points_per_arc = 41;
  const IndirectSolution sol = solve_indirect(p.ocp, guess_from_direct(direct), o);
  ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
  EXPECT_LE(sol.summary.scaled_residual, 1e-10);
  EXPECT_LE(sol.summary.iterations, 10);
  ::testing::Test::RecordProperty("open_loop_newton_iterations", sol.summary.iterations);
  ::testing::Test::RecordProperty("open_loop_scaled_residual", sci(sol.summary.scaled_residual));
  ::testing::Test::RecordProperty("open_loop_residual", sci(sol.summary.residual));
  ::testing::Test::RecordProperty("open_loop_wall_s", sci(sol.summary.wall_s));
  ::testing::Test::RecordProperty("open_loop_tf", sci(sol.tf));
  ::testing::Test::RecordProperty("direct_N20_tf", sci(direct.tf));
  EXPECT_NEAR(sol.tf, direct.tf, 5e-3 * direct.tf);
  EXPECT_NEAR(sol.cost.total, direct.cost.total, 2e-2 * std::abs(direct.cost.total));
  const Extremal& e = sol.extremal;
  const Eigen::VectorXd zf = e.z.col(e.z.cols() - 1);
  for (int i = 0; i < 4; ++i) EXPECT_LE(std::abs(zf(i)), 1e-4) << "target component " << i;
  // H~ is constant (autonomous) and 0 (free tf) along the extremal.
  const double Hscale =
      (e.costate.cwiseAbs().transpose() * Eigen::VectorXd::Ones(e.costate.rows())).maxCoeff();
  EXPECT_LE(e.hamiltonian.cwiseAbs().maxCoeff(), 1e-8 * Hscale);

  // The maximum condition on the samples: no admissible control does better.
  const Hamiltonian h(p.ocp);
  HamiltonianData hd(*p.ocp);
  const double a = h.maximisation().norm_min, b = h.maximisation().norm_max;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  double worst_gap = -INFINITY;
  for (int k = 0; k < e.z.cols(); ++k) {
    const double* z = e.z.col(k).data();
    const double* l = e.costate.col(k).data();
    const double best = h.value(z, l, e.u.col(k).data(), hd);
    for (int j = 0; j < 1000; ++j) {
      const double r = a + (b - a) * U(rng), th = 2 * M_PI * U(rng);
      const Eigen::Vector2d u(r * std::cos(th), r * std::sin(th));
      worst_gap = std::max(worst_gap, h.value(z, l, u.data(), hd) - best);
    }
    EXPECT_GT(e.u.col(k).norm(), a);
    EXPECT_LT(e.u.col(k).norm(), b);
  }
  ::testing::Test::RecordProperty("open_loop_max_condition_worst_gap", sci(worst_gap));
  EXPECT_LE(worst_gap, 0.0);

  // Multiple shooting (3 arcs, interior nodes from the direct states and
  // multipliers) converges to the same extremal.
  IndirectOptions o3;
  o3.shooting.arcs = 3;
  o3.output_points_per_arc = 5;
  const IndirectSolution three = solve_indirect(p.ocp, guess_from_direct(direct), o3);
  ASSERT_TRUE(three.summary.converged) << three.summary.report();
  ::testing::Test::RecordProperty("open_loop_3_arcs_newton_iterations", three.summary.iterations);
  ::testing::Test::RecordProperty("open_loop_3_arcs_wall_s", sci(three.summary.wall_s));
  EXPECT_NEAR(three.tf, sol.tf, 1e-7 * sol.tf);
  EXPECT_LE((three.costate0 - sol.costate0).cwiseAbs().maxCoeff(),
            1e-6 * sol.costate0.cwiseAbs().maxCoeff());
}

}  // namespace
}  // namespace statlin::testing
