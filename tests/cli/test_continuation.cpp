// The continuation driver: paths checked against closed forms, against
// independent solves, and through the `continue` command's files.
//
// Here the tests that run the statlin binary; the long tests and the in-process tests are in
// tests/regression/test_continuation.cpp and tests/unit/test_continuation.cpp.
#include <gtest/gtest.h>

#include <algorithm>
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
double closed_form_tf(double c) {
  return std::pow(18.0 / c, 0.25);
}

// ---- the command ------------------------------------------------------------

namespace fs = std::filesystem;
namespace st = statlin::testing;

std::vector<std::string> words(const std::string& text) {
  std::vector<std::string> w;
  std::stringstream in(text);
  std::string x;
  while (in >> x) w.push_back(x);
  return w;
}

TEST(ContinueCommand, WritesThePathAndResumesAnInterruptedOne) {
  const st::TempDir tmp;
  const std::string dir = tmp / "path";
  const auto base = words(
      "continue double_integrator --param time_weight --from 1 --to 100 --set tf_free=true "
      "--first-step 0.5");
  auto with = [&](std::vector<std::string> extra) {
    auto v = base;
    v.insert(v.end(), extra.begin(), extra.end());
    return v;
  };
  // Interrupted after two steps: exit 1, the path so far kept.
  auto r = st::run_statlin(with({"--max-steps", "2", "--out", dir}), tmp);
  EXPECT_EQ(r.code, 1) << r.err;
  const CsvTable part = read_csv(dir + "/path.csv", true);
  ASSERT_EQ(part.rows.size(), 3u);  // the start and two steps
  const std::vector<std::string> contract{"step",       "value",    "accepted",  "converged",
                                          "tf",         "cost",     "std_x",     "std_v",
                                          "iterations", "residual", "step_size", "wall_s"};
  for (std::size_t i = 0; i < contract.size(); ++i) EXPECT_EQ(part.header[i], contract[i]);
  for (const auto& row : part.rows) {
    if (row[2] != 1.0) continue;
    EXPECT_TRUE(fs::exists(fs::path(dir) / ("step-" + std::to_string(static_cast<int>(row[0]))) /
                           "solution.json"));
  }
  // A continuation.json of an earlier statlin has no "threads": it still resumes.
  {
    auto settings = nlohmann::json::parse(st::read_text(dir + "/continuation.json"));
    ASSERT_TRUE(settings.at("arguments").contains("threads"));
    settings["arguments"].erase("threads");
    std::ofstream(dir + "/continuation.json") << settings.dump(2);
  }
  r = st::run_statlin({"continue", "--resume", dir}, tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  const CsvTable full = read_csv(dir + "/path.csv", true);
  ASSERT_GT(full.rows.size(), part.rows.size());
  for (std::size_t k = 0; k < full.rows.size(); ++k) EXPECT_EQ(full.rows[k][0], double(k));
  const auto& end = full.rows.back();
  EXPECT_EQ(end[1], 100.0);
  EXPECT_EQ(end[2], 1.0);
  EXPECT_NEAR(end[4], closed_form_tf(100.0), 1e-8);
  std::ifstream in(dir + "/continuation.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("status"), "completed");
  EXPECT_TRUE(st::temporary_files_in(dir).empty());
  // The same path uninterrupted reaches the same end.
  const std::string dir2 = tmp / "whole";
  r = st::run_statlin(with({"--out", dir2}), tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  const CsvTable whole = read_csv(dir2 + "/path.csv", true);
  EXPECT_NEAR(whole.rows.back()[4], end[4], 1e-10);
}

TEST(ContinueCommand, RejectsBadInputWithExitCode2) {
  const st::TempDir tmp;
  const std::string dir = tmp / "bad";
  auto r = st::run_statlin(
      words("continue double_integrator --param x0 --from 1 --to 2 --out " + dir), tmp);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--param 'x0' is not continuable"), std::string::npos) << r.err;
  r = st::run_statlin(words("continue double_integrator --param time_weight --from 1 --to -1 "
                            "--set tf_free=true --out " +
                            dir),
                      tmp);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("time_weight"), std::string::npos) << r.err;
  r = st::run_statlin({"continue", "--resume", tmp / "nothing"}, tmp);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_FALSE(fs::exists(fs::path(dir) / "path.csv"));
}

TEST(ContinueCommand, MonteCarloOnEveryStepOfALinearProblemMatchesTheSL) {
  // SL is exact for a linear system: the Monte Carlo errors are sampling errors.
  const st::TempDir tmp;
  const std::string dir = tmp / "mc";
  const auto r = st::run_statlin(
      words("continue linear_oscillator --param sigma_scale --from 1 --to 4 --method direct "
            "--nodes 21 --first-step 1.5 --mc-samples 400 --out " +
            dir),
      tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  const CsvTable t = read_csv(dir + "/path.csv", true);
  const auto column = [&](const std::string& name) {
    const auto it = std::find(t.header.begin(), t.header.end(), name);
    EXPECT_NE(it, t.header.end()) << name;
    return static_cast<std::size_t>(it - t.header.begin());
  };
  const std::size_t cov_column = column("mc_max_rel_err_cov");
  const std::size_t indicator_column = column("error_indicator");
  int with_mc = 0;
  for (const auto& row : t.rows) {
    if (row[2] != 1.0) continue;
    const double e_cov = row.at(cov_column), indicator = row.at(indicator_column);
    EXPECT_TRUE(std::isfinite(e_cov));
    EXPECT_LT(e_cov, 0.3);
    EXPECT_GE(indicator, 0.0);
    with_mc += fs::exists(fs::path(dir) / ("step-" + std::to_string(int(row[0]))) / "mc.json");
  }
  EXPECT_GE(with_mc, 2);
}

}  // namespace
}  // namespace statlin::testing
