// Mesh refinement on Problem 5 (direct/mesh_refinement.hpp): the thrust
// direction of its optimum reverses inside single intervals, where a linear
// interpolation of the node values passes through a small thrust, so the plan
// re-integrated by CVODES misses the landing target by metres on a uniform
// mesh (7.7 m in z at 150 nodes). Refined, it lands within the tolerances a
// flown plan must meet (issue: plans that fly): 0.1 m, 0.01 m/s, 1 kg.
//
// Here the long test; the in-process tests are in tests/unit/test_mesh_refinement.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "diagnostics/solution_checks.hpp"
#include "direct/mesh_refinement.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// The largest landing misses of a re-integrated plan: position, velocity, mass.
struct Miss {
  double position = 0, velocity = 0, mass = 0;
};
Miss landing_miss(const SolutionChecks& c) {
  const Eigen::VectorXd g = c.final_mean_gap.cwiseAbs();  // y, z, vy, vz, mu
  return {std::max(g(0), g(1)), std::max(g(2), g(3)), g(4)};
}

TEST(MeshRefinement, ProblemFiveFliesWhereAUniformMeshOfTheSameSizeDoesNot) {
  const auto p = load_problem("powered_descent_open_loop", {});
  DirectOptions o;
  o.nodes = 40;
  MeshRefinementOptions r;
  r.tolerance = 1e-6;
  const RefinedSolution refined = solve_collocation_refined(p.ocp, o, r);
  ASSERT_TRUE(refined.mesh.converged) << refined.mesh.reason;
  const int nodes = static_cast<int>(refined.solution.s.size());
  const SolutionChecks checks = check_solution(p.ocp, refined.solution);
  ASSERT_TRUE(checks.reintegration_error.empty()) << checks.reintegration_error;
  const Miss flown = landing_miss(checks);
  EXPECT_LT(flown.position, 0.1);
  EXPECT_LT(flown.velocity, 0.01);
  EXPECT_LT(flown.mass, 1.0);

  DirectOptions uniform;
  uniform.nodes = nodes;
  const DirectSolution same_size = solve_collocation(p.ocp, uniform);
  ASSERT_TRUE(same_size.summary.converged) << same_size.summary.report();
  const Miss missed = landing_miss(check_solution(p.ocp, same_size));
  EXPECT_GT(missed.position, 0.1);
  std::printf(
      "refined: %d nodes in %zu passes, misses %.3g m, %.3g m/s, %.3g kg; uniform on %d "
      "nodes: %.3g m, %.3g m/s, %.3g kg\n",
      nodes, refined.mesh.passes.size(), flown.position, flown.velocity, flown.mass, nodes,
      missed.position, missed.velocity, missed.mass);
}

}  // namespace
}  // namespace statlin::testing
