// `statlin solve --method indirect` end to end: the double integrator against
// its closed form (cost 6 and lambda(0) = (12, 6) for x(0) = 0 -> (1, 0), tf = 1),
// a start from a direct solution.json, and bad input.
//
// Here the long tests; the tests that run the statlin binary are in
// tests/cli/test_cli_indirect.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {

namespace st = statlin::testing;

nlohmann::json read_json(const std::string& path) {
  return nlohmann::json::parse(st::read_text(path));
}

// Problem 7 (eps = 0.02) from data/p7_direct_75652.json, a 150-node direct
// minimum whose controls satisfy the maximum condition (README): the shooting
// with the switches between maxima of H as events converges (about 70 s on 2
// cores), the extremal agrees with the direct solution it started from, and
// collocation on 300 nodes from the extremal agrees with it.
TEST(CliIndirect, SaturatedProblemConvergesFromADirectMinimumThatIsAnExtremal) {
  st::TempDir dir;
  const std::string init = std::string(STATLIN_SOURCE_DIR) + "/data/p7_direct_75652.json";
  const auto direct = read_json(init);
  const auto r =
      st::run_statlin({"solve", "powered_descent_saturated", "--method", "indirect", "--arcs", "20",
                       "--init", init, "--max-wall", "900", "--out", dir / "ind"},
                      dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = read_json(dir / "ind/solution.json");
  const auto& ind = j.at("indirect");
  EXPECT_TRUE(j.at("converged").get<bool>());
  EXPECT_LE(ind.at("scaled_residual").get<double>(), 1e-10);
  EXPECT_FALSE(ind.at("switch_times").empty());
  EXPECT_LE(ind.at("maximum_condition").at("worst_gap").get<double>(), 0.0);
  const double cost = j.at("cost").at("total").get<double>();
  const double direct_cost = direct.at("cost").at("total").get<double>();
  EXPECT_LT(std::abs(cost - direct_cost), 1e-3 * direct_cost) << cost << " vs " << direct_cost;
  EXPECT_NEAR(j.at("tf").get<double>(), direct.at("tf").get<double>(), 0.05);

  // Collocation at 300 nodes started from the extremal keeps its switches and
  // agrees with it within its discretisation error (README: 2.4 of 75642, 3.2e-5,
  // and 9e-4 s; the refinement 300 -> 600 -> 1200 on that branch converges to
  // the extremal's cost within 0.4).
  const auto r300 = st::run_statlin({"solve", "powered_descent_saturated", "--nodes", "300",
                                     "--init", dir / "ind/solution.json", "--out", dir / "d300"},
                                    dir);
  ASSERT_EQ(r300.code, 0) << r300.err;
  const auto d300 = read_json(dir / "d300/solution.json");
  ASSERT_TRUE(d300.at("converged").get<bool>());
  const double cost300 = d300.at("cost").at("total").get<double>();
  EXPECT_LT(std::abs(cost300 - cost), 5e-5 * cost) << cost300 << " vs " << cost;
  EXPECT_NEAR(d300.at("tf").get<double>(), j.at("tf").get<double>(), 2e-3);
}

// From Problem 7's extremal at eps = 0.0351 (data/p7_extremal_eps00351.json,
// README) at eps = 0.038 the flow of arc 1 meets, near t = 2.07 s, a maximum
// of H whose H_uu is numerically singular; the maximisation's restarts must
// not choose it (before f6f020d the residual could not be evaluated at the
// initial guess). The shooting is stopped by its wall-time limit (it needs
// 44 iterations, 329 s): what is asserted is that S was evaluated there.
TEST(CliIndirect, RestartsDoNotChooseASingularMaximum) {
  st::TempDir dir;
  const std::string init = std::string(STATLIN_SOURCE_DIR) + "/data/p7_extremal_eps00351.json";
  const auto r = st::run_statlin(
      {"solve", "powered_descent_saturated", "--set", "eps=0.038", "--method", "indirect", "--arcs",
       "20", "--init", init, "--max-wall", "30", "--out", dir / "ind"},
      dir);
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.err;
  EXPECT_EQ(r.err.find("cannot be evaluated at the initial guess"), std::string::npos) << r.err;
  const auto j = read_json(dir / "ind/solution.json");
  const auto& history = j.at("indirect").at("residual_history");
  ASSERT_FALSE(history.empty()) << r.err;
  EXPECT_TRUE(std::isfinite(history.front().get<double>()));
}

// `statlin pmp --improve` on Problem 7's 40-node direct minimum from the
// config's guess (a weak minimum: the maximisation of H gains over 100 at
// most nodes, README): the controls replaced by the maximiser where it gains
// more than 1 start a direct solve that reaches a lower minimum, nearer an
// extremal (smaller gains). The file itself is marked as a start, not a
// solution.
TEST(CliPmp, ImproveReplacesControlsThatDoNotMaximiseH) {
  st::TempDir dir;
  auto r = st::run_statlin(
      {"solve", "powered_descent_saturated", "--nodes", "40", "--out", dir / "d"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  r = st::run_statlin(
      {"pmp", dir / "d/solution.json", "--out", dir / "p", "--improve", dir / "start.json"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto before = read_json(dir / "p/pmp.json");
  const auto start = read_json(dir / "start.json");
  EXPECT_FALSE(start.at("converged").get<bool>());
  const auto& replaced = start.at("improvement").at("replaced_nodes");
  ASSERT_FALSE(replaced.empty());
  EXPECT_EQ(before.at("improved_nodes").get<std::size_t>(), replaced.size());
  for (const auto& n : replaced) EXPECT_GT(n.at("gain").get<double>(), 1.0);
  // Replaced nodes differ from the source, the others are copied.
  const auto source = read_json(dir / "d/solution.json");
  int differing = 0;
  for (std::size_t k = 0; k < source.at("u").size(); ++k)
    if (source["u"][k] != start["u"][k]) ++differing;
  EXPECT_EQ(differing, static_cast<int>(replaced.size()));

  r = st::run_statlin({"solve", "powered_descent_saturated", "--nodes", "40", "--init",
                       dir / "start.json", "--out", dir / "d2"},
                      dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto improved = read_json(dir / "d2/solution.json");
  ASSERT_TRUE(improved.at("converged").get<bool>());
  const double c0 = source.at("cost").at("total").get<double>();
  const double c1 = improved.at("cost").at("total").get<double>();
  EXPECT_LT(c1, c0 * (1.0 - 1e-2)) << c1 << " vs " << c0;
  r = st::run_statlin({"pmp", dir / "d2/solution.json", "--out", dir / "p2"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_LT(read_json(dir / "p2/pmp.json").at("worst_ascent_gain").get<double>(),
            before.at("worst_ascent_gain").get<double>());

  const auto bad = st::run_statlin({"pmp", dir / "d/solution.json", "--out", dir / "p3",
                                    "--improve", dir / "x.json", "--improve-gain", "-1"},
                                   dir);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--improve-gain"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.json"));
}

}  // namespace
}  // namespace statlin::testing
