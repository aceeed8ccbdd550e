// The continuation driver: paths checked against closed forms, against
// independent solves, and through the `continue` command's files.
//
// Here the long tests; the tests that run the statlin binary and the in-process tests are in
// tests/cli/test_continuation.cpp and tests/unit/test_continuation.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "continuation/continuation.hpp"
#include "core/errors.hpp"
#include "io/csv.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {

TEST(Continuation, TangentAgreesWithDifferencesOfSolvedPointsOnProblem5) {
  // The barrier weight of the open-loop descent (printed data): the tangent
  // -S_Y^-1 S_theta against the central difference of two converged solves.
  const OcpAt at = [](double eps_b) {
    char v[64];
    std::snprintf(v, sizeof v, "eps_b=%.17g", eps_b);
    return load_problem("powered_descent_open_loop_as_printed", {v}).ocp;
  };
  const auto direct = solve_collocation(at(1e7), [] {
    DirectOptions d;
    d.nodes = 41;
    return d;
  }());
  ASSERT_TRUE(direct.summary.converged);
  const PathPoint p = indirect_start(at, 1e7, guess_from_direct(direct), IndirectOptions{});
  const double h = 1e4;
  const Eigen::VectorXd dy = indirect_tangent(at, p, IndirectOptions{}, h);
  IndirectGuess g;
  g.unknowns = p.unknowns;
  g.s = p.solution.s;
  g.u = p.solution.u;
  const PathPoint lo = indirect_start(at, 1e7 - h, g, IndirectOptions{});
  const PathPoint hi = indirect_start(at, 1e7 + h, g, IndirectOptions{});
  const Eigen::VectorXd fd = (hi.unknowns - lo.unknowns) / (2 * h);
  const double scale = fd.cwiseAbs().maxCoeff();
  ASSERT_GT(scale, 0.0);
  EXPECT_LT((dy - fd).cwiseAbs().maxCoeff(), 1e-3 * scale);
  // tf grows with the barrier weight (the thrust is pushed off its maximum).
  EXPECT_GT(dy(dy.size() - 1), 0.0);
}

TEST(Continuation, DirectPathAgreesWithAColdSolveAtItsEnd) {
  const OcpAt at = [](double s) {
    char v[64];
    std::snprintf(v, sizeof v, "sigma_scale=%.17g", s);
    return load_problem("powered_descent_open_loop_as_printed", {v}).ocp;
  };
  ContinuationOptions o;
  o.method = ContinuationMethod::direct;
  o.direct.nodes = 21;
  o.from = 1.0;
  o.to = 3.0;
  o.first_step = 1.0;
  const PathPoint start = direct_start(at, 1.0, nullptr, o.direct);
  std::optional<PathPoint> last;
  const auto r = continue_solution(at, start, o, [&](const PathStep& s) {
    if (s.point != nullptr) last = *s.point;
  });
  ASSERT_TRUE(r.completed) << r.reason;
  ASSERT_TRUE(last);
  EXPECT_EQ(last->value, 3.0);
  const DirectSolution cold = solve_collocation(at(3.0), o.direct);
  ASSERT_TRUE(cold.summary.converged);
  EXPECT_NEAR(last->solution.tf, cold.tf, 1e-6 * cold.tf);
  EXPECT_NEAR(last->solution.cost.total, cold.cost.total, 1e-6 * std::abs(cold.cost.total));
  // More noise, more final dispersion.
  EXPECT_GT(last->solution.cost.terminal_cov, start.solution.cost.terminal_cov);
}

// ---- the paper problems' paths at coarse settings -------------------------------

OcpAt problem_at(const std::string& problem, const std::string& key) {
  return [problem, key](double v) {
    char a[96];
    std::snprintf(a, sizeof a, "%s=%.17g", key.c_str(), v);
    return load_problem(problem, {a}).ocp;
  };
}

