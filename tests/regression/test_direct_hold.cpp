// The trapezoid with the control held on each interval (Scheme::trapezoidal_hold):
// its solutions are the piecewise-constant controls that CVODES re-integrates
// and the Monte Carlo applies, so its states agree with the re-integration to
// the scheme's order, and on the feedback problems (where node-wise controls
// chatter between the branches of the thrust angle and the re-integrated mean
// misses the target by ~100 m at 150 nodes) the SL of the solution agrees with
// Monte Carlo on the true SDE.
//
// Here the long tests; the in-process tests are in tests/unit/test_direct_hold.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "io/solution_file.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"
#include "support/direct_hold_support.hpp"

namespace statlin::testing {
namespace {

using testing::read_text;
using testing::run_statlin;
using testing::TempDir;

// Problem 7 (default reading): the gap between the NLP's final mean and the
// re-integration of its control falls at second order when N doubles.
TEST(TrapezoidalHold, SaturatedFeedbackReintegratesAtSecondOrder) {
  const auto p = load_problem("powered_descent_saturated", {});
  const DirectSolution coarse = solve_hold(p, 20);
  ASSERT_TRUE(coarse.summary.converged) << coarse.summary.report();
  const DirectSolution fine = solve_hold(p, 39, &coarse);  // h halved
  ASSERT_TRUE(fine.summary.converged) << fine.summary.report();
  const int nx = p.ocp->nx();
  const auto gap = [&](const DirectSolution& s) {
    const SolutionChecks c = check_solution(p.ocp, s);
    EXPECT_TRUE(c.reintegration_error.empty()) << c.reintegration_error;
    return c.final_mean_gap.head(nx - 1).cwiseAbs().maxCoeff();  // y, z, vy, vz
  };
  const double g1 = gap(coarse), g2 = gap(fine);
  RecordProperty("final_mean_gap_20", std::to_string(g1));
  RecordProperty("final_mean_gap_39", std::to_string(g2));
  EXPECT_LT(g1, 2.0);  // metres: the target is met by the re-integration too
  EXPECT_GT(g1 / g2, 3.0) << g1 << " -> " << g2;
  for (const auto& t : p.ocp->data().target)
    EXPECT_LE(std::abs(fine.z(t.index, fine.z.cols() - 1) - t.value), 1e-6);
}

// Problem 8 through the command line (whose default scheme for it is the hold):
// the chance constraints at every node, the SL of the solution against 4000
// Monte Carlo samples of the true SDE with the exact saturation.
TEST(TrapezoidalHold, ChanceConstrainedSolutionAgreesWithMonteCarlo) {
  TempDir dir;
  const auto solve =
      run_statlin({"solve", "powered_descent_chance", "--nodes", "20", "--out", dir / "sol"}, dir);
  ASSERT_EQ(solve.code, 0) << solve.err;
  const auto sol = nlohmann::json::parse(read_text(dir / "sol/solution.json"));
  EXPECT_EQ(sol["scheme"], "trapezoidal-hold");
  EXPECT_EQ(sol["control_interpolation"], "piecewise-constant");
  const auto mc = run_statlin(
      {"mc", dir / "sol/solution.json", "--samples", "4000", "--seed", "7", "--out", dir / "mc"},
      dir);
  ASSERT_EQ(mc.code, 0) << mc.err;
  const auto m = nlohmann::json::parse(read_text(dir / "mc/mc.json"));
  for (int i = 0; i < 4; ++i) {
    const double nlp = sol["final_std"][i], sl = m["sl_final_std"][i];
    const double mc_std = m["final_std"][i], ci = m["final_std_ci"][i];
    // The SL moments of the applied law against the samples: a 95% half-width
    // times 2 (a 1e-4 chance of a false alarm per component).
    EXPECT_LE(std::abs(mc_std - sl), 2.0 * ci) << "state " << i;
    // The NLP's moments against the re-integrated ones: the discretisation at 20 nodes.
    EXPECT_LE(std::abs(nlp - sl), 0.05 * sl) << "state " << i;
  }
}

// The collocation's evaluations on several threads are assembled in order:
// the same bits as on one (uneven chunks with 3 threads).
TEST(TrapezoidalHold, ThreadsGiveTheSameBits) {
  const auto p = load_problem("powered_descent_chance", {});
  DirectOptions o;
  o.nodes = 12;
  o.scheme = Scheme::trapezoidal_hold;
  o.ipopt.max_iter = 60;  // converged or not, the iterates must coincide
  const DirectSolution one = solve_collocation(p.ocp, o);
  o.threads = 3;
  const DirectSolution three = solve_collocation(p.ocp, o);
  EXPECT_EQ(one.summary.iterations, three.summary.iterations);
  EXPECT_EQ(one.tf, three.tf);
  EXPECT_EQ((one.z - three.z).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((one.u - three.u).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((one.costate - three.costate).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace statlin::testing
