// Monte Carlo (Euler–Maruyama on the true SDE) against the SL moments, its
// reproducibility for any thread count, its random streams, and the mc.json /
// mc_errors.csv files of `statlin simulate --samples`.
//
// Here the long tests; the tests that run the statlin binary and the in-process tests are in
// tests/cli/test_monte_carlo.cpp and tests/unit/test_monte_carlo.cpp.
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
#include "support/monte_carlo_support.hpp"

namespace statlin::testing {
namespace {

using statlin::ControlLaw;
using statlin::MonteCarloOptions;
using statlin::MonteCarloResult;

constexpr double kCritical = 1.7;  // in units of the 95% half-width

HalfWidths half_widths(const MonteCarloResult& mc, int k) {
  const int M = static_cast<int>(mc.t.size());
  if (k == M - 1) return {mc.final_mean_ci, mc.final_cov_ci};
  return gaussian_half_widths(mc.cov[k], mc.options.samples);
}

// |MC - prediction| / half-width for every mean component and every P_ij (i <= j)
// at every snapshot; returns the largest ratio and counts those above kCritical.
struct Verdict {
  double max_ratio = 0.0;
  int rejected = 0;
  int compared = 0;
  std::vector<std::string> where;
};
Verdict compare(const MonteCarloResult& mc, const Moments& prediction) {
  Verdict v;
  for (std::size_t k = 0; k < mc.t.size(); ++k) {
    const HalfWidths h = half_widths(mc, static_cast<int>(k));
    auto check = [&](double err, double hw, const std::string& what) {
      const double ratio = std::abs(err) / hw;
      ++v.compared;
      v.max_ratio = std::max(v.max_ratio, ratio);
      if (!(ratio <= kCritical)) {
        ++v.rejected;
        v.where.push_back(what + " at t = " + std::to_string(mc.t[k]));
      }
    };
    const Eigen::VectorXd mean =
        k + 1 == mc.t.size() ? mc.final_mean : Eigen::VectorXd(mc.mean.col(k));
    const Eigen::MatrixXd& P = k + 1 == mc.t.size() ? mc.final_cov : mc.cov[k];
    for (int i = 0; i < mean.size(); ++i) {
      check(mean(i) - prediction.m[k](i), h.mean(i), "m_" + std::to_string(i));
      for (int j = i; j < mean.size(); ++j)
        check(P(i, j) - prediction.P[k](i, j), h.cov(i, j),
              "P_" + std::to_string(i) + std::to_string(j));
    }
  }
  return v;
}

TEST_F(LinearOscillatorMonteCarlo, AgreesWithExactSlMomentsAndRejectsWrongOnes) {
  const MonteCarloResult& mc = monte_carlo();
  // Shapes and the snapshot grid.
  ASSERT_EQ(mc.t.size(), static_cast<std::size_t>(kOutputs));
  for (int k = 0; k < kOutputs; ++k) EXPECT_DOUBLE_EQ(mc.t[k], 2.0 * k / (kOutputs - 1));
  EXPECT_DOUBLE_EQ(mc.tf, 2.0);
  EXPECT_DOUBLE_EQ(mc.dt, 2.0 / kSteps);
  EXPECT_EQ(mc.mean.rows(), 2);
  EXPECT_EQ(mc.mean.cols(), kOutputs);
  ASSERT_EQ(mc.cov.size(), static_cast<std::size_t>(kOutputs));
  // The streaming (Welford, merged by blocks) and two-pass final moments agree.
  EXPECT_LT((mc.mean.col(kOutputs - 1) - mc.final_mean).norm(), 1e-12 * mc.final_mean.norm());
  EXPECT_LT((mc.cov.back() - mc.final_cov).norm(), 1e-10 * mc.final_cov.norm());
  EXPECT_TRUE((mc.final_std - mc.final_cov.diagonal().cwiseSqrt()).isZero(0));
  // The mean is far from trivial: the force moves m(tf) by many half-widths
  // away from the free response (u = 0).
  const Moments free =
      sl_moments(*problem_, ControlLaw::constant(Eigen::VectorXd::Zero(1)), kOutputs);
  const Eigen::ArrayXd shift = (mc.final_mean - free.m.back()).array().abs();
  EXPECT_GT((shift / mc.final_mean_ci.array()).maxCoeff(), 50.0);

  // For Gaussian samples the fourth-moment half-widths of final_cov_ci are
  // 1.96 sqrt((P_ii P_jj + P_ij^2) / N); final_mean_ci is 1.96 std / sqrt(N);
  // final_std_ci is ci(P_ii) / (2 std) = 1.96 std / sqrt(2N).
  const Eigen::MatrixXd& P = mc.final_cov;
  const double n = static_cast<double>(kSamples);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(mc.final_mean_ci(i), z95 * std::sqrt(P(i, i) / n), 1e-12);
    EXPECT_NEAR(mc.final_std_ci(i), z95 * std::sqrt(P(i, i) / (2 * n)), 0.05 * mc.final_std_ci(i));
    for (int j = 0; j < 2; ++j) {
      const double gauss = z95 * std::sqrt((P(i, i) * P(j, j) + P(i, j) * P(i, j)) / n);
      EXPECT_NEAR(mc.final_cov_ci(i, j), gauss, 0.05 * gauss) << i << j;
    }
  }

