// Monte Carlo (Euler–Maruyama on the true SDE) against the SL moments, its
// reproducibility for any thread count, its random streams, and the mc.json /
// mc_errors.csv files of `statlin simulate --samples`.
//
// Here the tests that run the statlin binary; the long tests and the in-process tests are in
// tests/regression/test_monte_carlo.cpp and tests/unit/test_monte_carlo.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "montecarlo/random.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {
namespace st = statlin::testing;

// ---- through the CLI -------------------------------------------------------------

TEST(MonteCarloCli, SameMcFilesForOneAndTwoThreads) {
  st::TempDir dir;
  const std::string control = st::write_reference_control(dir);
  std::string json[2], errors[2], traj[2];
  for (int t = 0; t < 2; ++t) {
    const std::string out = dir / ("out" + std::to_string(t + 1));
    const auto r =
        st::run_statlin({"simulate", "powered_descent_open_loop", "--control", control, "--samples",
                         "500", "--threads", std::to_string(t + 1), "--out", out},
                        dir);
    ASSERT_EQ(r.code, 0) << r.err;
    nlohmann::json j = nlohmann::json::parse(st::read_text(out + "/mc.json"));
    EXPECT_EQ(j.at("threads"), t + 1);
    j.erase("threads");
    j.erase("wall_s");
    json[t] = j.dump();
    errors[t] = st::read_text(out + "/mc_errors.csv");
    traj[t] = st::read_text(out + "/trajectory.csv");
    EXPECT_TRUE(st::temporary_files_in(out).empty());
  }
  EXPECT_EQ(json[0], json[1]);
  EXPECT_FALSE(errors[0].empty());
  EXPECT_EQ(errors[0], errors[1]);
  EXPECT_EQ(traj[0], traj[1]);
}

std::vector<double> numbers(const nlohmann::json& a) {
  return a.get<std::vector<double>>();
}

TEST(MonteCarloCli, PoweredDescentOpenLoopAgreesWithSl) {
  // Paper Fig. 5 at the paper's small P0 (Table 1): under the feasible
  // reference thrust, 2000 Monte Carlo samples and the SL prediction agree.
  // Found (seed 1, 2000 samples, 10000 steps): every final std within 1 CI
  // (e.g. std y 36.44 SL vs 36.55 +- 1.1 MC), the mean to ~5e-5 relative, the
  // covariance to ~2% (Frobenius, the sampling error at N = 2000).
  st::TempDir dir;
  const std::string control = st::write_reference_control(dir);
  const std::string out = dir / "mc";
  const auto r =
      st::run_statlin({"simulate", "powered_descent_open_loop", "--control", control, "--samples",
                       "2000", "--seed", "1", "--threads", "2", "--out", out},
                      dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  const nlohmann::json j = nlohmann::json::parse(st::read_text(out + "/mc.json"));
  // Every key of docs/file-formats.md.
  for (const char* key :
       {"samples", "seed", "threads", "dt", "steps", "wall_s", "final_mean", "final_std",
        "final_mean_ci", "final_std_ci", "max_rel_err_mean", "max_rel_err_cov"})
    EXPECT_TRUE(j.contains(key)) << key;
  for (const char* key : {"final_mean", "final_std", "final_mean_ci", "final_std_ci"}) {
    ASSERT_TRUE(j.at(key).is_array()) << key;
    EXPECT_EQ(j.at(key).size(), 5u) << key;
    for (const auto& x : j.at(key)) EXPECT_TRUE(x.is_number()) << key;
  }
  EXPECT_EQ(j.at("samples"), 2000);
  EXPECT_EQ(j.at("seed"), 1);
  EXPECT_EQ(j.at("threads"), 2);
  EXPECT_EQ(j.at("steps"), 10000);
  EXPECT_DOUBLE_EQ(j.at("dt").get<double>(), 35.0 / 10000);
  EXPECT_GE(j.at("wall_s").get<double>(), 0.0);

  const auto mc_std = numbers(j.at("final_std")), mc_std_ci = numbers(j.at("final_std_ci"));
  const auto mc_mean = numbers(j.at("final_mean")), mc_mean_ci = numbers(j.at("final_mean_ci"));
  const auto sl_std = numbers(j.at("sl_final_std")), sl_mean = numbers(j.at("sl_final_mean"));
  for (int i = 0; i < 5; ++i) {
    EXPECT_GT(mc_std_ci[i], 0.0);
    EXPECT_LT(std::abs(mc_std[i] - sl_std[i]), 3.0 * mc_std_ci[i])
        << "state " << i << ": MC " << mc_std[i] << " +- " << mc_std_ci[i] << ", SL " << sl_std[i];
    EXPECT_LT(std::abs(mc_mean[i] - sl_mean[i]), 3.0 * mc_mean_ci[i])
        << "state " << i << ": MC " << mc_mean[i] << " +- " << mc_mean_ci[i] << ", SL "
        << sl_mean[i];
  }
  // The landing: the SL mean reaches r = v = 0 within the reference's accuracy.
  for (int i = 0; i < 4; ++i) EXPECT_LT(std::abs(sl_mean[i]), 1.0) << i;
  EXPECT_LT(j.at("max_rel_err_mean").get<double>(), 1e-3);
  EXPECT_LT(j.at("max_rel_err_cov").get<double>(), 0.1);

  // mc_errors.csv: header t,rel_err_mean,rel_err_cov,...; one row per output time.
  const auto lines = st::lines_of(st::read_text(out + "/mc_errors.csv"));
  ASSERT_EQ(lines.size(), 202u);
  EXPECT_EQ(lines[0].rfind("t,rel_err_mean,rel_err_cov", 0), 0u) << lines[0];
  const auto header = st::split_csv(lines[0]);
  EXPECT_EQ(header.size(), 3u + 4u * 5u + 3u);  // ..., u_norm_min, u_norm_mean, u_norm_max
  for (std::size_t k = 1; k < lines.size(); ++k)
    ASSERT_EQ(st::split_csv(lines[k]).size(), header.size()) << k;
  EXPECT_DOUBLE_EQ(std::stod(st::split_csv(lines[1])[0]), 0.0);
  EXPECT_DOUBLE_EQ(std::stod(st::split_csv(lines.back())[0]), 35.0);
  EXPECT_TRUE(st::temporary_files_in(out).empty());
}

}  // namespace
}  // namespace statlin::testing
