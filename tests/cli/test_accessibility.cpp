// The accessibility test of the paper's §4.2 (src/diagnostics/accessibility.hpp):
// the jets and Lie brackets against finite differences, the paper's results
// (the Lemma: rank <= 9 open loop; the Remark: the unperturbed rank is 5; the
// partial feedback: 20), linear systems below target, a nonlinear system
// checked by hand, and the `statlin accessibility` command.
//
// Finite differences are taken in the scaled coordinates h of the jets
// (x = m + S h), where the fields and their derivatives are O(1) or smaller.
// A central step of 1e-5 then has truncation error ~1e-10 times a third
// derivative of O(1) and rounding error ~1e-16 / 1e-5 = 1e-11 per level, so a
// tolerance of 1e-6 keeps a margin of 1e3 for one nested difference (measured
// in this build: <= 1.1e-10 over all checks); a wrong term of a bracket (a
// sign, DX^T for DX) is O(|field|) ~ 1e-3..1.
//
// Here the tests that run the statlin binary; the in-process tests are in
// tests/unit/test_accessibility.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/derivative_check.hpp"
#include "core/errors.hpp"
#include "diagnostics/accessibility.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {

// ---- the command -------------------------------------------------------------------------

namespace st = statlin::testing;

TEST(AccessibilityCli, ReportsJsonOnStdout) {
  st::TempDir dir;
  const auto r = st::run_statlin(
      {"accessibility", "powered_descent_open_loop", "--points", "3", "--depth", "2"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("target"), 20);
  EXPECT_LE(j.at("max_rank").get<int>(), 9);
  EXPECT_LE(j.at("min_rank").get<int>(), j.at("max_rank").get<int>());
  ASSERT_EQ(j.at("points").size(), 3u);
  for (const auto& p : j.at("points")) {
    EXPECT_EQ(p.at("m").size(), 5u);
    EXPECT_TRUE(p.at("rank").is_number_integer());
    EXPECT_FALSE(p.at("singular_values").empty());
    EXPECT_TRUE(p.at("gap").is_number());
  }
  // Same seed, same report (but for the wall time).
  const auto again = st::run_statlin(
      {"accessibility", "powered_descent_open_loop", "--points", "3", "--depth", "2"}, dir);
  auto a = j, b = nlohmann::json::parse(again.out);
  a.erase("wall_s");
  b.erase("wall_s");
  EXPECT_EQ(a, b);
}

TEST(AccessibilityCli, SetOverridesReachTheModel) {
  st::TempDir dir;
  const auto r = st::run_statlin(
      {"accessibility", "linear_oscillator", "--points", "1", "--set", "m0=[3.0, 0.0]"}, dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("state_scale")[0], 3.0);
}

TEST(AccessibilityCli, BadInputExitsTwoWithOneLine) {
  st::TempDir dir;
  const std::vector<std::vector<std::string>> cases = {
      {"accessibility", "no_such_problem"},
      {"accessibility", "linear_oscillator", "--points", "0"},
      {"accessibility", "linear_oscillator", "--points", "many"},
      {"accessibility", "linear_oscillator", "--depth", "9"},
      {"accessibility", "linear_oscillator", "--controls", "1"},
      {"accessibility", "linear_oscillator", "--seed", "-1"},
      {"accessibility", "linear_oscillator", "--set", "omega=-1"},
  };
  for (const auto& args : cases) {
    const auto r = st::run_statlin(args, dir);
    EXPECT_EQ(r.code, 2) << args.back() << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << args.back();
    EXPECT_EQ(st::lines_of(r.err).size(), 1u) << r.err;
  }
}

}  // namespace
}  // namespace statlin::testing
