// The relaxed problem (ocp/relaxed_ocp.hpp, direct/relaxation.hpp): chattering
// between two controls. Its derivatives are checked with every problem's in
// test_node_hessian.cpp; here what it means.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "direct/collocation.hpp"
#include "direct/relaxation.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"

namespace statlin {
namespace {

using testing::read_text;
using testing::run_statlin;
using testing::TempDir;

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

// `solve --relaxed` marks its files: the Monte Carlo refuses them with a
// one-line error (exit 2), --init takes their dominant control; only the
// direct method solves the relaxed problem.
TEST(Relaxation, CliMarksRelaxedSolutionsAndRefusesToSampleThem) {
  TempDir dir;
  const auto solve = run_statlin(
      {"solve", "double_integrator", "--nodes", "11", "--relaxed", "--out", dir / "r"}, dir);
  ASSERT_EQ(solve.code, 0) << solve.err;
  const auto sol = nlohmann::json::parse(read_text(dir / "r/solution.json"));
  EXPECT_EQ(sol["relaxed"], true);
  EXPECT_EQ(sol["u"][0].size(), 3u);
  const auto mc =
      run_statlin({"mc", dir / "r/solution.json", "--samples", "10", "--out", dir / "mc"}, dir);
  EXPECT_EQ(mc.code, 2);
  EXPECT_NE(mc.err.find("relaxed"), std::string::npos) << mc.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "mc/mc.json"));
  EXPECT_TRUE(sol.contains("chattering")) << sol.dump();
  const auto init = run_statlin({"solve", "double_integrator", "--nodes", "11", "--init",
                                 dir / "r/solution.json", "--out", dir / "c"},
                                dir);
  EXPECT_EQ(init.code, 0) << init.err;
  const auto indirect = run_statlin(
      {"solve", "double_integrator", "--method", "indirect", "--relaxed", "--out", dir / "i"}, dir);
  EXPECT_EQ(indirect.code, 2);
  EXPECT_NE(indirect.err.find("--relaxed"), std::string::npos) << indirect.err;
  // The chattering check needs held controls: another scheme is refused.
  const auto trapezoid = run_statlin(
      {"solve", "double_integrator", "--relaxed", "--scheme", "trapezoidal", "--out", dir / "t"},
      dir);
  EXPECT_EQ(trapezoid.code, 2);
  EXPECT_NE(trapezoid.err.find("trapezoidal-hold"), std::string::npos) << trapezoid.err;
}

}  // namespace
}  // namespace statlin
