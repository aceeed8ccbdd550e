// Monte Carlo sample paths (MonteCarloOptions::paths) and the band of the
// realised control norm: reproducible for any thread count, without effect on
// the moments, equal to the Euler trajectory for a deterministic problem, and
// `statlin mc --paths` writing samples.csv (the paper's Figs. 2-4).
//
// Here the tests that run the statlin binary; the in-process tests are in
// tests/unit/test_monte_carlo_paths.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {
namespace st = statlin::testing;

// ---- through the CLI -------------------------------------------------------------

class MonteCarloPathsCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto r = st::run_statlin(
        {"solve", "linear_oscillator", "--nodes", "21", "--out", dir_ / "solution"}, dir_);
    ASSERT_EQ(r.code, 0) << r.err;
    solution_ = dir_ / "solution/solution.json";
  }
  st::RunResult mc(const std::string& out, std::vector<std::string> extra) {
    std::vector<std::string> args{"mc",  solution_,   "--samples", "40",    "--steps",
                                  "100", "--outputs", "11",        "--out", dir_ / out};
    args.insert(args.end(), extra.begin(), extra.end());
    return st::run_statlin(args, dir_);
  }
  st::TempDir dir_;
  std::string solution_;
};

TEST_F(MonteCarloPathsCli, WritesSamplesCsvIdenticalForAnyThreadCount) {
  std::string text[2];
  for (int t = 0; t < 2; ++t) {
    const std::string out = "mc" + std::to_string(t + 1);
    const auto r = mc(out, {"--paths", "5", "--threads", std::to_string(t + 1)});
    ASSERT_EQ(r.code, 0) << r.err;
    text[t] = st::read_text(dir_ / (out + "/samples.csv"));
    EXPECT_TRUE(st::temporary_files_in(dir_ / out).empty());
  }
  EXPECT_EQ(text[0], text[1]);
  const auto lines = st::lines_of(text[0]);
  ASSERT_EQ(lines.size(), 1u + 5u * 11u);
  EXPECT_EQ(lines[0], "sample,t,x,v,u_norm");
  for (std::size_t n = 1; n < lines.size(); ++n) {
    const auto cells = st::split_csv(lines[n]);
    ASSERT_EQ(cells.size(), 5u) << n;
    EXPECT_EQ(std::stoi(cells[0]), static_cast<int>((n - 1) / 11)) << n;
    EXPECT_NEAR(std::stod(cells[1]), 2.0 * ((n - 1) % 11) / 10, 1e-12) << n;
  }
  // Distinct samples start at distinct states.
  EXPECT_NE(st::split_csv(lines[1])[2], st::split_csv(lines[12])[2]);

  // mc_errors.csv keeps its columns and ends with the band; open loop: min = mean = max,
  // and every sample's u_norm is that value.
  const auto errors = st::lines_of(st::read_text(dir_ / "mc1/mc_errors.csv"));
  ASSERT_EQ(errors.size(), 12u);
  const auto header = st::split_csv(errors[0]);
  ASSERT_EQ(header.size(), 3u + 4u * 2u + 3u);
  EXPECT_EQ(errors[0].rfind("t,rel_err_mean,rel_err_cov,mc_mean_x,sl_mean_x,mc_std_x,sl_std_x", 0),
            0u);
  EXPECT_EQ(std::vector<std::string>(header.end() - 3, header.end()),
            (std::vector<std::string>{"u_norm_min", "u_norm_mean", "u_norm_max"}));
  for (std::size_t k = 1; k < errors.size(); ++k) {
    const auto cells = st::split_csv(errors[k]);
    const double lo = std::stod(cells[11]), mid = std::stod(cells[12]), hi = std::stod(cells[13]);
    EXPECT_EQ(lo, hi) << k;
    EXPECT_EQ(mid, hi) << k;
    for (int i = 0; i < 5; ++i)
      EXPECT_EQ(std::stod(st::split_csv(lines[1 + i * 11 + (k - 1)])[4]), lo) << k << " " << i;
  }
}

TEST_F(MonteCarloPathsCli, NoSamplesCsvWithoutPaths) {
  const auto r = mc("mc", {});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(st::fs::exists(dir_ / "mc/mc_errors.csv"));
  EXPECT_FALSE(st::fs::exists(dir_ / "mc/samples.csv"));
}

TEST_F(MonteCarloPathsCli, BadPathsExitTwoNamingTheOption) {
  for (const char* k : {"41", "-1"}) {
    SCOPED_TRACE(k);
    const std::string out = std::string("bad") + (k[0] == '-' ? "neg" : "big");
    const auto r = mc(out, {"--paths", k});
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find("--paths"), std::string::npos) << r.err;
    EXPECT_FALSE(st::fs::exists(dir_ / out)) << "nothing is written for bad input";
  }
  const auto r = mc("all", {"--paths", "40"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(st::lines_of(st::read_text(dir_ / "all/samples.csv")).size(), 1u + 40u * 11u);
}

}  // namespace
}  // namespace statlin::testing
