// Monte Carlo (Euler–Maruyama on the true SDE) against the SL moments, its
// reproducibility for any thread count, its random streams, and the mc.json /
// mc_errors.csv files of `statlin simulate --samples`.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "cli_run.hpp"
#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "montecarlo/random.hpp"
#include "problems/registry.hpp"

namespace {

using statlin::ControlLaw;
using statlin::MonteCarloOptions;
using statlin::MonteCarloResult;
namespace st = statlin::testing;

constexpr double z95 = 1.959963984540054;

// ---- the linear test of record ---------------------------------------------------
//
// linear_oscillator (defaults: omega = 1, zeta = 0.1, sigma = (0.1, 0.3),
// m0 = (1, 0), P0 = diag(0.04, 0.01), tf = 2) under a piecewise-linear force
// u(t) through (0, 1), (0.5, -0.5), (2, 0.8). For this linear SDE with a
// Gaussian x(0) the SL moments are exact, so Monte Carlo must agree with them
// up to its sampling error and the O(dt) bias of Euler–Maruyama.
//
// Choice of N and dt. N = 20000: the sample variance has relative standard
// deviation sqrt(2 / N) = 1.0%. The acceptance criterion is
// |MC - SL| <= 1.7 x (95% half-width), i.e. 3.3 standard deviations (a
// false alarm per comparison of 1e-3; there are 5 snapshots x 5 moments).
// A relative error d in a variance is therefore detected with probability
// Phi((d - 3.33%) / 1.0%): a 5% error with probability 0.95, 10% with
// certainty (the test below shows P x 1.1 rejected in every variance at every
// snapshot, and P(tf) x 1.05 rejected). For the mean the same criterion
// detects a shift of 5 standard errors with probability 0.95.
// dt = tf / 4000 = 5e-4: the exact moments of the Euler–Maruyama chain
// (computed below by its linear recursion) differ from the SL moments by
// 0.14 half-widths in the mean of v and 0.05 half-widths in P (4.6e-4
// relative), so the O(dt) bias can neither mask nor fake a disagreement.
// Cost: 8e7 Euler–Maruyama steps, about 4 s on two threads.
constexpr long kSamples = 20000;
constexpr int kSteps = 4000;
constexpr int kOutputs = 5;
constexpr double kCritical = 1.7;  // in units of the 95% half-width

ControlLaw oscillator_control() {
  ControlLaw law;
  law.interpolation = statlin::Interpolation::piecewise_linear;
  law.knots = {0.0, 0.25, 1.0};
  law.values.resize(1, 3);
  law.values << 1.0, -0.5, 0.8;
  return law;
}

struct Moments {
  std::vector<Eigen::VectorXd> m;
  std::vector<Eigen::MatrixXd> P;
};

Moments sl_moments(const statlin::ProblemInstance& p, const ControlLaw& law, int outputs) {
  statlin::IntegratorOptions opts;
  opts.rtol = 1e-12;
  opts.atol = 1e-14;
  statlin::CvodesIntegrator integrator(p.ocp, opts);
  const double tf = p.ocp->data().tf.value;
  const statlin::Trajectory tr =
      integrator.integrate(p.ocp->initial_state(), tf, law, statlin::uniform_grid(outputs));
  Moments r;
  for (int k = 0; k < tr.z.cols(); ++k) {
    r.m.push_back(p.ocp->mean(tr.z.col(k).data()));
    r.P.push_back(p.ocp->covariance(tr.z.col(k).data()));
  }
  return r;
}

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

// 95% half-widths at snapshot k: at tf those of MonteCarloResult, elsewhere from
// the Gaussian fourth moments, Var(P_ij) = (P_ii P_jj + P_ij^2) / N.
struct HalfWidths {
  Eigen::VectorXd mean;
  Eigen::MatrixXd cov;
};
// The same from a covariance P for N samples (used with the exact P).
HalfWidths gaussian_half_widths(const Eigen::MatrixXd& P, long samples) {
  const double n = static_cast<double>(samples);
  HalfWidths h{Eigen::VectorXd(P.rows()), Eigen::MatrixXd(P.rows(), P.cols())};
  for (int i = 0; i < P.rows(); ++i) {
    h.mean(i) = z95 * std::sqrt(P(i, i) / n);
    for (int j = 0; j < P.cols(); ++j)
      h.cov(i, j) = z95 * std::sqrt((P(i, i) * P(j, j) + P(i, j) * P(i, j)) / n);
  }
  return h;
}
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

class LinearOscillatorMonteCarlo : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    problem_ = new statlin::ProblemInstance(statlin::load_problem("linear_oscillator", {}));
    sl_ = new Moments(sl_moments(*problem_, oscillator_control(), kOutputs));
  }
  // The Monte Carlo run (about 4 s of CPU), made only by the test that needs it
  // (ctest runs every test in its own process).
  static const MonteCarloResult& monte_carlo() {
    if (mc_ == nullptr) {
      MonteCarloOptions o;
      o.samples = kSamples;
      o.seed = 20240611;
      o.threads = 2;
      o.steps = kSteps;
      o.outputs = kOutputs;
      mc_ = new MonteCarloResult(statlin::run_monte_carlo(
          *problem_->ocp, problem_->ocp->data().tf.value, oscillator_control(), o));
    }
    return *mc_;
  }
  static void TearDownTestSuite() {
    delete sl_;
    delete mc_;
    delete problem_;
  }
  static statlin::ProblemInstance* problem_;
  static MonteCarloResult* mc_;
  static Moments* sl_;
};
statlin::ProblemInstance* LinearOscillatorMonteCarlo::problem_ = nullptr;
MonteCarloResult* LinearOscillatorMonteCarlo::mc_ = nullptr;
Moments* LinearOscillatorMonteCarlo::sl_ = nullptr;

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
