// Monte Carlo (Euler–Maruyama on the true SDE) against the SL moments, its
// reproducibility for any thread count, its random streams, and the mc.json /
// mc_errors.csv files of `statlin simulate --samples`.
//
// Here the in-process tests; the tests that run the statlin binary and the long tests are in
// tests/cli/test_monte_carlo.cpp and tests/regression/test_monte_carlo.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "montecarlo/random.hpp"
#include "problems/registry.hpp"
#include "support/in_process_group.hpp"
#include "support/monte_carlo_support.hpp"

namespace statlin::testing {
namespace {

using statlin::ControlLaw;
using statlin::MonteCarloOptions;
using statlin::MonteCarloResult;

// The exact mean and covariance of the Euler–Maruyama chain of the oscillator
// x_{k+1} = (I + dt A) x_k + dt B u(t_k) + G dW_k, by its linear recursion, at
// the snapshot times (A, B, G written out here from the config, independently
// of the model code).
Moments euler_maruyama_moments(const statlin::Config& c, const ControlLaw& law, double tf,
                               int steps, int outputs) {
  const double w = c.number("omega"), zeta = c.number("zeta"), s = c.number("sigma_scale");
  const auto sigma = c.vector("sigma", 2);
  const auto m0 = c.vector("m0", 2);
  const auto p0 = c.vector("P0", 2);
  Eigen::Matrix2d A;
  A << 0, 1, -w * w, -2 * zeta * w;
  const Eigen::Vector2d B(0, 1);
  const Eigen::Matrix2d GG =
      Eigen::Vector2d(s * s * sigma[0] * sigma[0], s * s * sigma[1] * sigma[1]).asDiagonal();
  const double dt = tf / steps;
  const Eigen::Matrix2d Phi = Eigen::Matrix2d::Identity() + dt * A;
  Eigen::Vector2d m(m0[0], m0[1]);
  Eigen::Matrix2d P = Eigen::Vector2d(p0[0], p0[1]).asDiagonal();
  Moments r;
  r.m.push_back(m);
  r.P.push_back(P);
  const int stride = steps / (outputs - 1);
  for (int k = 0; k < steps; ++k) {
    const double sk = static_cast<double>(k) / steps;
    double u = 0;
    law.evaluate(sk, law.interval_of(sk), law.values.data(), &u);
    m = Phi * m + dt * B * u;
    P = Phi * P * Phi.transpose() + dt * GG;
    if ((k + 1) % stride == 0) {
      r.m.push_back(m);
      r.P.push_back(P);
    }
  }
  return r;
}

TEST_F(LinearOscillatorMonteCarlo, EulerMaruyamaBiasIsWellBelowTheConfidenceIntervals) {
  const Moments em =
      euler_maruyama_moments(problem_->config, oscillator_control(), 2.0, kSteps, kOutputs);
  double worst = 0.0, worst_rel = 0.0;
  for (int k = 0; k < kOutputs; ++k) {
    const HalfWidths h = gaussian_half_widths(sl_->P[k], kSamples);
    for (int i = 0; i < 2; ++i) {
      worst = std::max(worst, std::abs(em.m[k](i) - sl_->m[k](i)) / h.mean(i));
      for (int j = i; j < 2; ++j) {
        worst = std::max(worst, std::abs(em.P[k](i, j) - sl_->P[k](i, j)) / h.cov(i, j));
        worst_rel =
            std::max(worst_rel, std::abs(em.P[k](i, j) - sl_->P[k](i, j)) / sl_->P[k].norm());
      }
    }
  }
  std::printf("[ info ] Euler-Maruyama bias: %.3g half-widths at most (%.2g relative in P)\n",
              worst, worst_rel);
  EXPECT_LT(worst, 0.2);
  // And the bias is really O(dt): a 10x coarser step has a ~10x larger bias.
  const Moments coarse =
      euler_maruyama_moments(problem_->config, oscillator_control(), 2.0, kSteps / 10, kOutputs);
  const double b_fine = (em.P.back() - sl_->P.back()).norm();
  const double b_coarse = (coarse.P.back() - sl_->P.back()).norm();
  EXPECT_GT(b_coarse / b_fine, 7.0);
  EXPECT_LT(b_coarse / b_fine, 13.0);
}

TEST(MonteCarlo, CompareMomentsRelativeErrors) {
  // compare_moments against a "SL" trajectory built from the MC moments themselves,
  // then with P scaled by 1.1 (relative Frobenius error exactly 0.1).
  const auto p = statlin::load_problem("linear_oscillator", {});
  MonteCarloOptions o;
  o.samples = 50;
  o.steps = 40;
  o.outputs = 5;
  const MonteCarloResult mc = statlin::run_monte_carlo(*p.ocp, 2.0, oscillator_control(), o);
  statlin::Trajectory tr;
  tr.tf = 2.0;
  tr.s = statlin::uniform_grid(5);
  tr.z.resize(p.ocp->nz(), 5);
  for (int k = 0; k < 5; ++k) {
    tr.z(0, k) = mc.mean(0, k);
    tr.z(1, k) = mc.mean(1, k);
    tr.z(2, k) = 1.1 * mc.cov[k](0, 0);
    tr.z(3, k) = 1.1 * mc.cov[k](0, 1);
    tr.z(4, k) = 1.1 * mc.cov[k](1, 1);
  }
  const statlin::MomentErrors e = statlin::compare_moments(*p.ocp, mc, tr);
  ASSERT_EQ(e.rel_err_cov.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    EXPECT_NEAR(e.rel_err_cov[k], 0.1, 1e-12);
    EXPECT_NEAR(e.rel_err_mean[k], 0.0, 1e-15);
    EXPECT_NEAR(e.sl_std(1, k), std::sqrt(1.1 * mc.cov[k](1, 1)), 1e-14);
  }
  EXPECT_NEAR(e.max_rel_err_cov, 0.1, 1e-12);
  tr.z.resize(p.ocp->nz(), 4);
  EXPECT_ANY_THROW(statlin::compare_moments(*p.ocp, mc, tr));
}

TEST(MonteCarlo, RejectsBadOptions) {
  const auto p = statlin::load_problem("linear_oscillator", {});
  const ControlLaw law = oscillator_control();
  auto run = [&](long samples, int threads, int steps, int outputs, double tf) {
    MonteCarloOptions o;
    o.samples = samples;
    o.threads = threads;
    o.steps = steps;
    o.outputs = outputs;
    return statlin::run_monte_carlo(*p.ocp, tf, law, o);
  };
  EXPECT_THROW(run(1, 1, 100, 5, 2.0), statlin::InputError);
  EXPECT_THROW(run(-5, 1, 100, 5, 2.0), statlin::InputError);
  EXPECT_THROW(run(10, 0, 100, 5, 2.0), statlin::InputError);
  EXPECT_THROW(run(10, 1, 101, 5, 2.0), statlin::InputError);
  EXPECT_THROW(run(10, 1, 100, 1, 2.0), statlin::InputError);
  EXPECT_THROW(run(10, 1, 0, 5, 2.0), statlin::InputError);
  EXPECT_THROW(run(10, 1, 100, 5, 0.0), statlin::InputError);
  EXPECT_NO_THROW(run(2, 1, 4, 5, 2.0));
}

// ---- reproducibility -------------------------------------------------------------

void expect_bitwise_equal(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                          const std::string& what) {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * a.size()), 0) << what;
}