  // The test of record: MC against the exact SL moments at every snapshot.
  const Verdict v = compare(mc, *sl_);
  std::printf("[ info ] MC vs SL: %d comparisons, largest |error| = %.2f half-widths\n", v.compared,
              v.max_ratio);
  EXPECT_EQ(v.compared, kOutputs * 5);
  EXPECT_EQ(v.rejected, 0) << ::testing::PrintToString(v.where);
  // compare_moments gives small relative errors too.
  statlin::IntegratorOptions opts;
  opts.rtol = 1e-12;
  opts.atol = 1e-14;
  statlin::CvodesIntegrator integrator(problem_->ocp, opts);
  const auto tr = integrator.integrate(problem_->ocp->initial_state(), 2.0, oscillator_control(),
                                       statlin::uniform_grid(kOutputs));
  const statlin::MomentErrors e = statlin::compare_moments(*problem_->ocp, mc, tr);
  EXPECT_LT(e.max_rel_err_cov, 0.03);
  EXPECT_LT(e.max_rel_err_mean, 0.01);

  // The same criterion rejects wrong predictions.
  {
    // P scaled by 1.1: a 10% error in every variance, about 5 half-widths; every
    // variance at every snapshot must be rejected.
    Moments wrong = *sl_;
    for (auto& P : wrong.P) P *= 1.1;
    Verdict v = compare(mc, wrong);
    std::printf("[ info ] P x 1.1: %d of %d rejected, largest %.2f half-widths\n", v.rejected,
                v.compared, v.max_ratio);
    int variances_rejected = 0;
    for (const auto& w : v.where)
      variances_rejected += (w.rfind("P_00", 0) == 0 || w.rfind("P_11", 0) == 0);
    EXPECT_EQ(variances_rejected, 2 * kOutputs) << ::testing::PrintToString(v.where);
    // A 5% error is still rejected at tf in both variances.
    wrong = *sl_;
    wrong.P.back() *= 1.05;
    v = compare(mc, wrong);
    std::printf("[ info ] P(tf) x 1.05: %d rejected, largest %.2f half-widths\n", v.rejected,
                v.max_ratio);
    int at_tf = 0;
    for (const auto& w : v.where)
      at_tf += (w.rfind("P_00", 0) == 0 || w.rfind("P_11", 0) == 0) &&
               w.find("at t = 2.0") != std::string::npos;
    EXPECT_EQ(at_tf, 2) << ::testing::PrintToString(v.where);
    // A slightly wrong model (noise 10% larger in variance: sigma_scale = sqrt(1.1))
    // is rejected too.
    const auto noisier =
        statlin::load_problem("linear_oscillator", {"sigma_scale=1.0488088481701516"});
    v = compare(mc, sl_moments(noisier, oscillator_control(), kOutputs));
    std::printf("[ info ] sigma_scale^2 = 1.1: %d of %d rejected, largest %.2f half-widths\n",
                v.rejected, v.compared, v.max_ratio);
    EXPECT_GT(v.rejected, 0);
    // A wrong mean (m shifted by 8 standard errors, 4 half-widths, at tf) is rejected.
    wrong = *sl_;
    wrong.m.back() += 8.0 * mc.final_mean_ci / z95;
    v = compare(mc, wrong);
    EXPECT_GE(v.rejected, 2) << ::testing::PrintToString(v.where);
  }
}

}  // namespace
}  // namespace statlin::testing
