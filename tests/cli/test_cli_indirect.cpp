// `statlin solve --method indirect` end to end: the double integrator against
// its closed form (cost 6 and lambda(0) = (12, 6) for x(0) = 0 -> (1, 0), tf = 1),
// a start from a direct solution.json, and bad input.
//
// Here the tests that run the statlin binary; the long tests are in
// tests/regression/test_cli_indirect.cpp.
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

TEST(CliIndirect, DoubleIntegratorMatchesTheClosedForm) {
  st::TempDir dir;
  const auto r = st::run_statlin(
      {"solve", "double_integrator", "--method", "indirect", "--out", dir / "ind"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = read_json(dir / "ind/solution.json");
  EXPECT_EQ(j.at("method"), "indirect");
  EXPECT_TRUE(j.at("converged").get<bool>());
  EXPECT_NEAR(j.at("cost").at("total").get<double>(), 6.0, 1e-8);
  EXPECT_NEAR(j.at("costate0")[0].get<double>(), 12.0, 1e-8);
  EXPECT_NEAR(j.at("costate0")[1].get<double>(), 6.0, 1e-8);
  EXPECT_LE(j.at("indirect").at("scaled_residual").get<double>(), 1e-10);
  EXPECT_FALSE(j.at("indirect").at("residual_history").empty());
  EXPECT_TRUE(std::filesystem::exists(dir / "ind/trajectory.csv"));
}

TEST(CliIndirect, StartsFromADirectSolutionFile) {
  st::TempDir dir;
  auto r =
      st::run_statlin({"solve", "double_integrator", "--nodes", "21", "--out", dir / "dir"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  r = st::run_statlin({"solve", "double_integrator", "--method", "indirect", "--arcs", "3",
                       "--init", dir / "dir/solution.json", "--out", dir / "ind"},
                      dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = read_json(dir / "ind/solution.json");
  EXPECT_EQ(j.at("indirect").at("initialisation"), dir / "dir/solution.json");
  EXPECT_EQ(j.at("indirect").at("arcs"), 3);
  EXPECT_NEAR(j.at("cost").at("total").get<double>(), 6.0, 1e-8);
}

TEST(CliIndirect, BadArcsIsExitCode2) {
  st::TempDir dir;
  const auto r = st::run_statlin(
      {"solve", "double_integrator", "--method", "indirect", "--arcs", "0", "--out", dir / "x"},
      dir);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--arcs"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir / "x/solution.json"));
}

// `statlin pmp` on a direct solution: pmp.csv has a row per node with the
// documented columns, pmp.json the summary; a solution without its costate is
// bad input and writes nothing.
TEST(CliPmp, ChecksADirectSolutionNodeByNode) {
  st::TempDir dir;
  const auto solve =
      st::run_statlin({"solve", "double_integrator", "--nodes", "21", "--out", dir / "d"}, dir);
  ASSERT_EQ(solve.code, 0) << solve.err;
  const auto r = st::run_statlin({"pmp", dir / "d/solution.json", "--out", dir / "pmp"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto lines = st::lines_of(st::read_text(dir / "pmp/pmp.csv"));
  ASSERT_EQ(lines.size(), 22u);
  EXPECT_EQ(
      lines[0],
      "t,H,H_scale,dH_du,lc_max_eigenvalue,ascent_gain,ascent_step,ascent_failed,sampled_gap");
  const auto j = read_json(dir / "pmp/pmp.json");
  EXPECT_EQ(j.at("nodes"), 21);
  EXPECT_EQ(j.at("lc_violations"), 0);
  EXPECT_NEAR(j.at("H_min").get<double>(), 18.0, 0.4);  // H = 18 on the extremal
  EXPECT_NEAR(j.at("H_max").get<double>(), 18.0, 0.4);

  auto stored = read_json(dir / "d/solution.json");
  stored.erase("costate");
  {
    std::ofstream out(dir / "nocostate.json");
    out << stored.dump();
  }
  const auto bad = st::run_statlin({"pmp", dir / "nocostate.json", "--out", dir / "bad"}, dir);
  EXPECT_EQ(bad.code, 2) << bad.err;
  ASSERT_EQ(st::lines_of(bad.err).size(), 1u) << bad.err;
  EXPECT_NE(bad.err.find("costate"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad"));
}

}  // namespace
}  // namespace statlin::testing
