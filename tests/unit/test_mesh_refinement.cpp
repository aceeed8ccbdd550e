// Mesh refinement of direct collocation (direct/mesh_refinement.hpp): the
// interval error estimate, the cut, a non-uniform mesh, and the refinement
// loop on the double integrator, whose optimum is known in closed form
// (x = 3t^2 - 2t^3, u = 6 - 12t on tf = 1). Problem 5's re-integration gap is
// tested in tests/regression/test_mesh_refinement.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/errors.hpp"
#include "diagnostics/solution_checks.hpp"
#include "direct/mesh_refinement.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// The exact flow of the double integrator under u = 6 - 12t, sampled on `s`:
// every interval of it has no error, whatever the mesh.
DirectSolution exact_double_integrator(const std::vector<double>& s) {
  DirectSolution d;
  d.tf = 1.0;
  d.s = s;
  const auto N = static_cast<Eigen::Index>(s.size());
  d.z.resize(2, N);
  d.u.resize(1, N);
  for (Eigen::Index k = 0; k < N; ++k) {
    const double t = s[k];
    d.z.col(k) << 3 * t * t - 2 * t * t * t, 6 * t - 6 * t * t;
    d.u(0, k) = 6 - 12 * t;
  }
  return d;
}

TEST(MeshRefinement, AnExactFlowHasNoIntervalError) {
  const auto p = load_problem("double_integrator", {});
  const DirectSolution d = exact_double_integrator({0.0, 0.1, 0.35, 0.4, 0.8, 1.0});
  const std::vector<double> e = interval_errors(p.ocp, d);
  ASSERT_EQ(e.size(), 5u);
  for (double v : e) EXPECT_LT(v, 1e-9);
}

// A node moved by delta shows in the interval that ends there, by delta over
// the component's scale max(1, max |z|), and in no other interval but the next.
TEST(MeshRefinement, AMovedNodeShowsInTheIntervalEndingThere) {
  const auto p = load_problem("double_integrator", {});
  DirectSolution d = exact_double_integrator(uniform_grid(11));
  const double delta = 1e-3;
  d.z(1, 4) += delta;  // the velocity at s = 0.4 (max |v| = 1.5)
  const std::vector<double> e = interval_errors(p.ocp, d);
  EXPECT_NEAR(e[3], delta / 1.5, 1e-9);
  for (int k = 0; k < 10; ++k)
    if (k != 3 && k != 4) EXPECT_LT(e[k], 1e-9) << "interval " << k;
  EXPECT_GT(e[4], 1e-4);  // it starts from the moved node
}

TEST(MeshRefinement, IntervalsAboveTheToleranceAreCutByTheirErrorOrder) {
  const std::vector<double> mesh = {0.0, 0.5, 0.75, 1.0};
  const std::vector<double> orders(3, 3.0);
  // 1e-3 / 1e-6: cbrt(1000) = 10 pieces, capped at 4; 9e-6: cbrt(9) = 2.08 -> 3; within: kept.
  const std::vector<double> next = refined_mesh(mesh, {1e-3, 1e-7, 9e-6}, orders, 1e-6, 4);
  const std::vector<double> expected = {0.0,  0.125,           0.25,           0.375, 0.5,
                                        0.75, 0.75 + 0.25 / 3, 0.75 + 0.5 / 3, 1.0};
  ASSERT_EQ(next.size(), expected.size());
  for (std::size_t i = 0; i < next.size(); ++i) EXPECT_DOUBLE_EQ(next[i], expected[i]);
  // A NaN error is cut as far as allowed.
  EXPECT_EQ(refined_mesh({0.0, 1.0}, {std::nan("")}, {3.0}, 1e-6, 4).size(), 5u);
}