void expect_identical(const MonteCarloResult& a, const MonteCarloResult& b) {
  EXPECT_EQ(a.t, b.t);
  expect_bitwise_equal(a.mean, b.mean, "mean");
  ASSERT_EQ(a.cov.size(), b.cov.size());
  for (std::size_t k = 0; k < a.cov.size(); ++k)
    expect_bitwise_equal(a.cov[k], b.cov[k], "cov " + std::to_string(k));
  expect_bitwise_equal(a.final_mean, b.final_mean, "final_mean");
  expect_bitwise_equal(a.final_std, b.final_std, "final_std");
  expect_bitwise_equal(a.final_mean_ci, b.final_mean_ci, "final_mean_ci");
  expect_bitwise_equal(a.final_std_ci, b.final_std_ci, "final_std_ci");
  expect_bitwise_equal(a.final_cov, b.final_cov, "final_cov");
  expect_bitwise_equal(a.final_cov_ci, b.final_cov_ci, "final_cov_ci");
}

MonteCarloResult run_with(const statlin::Ocp& ocp, double tf, const ControlLaw& law, long samples,
                          std::uint64_t seed, int threads, int steps, int outputs) {
  MonteCarloOptions o;
  o.samples = samples;
  o.seed = seed;
  o.threads = threads;
  o.steps = steps;
  o.outputs = outputs;
  return statlin::run_monte_carlo(ocp, tf, law, o);
}

TEST(MonteCarlo, BitwiseIdenticalForAnyThreadCount) {
  // 1001 samples: 63 blocks of 16, the last one partial.
  const auto p = statlin::load_problem("linear_oscillator", {});
  const ControlLaw law = oscillator_control();
  const auto r1 = run_with(*p.ocp, 2.0, law, 1001, 7, 1, 400, 9);
  for (int threads : {2, 3, 64}) {
    SCOPED_TRACE("threads = " + std::to_string(threads));
    expect_identical(r1, run_with(*p.ocp, 2.0, law, 1001, 7, threads, 400, 9));
  }
  // A different seed gives different numbers everywhere.
  const auto other = run_with(*p.ocp, 2.0, law, 1001, 8, 2, 400, 9);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NE(other.final_mean(i), r1.final_mean(i));
    EXPECT_NE(other.final_std(i), r1.final_std(i));
    EXPECT_NE(other.mean(i, 0), r1.mean(i, 0));  // the initial draws differ too
  }
  EXPECT_NE(other.final_cov(0, 1), r1.final_cov(0, 1));
}

