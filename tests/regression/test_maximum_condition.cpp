// The a-posteriori maximum condition: at an extremal no sampled admissible
// control beats the computed one; a perturbed control is caught.
//
// Here the long tests; the in-process tests are in tests/unit/test_maximum_condition.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "direct/collocation.hpp"
#include "problems/registry.hpp"
#include "shooting/indirect_solver.hpp"
#include "shooting/maximum_condition.hpp"

namespace statlin::testing {
namespace {

TEST(MaximumCondition, HoldsAtExtremalsAndCatchesAPerturbedControl) {
  for (const auto& [name, overrides] :
       std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"double_integrator", {}}, {"powered_descent_open_loop_as_printed", {"eps_b=0.1"}}}) {
    const auto p = load_problem(name, overrides);
    DirectOptions d;
    d.nodes = 20;
    const DirectSolution direct = solve_collocation(p.ocp, d);
    ASSERT_TRUE(direct.summary.converged) << name;
    IndirectOptions o;
    o.output_points_per_arc = 41;
    const IndirectSolution sol = solve_indirect(p.ocp, guess_from_direct(direct), o);
    ASSERT_TRUE(sol.summary.converged) << name << ": " << sol.summary.report();
    const Hamiltonian h(p.ocp);
    const MaximumConditionCheck ok = check_maximum_condition(h, sol.extremal, 300, 41);
    EXPECT_EQ(ok.nodes, 41) << name;
    EXPECT_LE(ok.worst_gap, 1e-9 * std::max(1.0, sol.costate0.cwiseAbs().maxCoeff())) << name;
    // The same extremal with the control turned away from the maximiser.
    Extremal bad = sol.extremal;
    bad.u *= p.ocp->nu() == 2 ? -1.0 : 1.5;
    if (p.ocp->nu() == 2) bad.u.row(1) = bad.u.row(1).cwiseAbs();  // stay admissible
    const MaximumConditionCheck caught = check_maximum_condition(h, bad, 300, 41);
    EXPECT_GT(caught.worst_gap, 0.0) << name;
  }
}

}  // namespace
}  // namespace statlin::testing