// The path's last point is a solution of the problem at `to` (not of a
// neighbour): a solve started there stops at once at the same cost.
void expect_end_is_a_solution(const OcpAt& at, const PathPoint& end, const DirectOptions& d) {
  const InitialGuess g = initial_guess_from(end.solution);
  DirectOptions o = d;
  o.warm_start = end.solution.nlp;
  const DirectSolution again = solve_collocation(at(end.value), o, &g);
  ASSERT_TRUE(again.summary.converged);
  EXPECT_LE(again.summary.iterations, 5);
  EXPECT_NEAR(again.cost.total, end.solution.cost.total, 1e-7 * std::abs(end.solution.cost.total));
}

struct DirectPath {
  ContinuationResult result;
  std::vector<PathPoint> points;
};
DirectPath direct_path(const OcpAt& at, double from, double to, int nodes, double first_step,
                       bool geometric) {
  ContinuationOptions o;
  o.method = ContinuationMethod::direct;
  o.direct.nodes = nodes;
  o.from = from;
  o.to = to;
  o.geometric = geometric;
  o.first_step = first_step;
  DirectPath p;
  const PathPoint start = direct_start(at, from, nullptr, o.direct);
  p.result = continue_solution(at, start, o, [&](const PathStep& s) {
    if (s.point != nullptr) p.points.push_back(*s.point);
  });
  return p;
}

TEST(ContinuationPaths, Problem7SaturationSmoothingDownTo0005) {
  const OcpAt at = problem_at("powered_descent_saturated", "eps");
  const DirectPath p = direct_path(at, 0.5, 0.005, 12, 0.0, true);
  ASSERT_TRUE(p.result.completed) << p.result.reason;
  ASSERT_GE(p.points.size(), 3u);
  EXPECT_EQ(p.points.back().value, 0.005);
  DirectOptions d;
  d.nodes = 12;
  expect_end_is_a_solution(at, p.points.back(), d);
}

TEST(ContinuationPaths, Problem8ChanceLevelUpTo0999KeepsTheConstraints) {
  const OcpAt at = problem_at("powered_descent_chance", "p");
  const DirectPath p = direct_path(at, 0.5, 0.999, 12, 0.1, false);
  ASSERT_TRUE(p.result.completed) << p.result.reason;
  const PathPoint& end = p.points.back();
  EXPECT_EQ(end.value, 0.999);
  // The chance constraints of the level reached hold at every node.
  ASSERT_GT(end.solution.path_constraints.size(), 0);
  EXPECT_GE(end.solution.path_constraints.minCoeff(), -1e-7);
  DirectOptions d;
  d.nodes = 12;
  expect_end_is_a_solution(at, end, d);
}

TEST(ContinuationPaths, Problem7NoiseFrom0To100TimesThePaper) {
  const OcpAt at = problem_at("powered_descent_saturated", "sigma_scale");
  const DirectPath p = direct_path(at, 0.0, 100.0, 12, 10.0, false);
  ASSERT_TRUE(p.result.completed) << p.result.reason;
  const PathPoint &a = p.points.front(), &b = p.points.back();
  EXPECT_EQ(b.value, 100.0);
  // More noise, more dispersion: the covariance part of the cost grows.
  EXPECT_GT(b.solution.cost.running_cov + b.solution.cost.terminal_cov,
            a.solution.cost.running_cov + a.solution.cost.terminal_cov);
  DirectOptions d;
  d.nodes = 12;
  expect_end_is_a_solution(at, b, d);
}