// Collocation on a non-uniform mesh is the trapezoid on it: the double
// integrator's nodes agree with the closed form to the scheme's error.
TEST(MeshRefinement, CollocationOnANonUniformMesh) {
  const auto p = load_problem("double_integrator", {});
  DirectOptions o;
  o.mesh = {0.0, 0.05, 0.1, 0.2, 0.4, 0.45, 0.5, 0.7, 0.9, 0.95, 1.0};
  const DirectSolution d = solve_collocation(p.ocp, o);
  ASSERT_TRUE(d.summary.converged) << d.summary.termination;
  ASSERT_EQ(d.s, o.mesh);
  // The trapezoid's defects on this mesh, z' = (v, u), hold at the solution.
  for (std::size_t k = 0; k + 1 < o.mesh.size(); ++k) {
    const double h = o.mesh[k + 1] - o.mesh[k];
    EXPECT_NEAR(d.z(0, k + 1) - d.z(0, k), h / 2 * (d.z(1, k) + d.z(1, k + 1)), 1e-9) << k;
    EXPECT_NEAR(d.z(1, k + 1) - d.z(1, k), h / 2 * (d.u(0, k) + d.u(0, k + 1)), 1e-9) << k;
  }
  // The uniform mesh given node by node is the uniform mesh (to rounding:
  // its interval lengths are differences of nodes, not 1 / (N - 1)).
  DirectOptions uniform, as_mesh;
  uniform.nodes = 11;
  as_mesh.mesh = uniform_grid(11);
  const DirectSolution a = solve_collocation(p.ocp, uniform), b = solve_collocation(p.ocp, as_mesh);
  EXPECT_EQ(a.s, b.s);
  EXPECT_LT((a.z - b.z).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((a.u - b.u).cwiseAbs().maxCoeff(), 1e-12);
  // A mesh that does not increase is refused.
  o.mesh = {0.0, 0.5, 0.5, 1.0};
  EXPECT_THROW(solve_collocation(p.ocp, o), std::invalid_argument);
}

// The loop: from 5 nodes to every interval within 1e-8, and then the
// trajectory re-integrated as a whole by CVODES, and the closed form, agree
// with the nodes to about that tolerance, where the coarse mesh did not.
TEST(MeshRefinement, RefinesTheDoubleIntegratorToItsTolerance) {
  const auto p = load_problem("double_integrator", {});
  DirectOptions o;
  o.nodes = 5;
  MeshRefinementOptions r;
  r.tolerance = 1e-8;
  const RefinedSolution refined = solve_collocation_refined(p.ocp, o, r);
  ASSERT_TRUE(refined.mesh.converged) << refined.mesh.reason;
  ASSERT_GE(refined.mesh.passes.size(), 2u);
  EXPECT_EQ(refined.mesh.passes.front().nodes, 5);
  EXPECT_GT(refined.mesh.passes.front().max_error, 1e-4);
  EXPECT_LE(refined.mesh.passes.back().max_error, 1e-8);
  const DirectSolution& d = refined.solution;
  EXPECT_EQ(static_cast<int>(d.s.size()), refined.mesh.passes.back().nodes);
  // Local errors add up along the trajectory: the whole re-integration and
  // the closed form are within (intervals x tolerance) of the nodes, and the
  // coarse mesh was not.
  const double bound = (d.s.size() - 1) * r.tolerance;
  const SolutionChecks checks = check_solution(p.ocp, d);
  EXPECT_LT(checks.max_state_gap, bound);
  EXPECT_LT((d.z - exact_double_integrator(d.s).z).cwiseAbs().maxCoeff(), 4 * bound);
  DirectOptions coarse = o;
  const DirectSolution first = solve_collocation(p.ocp, coarse);
  EXPECT_GT(check_solution(p.ocp, first).max_state_gap, 100 * bound);
  std::printf("%zu nodes: re-integration gap %.3g, closed form %.3g, coarse gap %.3g\n", d.s.size(),
              checks.max_state_gap, (d.z - exact_double_integrator(d.s).z).cwiseAbs().maxCoeff(),
              check_solution(p.ocp, first).max_state_gap);
}

TEST(MeshRefinement, StopsAtMaxNodesWithTheReason) {
  const auto p = load_problem("double_integrator", {});
  DirectOptions o;
  o.nodes = 5;
  MeshRefinementOptions r;
  r.tolerance = 1e-12;
  r.max_nodes = 20;
  const RefinedSolution refined = solve_collocation_refined(p.ocp, o, r);
  EXPECT_FALSE(refined.mesh.converged);
  EXPECT_NE(refined.mesh.reason.find("--max-nodes 20"), std::string::npos) << refined.mesh.reason;
  EXPECT_LE(refined.mesh.passes.back().nodes, 20);
  r.max_nodes = 4;
  EXPECT_THROW(solve_collocation_refined(p.ocp, o, r), InputError);
  r.max_nodes = 100;
  r.tolerance = 0.0;
  EXPECT_THROW(solve_collocation_refined(p.ocp, o, r), InputError);
}

}  // namespace
}  // namespace statlin::testing
