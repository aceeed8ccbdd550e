// The relaxed problem (ocp/relaxed_ocp.hpp, direct/relaxation.hpp): chattering
// between two controls. Its derivatives are checked with every problem's in
// test_node_hessian.cpp; here what it means.
//
// Here the tests that run the statlin binary; the long tests and the in-process tests are in
// tests/regression/test_relaxation.cpp and tests/unit/test_relaxation.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "direct/collocation.hpp"
#include "direct/relaxation.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {

using testing::read_text;
using testing::run_statlin;
using testing::TempDir;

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
}  // namespace statlin::testing
