// The relaxed problem (ocp/relaxed_ocp.hpp, direct/relaxation.hpp): chattering
// between two controls. Its derivatives are checked with every problem's in
// test_node_hessian.cpp; here what it means.
//
// Here the long tests; the tests that run the statlin binary and the in-process tests are in
// tests/cli/test_relaxation.cpp and tests/unit/test_relaxation.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include "direct/collocation.hpp"
#include "direct/relaxation.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// Problem 7 (eps = 0.02, held controls) on 40 nodes. Refined from the 40-node
// classical optimum found from the default start, the 150-node one (the
// paper's grid) starts a relaxed solve that ends more than 1% below that
// 40-node optimum, and the classical solve from the relaxed solution's
// dominant control (u_a where alpha >= 1/2) too: a better local minimum of
// the same NLP. A CVODES integration of the relaxed law as a chattering
// classical control (the check) agrees with the relaxed NLP, so it is not
// exploiting its grid (at 20 nodes, or from other starts at 40, relaxed
// minima were found whose exact integration has 40-50 times the NLP's
// covariance). The relaxed problem bounds the gains by 0.05 (u_a is free
// where alpha = 0); the classical solutions' stay below 6e-3.
TEST(Relaxation, EscapesALocalMinimumOfTheSaturatedFeedbackProblem) {
  const auto p = load_problem("powered_descent_saturated", {});
  DirectOptions o;
  o.scheme = Scheme::trapezoidal_hold;
  o.nodes = 40;
  const DirectSolution coarse = solve_collocation(p.ocp, o);
  ASSERT_TRUE(coarse.summary.converged) << coarse.summary.report();
  o.nodes = 150;
  const InitialGuess from_coarse = initial_guess_from(coarse);
  const DirectSolution fine = solve_collocation(p.ocp, o, &from_coarse);
  ASSERT_TRUE(fine.summary.converged) << fine.summary.report();
  const int n = p.ocp->nu();
  for (const DirectSolution* sol : {&coarse, &fine})
    ASSERT_LT(sol->u.bottomRows(n - 2).cwiseAbs().maxCoeff(), 0.05);
  o.nodes = 40;
  const auto bounded = load_problem("powered_descent_saturated", {"gain_max=0.05"});
  const auto relaxed = std::make_shared<const RelaxedOcp>(bounded.ocp);
  const InitialGuess g = relaxed_guess(*relaxed, initial_guess_from(fine), o.nodes);
  const DirectSolution r = solve_collocation(relaxed, o, &g);
  ASSERT_TRUE(r.summary.converged) << r.summary.report();
  // IPOPT's objective is the cost at the point it returns (with its bounds
  // relaxed by 1e-8, alpha went negative under costs of ~1e9 and the two
  // differed by 0.2%).
  EXPECT_NEAR(r.summary.objective, r.cost.total, 1e-9 * r.cost.total);
  EXPECT_LT(r.cost.total, coarse.cost.total * (1 - 1e-2))
      << "relaxed " << r.cost.total << ", classical " << coarse.cost.total;
  InitialGuess dominant = initial_guess_from(r);
  dominant.u.resize(n, r.u.cols());
  for (int k = 0; k < r.u.cols(); ++k)
    dominant.u.col(k) = r.u.col(k).segment(r.u(relaxed->alpha_index(), k) >= 0.5 ? 0 : n, n);
  const DirectSolution classical = solve_collocation(p.ocp, o, &dominant);
  ASSERT_TRUE(classical.summary.converged) << classical.summary.report();
  EXPECT_LT(classical.cost.total, coarse.cost.total * (1 - 1e-2))
      << "classical from the relaxed solution " << classical.cost.total;
  const ChatteringCheck c = check_chattering(*relaxed, r, 8);
  EXPECT_NEAR(c.cost.total, r.cost.total, 5e-3 * r.cost.total);
  EXPECT_LT(c.target_miss, 1.0);  // m and m/s: the 40-node grid's discretisation error
}

}  // namespace
}  // namespace statlin::testing