TEST(MonteCarlo, BitwiseIdenticalForAnyThreadCountPoweredDescent) {
  // The nonlinear 5-state model with one Brownian motion (dispersion "column") and with five.
  for (const char* dispersion : {"column", "diagonal"}) {
    SCOPED_TRACE(dispersion);
    const auto p = statlin::load_problem("powered_descent_open_loop",
                                         {std::string("dispersion=") + dispersion});
    const ControlLaw law = ControlLaw::constant(Eigen::Vector2d(0.05, 0.55));
    const auto r1 = run_with(*p.ocp, 20.0, law, 300, 99, 1, 1000, 11);
    expect_identical(r1, run_with(*p.ocp, 20.0, law, 300, 99, 2, 1000, 11));
    expect_identical(r1, run_with(*p.ocp, 20.0, law, 300, 99, 3, 1000, 11));
    const auto other = run_with(*p.ocp, 20.0, law, 300, 100, 3, 1000, 11);
    for (int i = 0; i < 5; ++i) EXPECT_NE(other.final_mean(i), r1.final_mean(i)) << i;
  }
}

// ---- several processes (ProcessGroup) --------------------------------------------

// run_monte_carlo on every member of a group of `ranks`, each in its own
// thread; what each returned, or the exception each threw.
struct MemberRun {
  std::optional<MonteCarloResult> result;
  std::exception_ptr error;
};
std::vector<MemberRun> run_on_group(
    const statlin::Ocp& ocp, double tf, const ControlLaw& law, const MonteCarloOptions& options,
    int ranks, const std::function<void(int, MonteCarloOptions&)>& adjust = nullptr) {
  InProcessGroup group(ranks);
  std::vector<MemberRun> runs(ranks);
  std::vector<std::thread> members;
  for (int r = 0; r < ranks; ++r)
    members.emplace_back([&, r] {
      MonteCarloOptions o = options;
      o.group = group.member(r);
      if (adjust) adjust(r, o);
      try {
        runs[r].result = statlin::run_monte_carlo(ocp, tf, law, o);
      } catch (...) {
        runs[r].error = std::current_exception();
      }
    });
  for (auto& m : members) m.join();
  return runs;
}

TEST(MonteCarlo, BitwiseIdenticalOnAnyNumberOfProcesses) {
  // 1001 samples: 63 blocks; 70 processes leave 7 without a block.
  const auto p = statlin::load_problem("linear_oscillator", {});
  const ControlLaw law = oscillator_control();
  MonteCarloOptions o;
  o.samples = 1001;
  o.seed = 7;
  o.steps = 400;
  o.outputs = 9;
  o.paths = 40;
  const MonteCarloResult one = statlin::run_monte_carlo(*p.ocp, 2.0, law, o);
  for (int ranks : {2, 3, 70})
    for (int threads : {1, 2}) {
      SCOPED_TRACE("ranks = " + std::to_string(ranks) + ", threads = " + std::to_string(threads));
      o.threads = threads;
      const auto runs = run_on_group(*p.ocp, 2.0, law, o, ranks);
      for (int r = 0; r < ranks; ++r) {
        ASSERT_FALSE(runs[r].error) << "rank " << r;
        const MonteCarloResult& many = *runs[r].result;
        expect_identical(one, many);
        for (long i = 0; i < o.paths; ++i)
          expect_bitwise_equal(one.path_states[i], many.path_states[i],
                               "path " + std::to_string(i));
        expect_bitwise_equal(one.path_control_norm, many.path_control_norm, "path control norm");
        expect_bitwise_equal(one.control_norm_mean, many.control_norm_mean, "control norm mean");
        EXPECT_EQ(many.options.group.size, ranks);
      }
    }
}

TEST(MonteCarlo, AnErrorOnOneProcessIsThrownOnEvery) {
  // Rank 1 is interrupted in its first block (block 1); rank 0 completes its
  // blocks. Both throw the interruption, as one process stopped at block 1 would.
  const auto p = statlin::load_problem("linear_oscillator", {});
  MonteCarloOptions o;
  o.samples = 200;
  o.steps = 40;
  o.outputs = 5;
  const std::atomic<bool> stop{true};
  const auto runs = run_on_group(*p.ocp, 2.0, oscillator_control(), o, 2,
                                 [&](int rank, MonteCarloOptions& options) {
                                   if (rank == 1) options.stop = &stop;
                                 });
  for (int r = 0; r < 2; ++r) {
    ASSERT_TRUE(runs[r].error) << "rank " << r;
    EXPECT_THROW(std::rethrow_exception(runs[r].error), statlin::Interrupted) << "rank " << r;
  }
}

