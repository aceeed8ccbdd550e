// The a-posteriori maximum condition: at an extremal no sampled admissible
// control beats the computed one; a perturbed control is caught.
//
// Here the in-process tests; the long tests are in tests/regression/test_maximum_condition.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "direct/collocation.hpp"
#include "problems/registry.hpp"
#include "shooting/indirect_solver.hpp"
#include "shooting/maximum_condition.hpp"

namespace statlin::testing {
namespace {

// A direct solution's multiplier estimates make it an approximate extremal. On
// the double integrator (x0 = 0 -> xf = (1, 0), tf = 1, l = u^2/2: u = 6 - 12 t,
// lambda = (12, 6 - 12 t), H = 18 on the extremal) the trapezoid's H approaches
// 18 and its spread 0 at second order, and so does what the maximisation
// gains from the node's control. A costate that is not the solution's is caught.
TEST(PontryaginCheck, DirectSolutionsApproachTheExtremalAtTheSchemesOrder) {
  const auto p = load_problem("double_integrator", {});
  const Hamiltonian h(p.ocp);
  auto check = [&](int nodes, double costate_factor) {
    DirectOptions d;
    d.nodes = nodes;
    const DirectSolution direct = solve_collocation(p.ocp, d);
    EXPECT_TRUE(direct.summary.converged);
    const IndirectGuess g = guess_from_direct(direct);
    Extremal e;
    e.tf = g.tf;
    e.s = g.s;
    e.z = g.z;
    e.costate = g.costate;
    e.u = g.u;
    for (int k = nodes / 2; k < nodes; ++k) e.costate.col(k) *= costate_factor;
    return check_pontryagin(h, e, 200);
  };
  const PontryaginCheck coarse = check(21, 1.0), fine = check(41, 1.0);
  for (const PontryaginCheck* r : {&coarse, &fine}) {
    ASSERT_FALSE(r->nodes.empty());
    EXPECT_EQ(r->lc_violations, 0);
    EXPECT_EQ(r->ascent_failures, 0);
    // No sampled control beats the maximiser the check found.
    EXPECT_LE(r->worst_sampled_gap, r->worst_ascent_gain + 1e-12);
    for (const PontryaginNode& n : r->nodes) {
      EXPECT_LT(n.lc_max_eigenvalue, 0.0);           // H_uu = -1
      EXPECT_GE(n.ascent_gain, -1e-12 * n.H_scale);  // a maximum, to rounding
    }
  }
  auto error_of_H = [](const PontryaginCheck& r) {
    return std::max(std::abs(r.H_max - 18.0), std::abs(r.H_min - 18.0));
  };
  EXPECT_LT(error_of_H(fine), 0.1);
  const double h_rate = error_of_H(coarse) / error_of_H(fine);
  const double spread_rate = coarse.H_spread / fine.H_spread;
  const double gain_rate = coarse.worst_ascent_gain / fine.worst_ascent_gain;
  EXPECT_GT(h_rate, 3.5);
  EXPECT_LT(h_rate, 4.5);
  EXPECT_GT(spread_rate, 3.5);
  EXPECT_LT(spread_rate, 4.5);
  EXPECT_GT(gain_rate, 3.5);
  const PontryaginCheck wrong = check(41, 1.2);
  EXPECT_GT(wrong.H_spread, 100 * fine.H_spread);
  EXPECT_GT(wrong.worst_ascent_gain, 30 * fine.worst_ascent_gain);
}

}  // namespace
}  // namespace statlin::testing