TEST(ContinuationPaths, Problem5BarrierWeightDownTo1e5RecoversTheBoundaryThrust) {
  // Indirect, on the printed data: at the end |u| is within 1e-3 of a bound on
  // the whole horizon (>= 95% is the bang-bang criterion), and tf agrees with
  // the collocation's (the optimum is Max throughout here).
  const OcpAt at = problem_at("powered_descent_open_loop_as_printed", "eps_b");
  DirectOptions d;
  d.nodes = 41;
  const DirectSolution direct = solve_collocation(at(1e6), d);
  ASSERT_TRUE(direct.summary.converged);
  ContinuationOptions o;
  o.from = 1e6;
  o.to = 1e-5;
  o.geometric = true;
  o.predictor = Predictor::tangent;
  std::optional<PathPoint> end;
  const auto r = continue_solution(at, indirect_start(at, 1e6, guess_from_direct(direct), {}), o,
                                   [&](const PathStep& s) {
                                     if (s.point != nullptr) end = *s.point;
                                   });
  ASSERT_TRUE(r.completed) << r.reason;
  ASSERT_TRUE(end && end->indirect);
  EXPECT_LE(end->indirect->summary.scaled_residual, 1e-10);
  const Ocp& ocp = *end->ocp;
  const auto& e = end->indirect->extremal;
  const double umin = ocp.data().control_maximisation.norm_min,
               umax = ocp.data().control_maximisation.norm_max;
  int near = 0;
  for (Eigen::Index k = 0; k < e.u.cols(); ++k) {
    const double n = e.u.col(k).norm();
    near += std::min(std::abs(n - umax), std::abs(n - umin)) <= 1e-3 * umax;
  }
  EXPECT_GE(near, 0.95 * e.u.cols());
  DirectOptions fine;
  fine.nodes = 150;
  const DirectSolution reference = solve_collocation(at(1e-5), fine);
  ASSERT_TRUE(reference.summary.converged);
  EXPECT_NEAR(end->solution.tf, reference.tf, 2e-3 * reference.tf);
}
namespace st = statlin::testing;

// Problem 7's eps by the indirect method (README; the full path is
// paper/p7_eps_indirect.py): one step from the extremal at eps = 0.02
// (data/p7_extremal_eps002.json) to 0.018, checked by collocation on 300
// nodes started from the new extremal; the arcs on 2 threads.
TEST(ContinueCommand, Problem7EpsByTheIndirectMethodAgreesWithCollocation) {
  const st::TempDir tmp;
  const std::string dir = tmp / "path";
  const std::string init = std::string(STATLIN_SOURCE_DIR) + "/data/p7_extremal_eps002.json";
  auto r = st::run_statlin({"continue",     "powered_descent_saturated",
                            "--param",      "eps",
                            "--from",       "0.02",
                            "--to",         "0.018",
                            "--method",     "indirect",
                            "--arcs",       "20",
                            "--threads",    "2",
                            "--init",       init,
                            "--first-step", "0.002",
                            "--out",        dir},
                           tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto settings = nlohmann::json::parse(st::read_text(dir + "/continuation.json"));
  EXPECT_EQ(settings.at("arguments").at("threads").get<int>(), 2);
  const CsvTable path = read_csv(dir + "/path.csv", true);
  ASSERT_GE(path.rows.size(), 2u);
  const auto col = [&](const char* name) {
    for (std::size_t i = 0; i < path.header.size(); ++i)
      if (path.header[i] == name) return i;
    ADD_FAILURE() << "no column " << name;
    return std::size_t{0};
  };
  const auto& first = path.rows.front();
  const auto& last = path.rows.back();
  EXPECT_EQ(last[col("value")], 0.018);
  EXPECT_EQ(last[col("accepted")], 1.0);
  EXPECT_EQ(last[col("converged")], 1.0);
  // Less smoothing of the saturation, a cheaper plan (the study: 75641.77 at
  // 0.02, 75263.75 at 0.018).
  EXPECT_LT(last[col("cost")], first[col("cost")]);

  const std::string step =
      dir + "/step-" + std::to_string(static_cast<int>(last[col("step")])) + "/solution.json";
  const auto ind = nlohmann::json::parse(st::read_text(step));
  EXPECT_TRUE(ind.at("converged").get<bool>());
  EXPECT_FALSE(ind.at("indirect").at("switch_times").empty());
  r = st::run_statlin({"solve", "powered_descent_saturated", "--set", "eps=0.018", "--nodes", "300",
                       "--init", step, "--out", tmp / "d300"},
                      tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto d = nlohmann::json::parse(st::read_text(tmp / "d300/solution.json"));
  ASSERT_TRUE(d.at("converged").get<bool>());
  const double c_ind = ind.at("cost").at("total").get<double>();
  const double c_dir = d.at("cost").at("total").get<double>();
  EXPECT_LT(std::abs(c_dir - c_ind), 5e-5 * c_ind) << c_dir << " vs " << c_ind;
  EXPECT_NEAR(d.at("tf").get<double>(), ind.at("tf").get<double>(), 2e-3);
}

}  // namespace
}  // namespace statlin::testing