TEST(MonteCarlo, AProcessThatFailedBeforeStopsTheOthers) {
  // Rank 1 fails before the Monte Carlo and passes its status to the agreement
  // the Monte Carlo starts with: rank 0 throws GroupFailed with that status.
  const auto p = statlin::load_problem("linear_oscillator", {});
  MonteCarloOptions o;
  o.samples = 200;
  o.steps = 40;
  o.outputs = 5;
  InProcessGroup group(2);
  std::thread failed([&] { EXPECT_EQ(group.member(1).agree(2).first_rank, 1); });
  o.group = group.member(0);
  try {
    statlin::run_monte_carlo(*p.ocp, 2.0, oscillator_control(), o);
    ADD_FAILURE() << "no GroupFailed";
  } catch (const statlin::GroupFailed& e) {
    EXPECT_EQ(e.status, 2);
  }
  failed.join();
}

// ---- the random streams ----------------------------------------------------------

TEST(SampleStream, NormalsHaveUnitMomentsWithinConfidence) {
  // n = 400000 normals from one stream: 4-sigma bounds on the mean (E = 0,
  // Var = 1/n), the variance (E = 1, Var = 2/n), the third (E = 0, Var = 15/n)
  // and fourth moments (E = 3, Var = 96/n).
  const long n = 400000;
  statlin::SampleStream rng(12345, 0);
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  long beyond3 = 0;
  for (long i = 0; i < n; ++i) {
    const double x = rng.normal();
    ASSERT_TRUE(std::isfinite(x));
    s1 += x;
    s2 += x * x;
    s3 += x * x * x;
    s4 += x * x * x * x;
    beyond3 += std::abs(x) > 3.0;
  }
  const double N = static_cast<double>(n);
  EXPECT_LT(std::abs(s1 / N), 4.0 * std::sqrt(1.0 / N));
  EXPECT_LT(std::abs(s2 / N - 1.0), 4.0 * std::sqrt(2.0 / N));
  EXPECT_LT(std::abs(s3 / N), 4.0 * std::sqrt(15.0 / N));
  EXPECT_LT(std::abs(s4 / N - 3.0), 4.0 * std::sqrt(96.0 / N));
  // Tails: P(|x| > 3) = 0.0026998.
  const double p3 = 0.0026997960632601866;
  EXPECT_LT(std::abs(beyond3 / N - p3), 4.0 * std::sqrt(p3 * (1 - p3) / N));
}

TEST(SampleStream, UniformsInOpenUnitInterval) {
  statlin::SampleStream rng(1, 3);
  double s = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GT(u, 0.0);
    ASSERT_LT(u, 1.0);
    s += u;
  }
  EXPECT_LT(std::abs(s / n - 0.5), 4.0 * std::sqrt(1.0 / 12.0 / n));
}

TEST(SampleStream, StreamsDependOnlyOnSeedAndSample) {
  // Reproducible.
  statlin::SampleStream a(5, 17), b(5, 17);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.normal(), b.normal());
  // Different sample indices and different seeds: different streams.
  std::set<double> first;
  for (std::uint64_t seed : {0ull, 1ull, 2ull}) {
    for (std::uint64_t i = 0; i < 2000; ++i) {
      statlin::SampleStream r(seed, i);
      first.insert(r.normal());
    }
  }
  EXPECT_EQ(first.size(), 6000u);
}

TEST(SampleStream, NeighbouringStreamsAreUncorrelated) {
  // For seed 0 the SplitMix64 states of samples i and i+1 overlap in three of
  // four words; the normals must still be uncorrelated. Correlation of the
  // k-th normals of samples i and i+1 over 20000 pairs, for k < 8, and of the
  // sample's first normals with its own later ones: each |r| < 4 / sqrt(n).
  for (std::uint64_t seed : {0ull, 1ull}) {
    const int n = 20000, K = 8;
    std::vector<std::vector<double>> x(n + 1, std::vector<double>(K));
    for (int i = 0; i <= n; ++i) {
      statlin::SampleStream r(seed, static_cast<std::uint64_t>(i));
      for (int k = 0; k < K; ++k) x[i][k] = r.normal();
    }
    for (int k = 0; k < K; ++k) {
      double cross = 0, lag = 0;
      for (int i = 0; i < n; ++i) {
        cross += x[i][k] * x[i + 1][k];
        lag += x[i][k] * x[i][(k + 1) % K];
      }
      EXPECT_LT(std::abs(cross / n), 4.0 / std::sqrt(n)) << "seed " << seed << " k " << k;
      EXPECT_LT(std::abs(lag / n), 4.0 / std::sqrt(n)) << "seed " << seed << " k " << k;
    }
  }
}

}  // namespace
}  // namespace statlin::testing
