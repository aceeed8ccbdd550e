// Monte Carlo sample paths (MonteCarloOptions::paths) and the band of the
// realised control norm: reproducible for any thread count, without effect on
// the moments, equal to the Euler trajectory for a deterministic problem, and
// `statlin mc --paths` writing samples.csv (the paper's Figs. 2-4).
//
// Here the in-process tests; the tests that run the statlin binary are in
// tests/cli/test_monte_carlo_paths.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>
#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

using statlin::ControlLaw;
using statlin::MonteCarloOptions;
using statlin::MonteCarloResult;

MonteCarloResult run(const statlin::Ocp& ocp, double tf, const ControlLaw& law, long samples,
                     long paths, int threads, int steps, int outputs, std::uint64_t seed = 3) {
  MonteCarloOptions o;
  o.samples = samples;
  o.paths = paths;
  o.threads = threads;
  o.steps = steps;
  o.outputs = outputs;
  o.seed = seed;
  return statlin::run_monte_carlo(ocp, tf, law, o);
}

bool bitwise_equal(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

void expect_same_moments(const MonteCarloResult& a, const MonteCarloResult& b) {
  EXPECT_TRUE(bitwise_equal(a.mean, b.mean));
  ASSERT_EQ(a.cov.size(), b.cov.size());
  for (std::size_t k = 0; k < a.cov.size(); ++k)
    EXPECT_TRUE(bitwise_equal(a.cov[k], b.cov[k])) << k;
  EXPECT_TRUE(bitwise_equal(a.final_mean, b.final_mean));
  EXPECT_TRUE(bitwise_equal(a.final_cov, b.final_cov));
  EXPECT_TRUE(bitwise_equal(a.final_cov_ci, b.final_cov_ci));
  EXPECT_TRUE(bitwise_equal(a.final_std_ci, b.final_std_ci));
}

void expect_same_band(const MonteCarloResult& a, const MonteCarloResult& b) {
  EXPECT_TRUE(bitwise_equal(a.control_norm_min, b.control_norm_min));
  EXPECT_TRUE(bitwise_equal(a.control_norm_mean, b.control_norm_mean));
  EXPECT_TRUE(bitwise_equal(a.control_norm_max, b.control_norm_max));
}

void expect_same_paths(const MonteCarloResult& a, const MonteCarloResult& b) {
  ASSERT_EQ(a.path_states.size(), b.path_states.size());
  for (std::size_t i = 0; i < a.path_states.size(); ++i)
    EXPECT_TRUE(bitwise_equal(a.path_states[i], b.path_states[i])) << "sample " << i;
  EXPECT_TRUE(bitwise_equal(a.path_control_norm, b.path_control_norm));
}

// A partial feedback of Problem 8 in the absolute form (no saturation in its
// control_norm, so the norm is the command rho + Kn.xbar): a thrust command of
// about 0.5 at the mean that moves 0.01 per m/s of velocity error, pointing up.
ControlLaw feedback_law() {
  Eigen::VectorXd nu = Eigen::VectorXd::Zero(10);
  nu(4) = nu(5) = 0.01;                  // Kn_vy, Kn_vz
  nu(0) = 0.5 + 0.01 * 75 + 0.01 * 200;  // rho = 0.5 - Kn.vbar, vbar = (-75, -200)
  nu(1) = std::acos(-1.0) / 2 - 0.02;    // theta
  return ControlLaw::constant(nu);
}

TEST(MonteCarloPaths, IdenticalForAnyThreadCount) {
  // 300 samples: blocks of 16, so the 40 recorded paths span three blocks.
  const auto open = statlin::load_problem("powered_descent_open_loop", {});
  const ControlLaw thrust = ControlLaw::constant(Eigen::Vector2d(0.05, 0.55));
  const auto chance = statlin::load_problem("powered_descent_chance", {});
  for (const auto* p : {&open, &chance}) {
    SCOPED_TRACE(p->ocp->data().name);
    const ControlLaw& law = p == &open ? thrust : feedback_law();
    const MonteCarloResult r1 = run(*p->ocp, 10.0, law, 300, 40, 1, 500, 11);
    ASSERT_EQ(r1.path_states.size(), 40u);
    ASSERT_EQ(r1.path_control_norm.rows(), 40);
    ASSERT_EQ(r1.path_control_norm.cols(), 11);
    for (const auto& x : r1.path_states) {
      ASSERT_EQ(x.rows(), 5);
      ASSERT_EQ(x.cols(), 11);
      EXPECT_TRUE(x.allFinite());
    }
    for (int threads : {2, 3}) {
      SCOPED_TRACE("threads = " + std::to_string(threads));
      const MonteCarloResult r = run(*p->ocp, 10.0, law, 300, 40, threads, 500, 11);
      expect_same_paths(r1, r);
      expect_same_band(r1, r);
      expect_same_moments(r1, r);
    }
    // The samples differ from each other (noise and initial dispersion).
    EXPECT_NE(r1.path_states[0](0, 0), r1.path_states[1](0, 0));
    EXPECT_NE(r1.path_states[0](2, 10), r1.path_states[1](2, 10));
  }
}

TEST(MonteCarloPaths, RecordingChangesNoOtherNumber) {
  const auto p = statlin::load_problem("powered_descent_chance", {});
  const MonteCarloResult off = run(*p.ocp, 10.0, feedback_law(), 100, 0, 2, 500, 11);
  EXPECT_TRUE(off.path_states.empty());
  EXPECT_EQ(off.path_control_norm.size(), 0);
  for (long paths : {1L, 17L, 100L}) {
    SCOPED_TRACE("paths = " + std::to_string(paths));
    const MonteCarloResult on = run(*p.ocp, 10.0, feedback_law(), 100, paths, 2, 500, 11);
    expect_same_moments(off, on);
    expect_same_band(off, on);
  }
}

TEST(MonteCarloPaths, PathsAreTheSamplesOfTheMomentsAndTheBand) {
  // With every sample recorded, the paths' own statistics are the moments and
  // the band, and each recorded norm is the applied (exactly saturated) norm at
  // the recorded state, inside the actuator bounds.
  const auto p = statlin::load_problem("powered_descent_chance", {});
  const ControlLaw law = feedback_law();
  const long N = 200;
  const int M = 6;
  const MonteCarloResult r = run(*p.ocp, 10.0, law, N, N, 2, 500, M);
  Eigen::VectorXd nu(10);
  law.evaluate(0.0, 0, law.values.data(), nu.data());
  bool spread = false;
  for (int k = 0; k < M; ++k) {
    Eigen::MatrixXd x(5, N);
    for (long i = 0; i < N; ++i) {
      x.col(i) = r.path_states[i].col(k);
      EXPECT_EQ(r.path_control_norm(i, k), p.ocp->applied_control_norm(x.col(i).data(), nu.data()));
    }
    EXPECT_GE(r.control_norm_min(k), p.config.number("umin"));
    EXPECT_LE(r.control_norm_max(k), p.config.number("umax"));
    const Eigen::VectorXd mean = x.rowwise().mean();
    const Eigen::MatrixXd c = x.colwise() - mean;
    const Eigen::MatrixXd cov = c * c.transpose() / (N - 1.0);
    EXPECT_LT((mean - r.mean.col(k)).norm(), 1e-12 * mean.norm()) << k;
    EXPECT_LT((cov - r.cov[k]).norm(), 1e-9 * cov.norm()) << k;
    const Eigen::VectorXd norms = r.path_control_norm.col(k);
    EXPECT_EQ(r.control_norm_min(k), norms.minCoeff()) << k;
    EXPECT_EQ(r.control_norm_max(k), norms.maxCoeff()) << k;
    EXPECT_NEAR(r.control_norm_mean(k), norms.mean(), 1e-14 * norms.mean()) << k;
    EXPECT_LE(r.control_norm_min(k), r.control_norm_mean(k)) << k;
    EXPECT_LE(r.control_norm_mean(k), r.control_norm_max(k)) << k;
    spread = spread || r.control_norm_max(k) - r.control_norm_min(k) > 1e-3;
  }
  EXPECT_TRUE(spread) << "the feedback's norm should vary from sample to sample";
}

TEST(MonteCarloPaths, DeterministicPathIsTheEulerTrajectory) {
  // double_integrator (no noise, P0 = 0) under its optimal control u = 6 - 12 t
  // on [0, 1]: every sample is the Euler trajectory of the mean. Euler's error
  // for x'' = u affine (alpha + beta t) is, at t = k dt, exactly
  //   e_x = -dt t (alpha + beta t) / 2 + beta t dt^2 / 3,  e_v = -beta t dt / 2,
  // against the exact trajectory (here CVODES at 1e-12).
  const auto p = statlin::load_problem("double_integrator", {});
  const double alpha = 6.0, beta = -12.0;
  ControlLaw law;
  law.interpolation = statlin::Interpolation::piecewise_linear;
  law.knots = {0.0, 1.0};
  law.values.resize(1, 2);
  law.values << alpha, alpha + beta;
  const int steps = 1000, M = 11;
  const double dt = 1.0 / steps;
  const MonteCarloResult r = run(*p.ocp, 1.0, law, 3, 3, 1, steps, M);

  statlin::IntegratorOptions opts;
  opts.rtol = 1e-12;
  opts.atol = 1e-14;
  statlin::CvodesIntegrator integrator(p.ocp, opts);
  const statlin::Trajectory exact =
      integrator.integrate(p.ocp->initial_state(), 1.0, law, statlin::uniform_grid(M));
  double worst_gap = 0.0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::MatrixXd& x = r.path_states[i];
    EXPECT_TRUE(bitwise_equal(x, r.path_states[0])) << "no noise: every sample is the same";
    for (int k = 0; k < M; ++k) {
      const double t = r.t[k];
      const double ex = -dt * t * (alpha + beta * t) / 2 + beta * t * dt * dt / 3;
      const double ev = -beta * t * dt / 2;
      EXPECT_NEAR(x(0, k), exact.z(0, k) + ex, 1e-10) << "t = " << t;
      EXPECT_NEAR(x(1, k), exact.z(1, k) + ev, 1e-10) << "t = " << t;
      worst_gap = std::max(worst_gap, std::abs(x(1, k) - exact.z(1, k)));
      // Open loop: the realised norm is |u(t_k)| for every sample.
      const double u = std::abs(alpha + beta * t);
      EXPECT_NEAR(r.path_control_norm(i, k), u, 1e-12) << "t = " << t;
    }
  }
  EXPECT_GT(worst_gap, 1e-3);  // the Euler error is really there (6e-3 at t = 1)
  for (int k = 0; k < M; ++k) {
    EXPECT_EQ(r.control_norm_min(k), r.control_norm_max(k)) << k;
    EXPECT_EQ(r.control_norm_mean(k), r.control_norm_max(k)) << k;
    EXPECT_EQ(r.control_norm_min(k), r.path_control_norm(0, k)) << k;
  }
}

TEST(MonteCarloPaths, OpenLoopBandIsTheControlNormDespiteNoise) {
  // linear_oscillator with noise and powered_descent_open_loop: the norm of an
  // open-loop control does not depend on the state, so min = mean = max = |u(t_k)|.
  {
    const auto p = statlin::load_problem("linear_oscillator", {});
    ControlLaw law;
    law.interpolation = statlin::Interpolation::piecewise_linear;
    law.knots = {0.0, 0.25, 1.0};
    law.values.resize(1, 3);
    law.values << 1.0, -0.5, 0.8;
    const MonteCarloResult r = run(*p.ocp, 2.0, law, 100, 0, 2, 400, 9);
    for (int k = 0; k < 9; ++k) {
      const double s = k / 8.0;
      double u = 0.0;
      law.evaluate(s, law.interval_of(s), law.values.data(), &u);
      EXPECT_EQ(r.control_norm_min(k), r.control_norm_max(k)) << k;
      EXPECT_EQ(r.control_norm_mean(k), r.control_norm_max(k)) << k;
      EXPECT_NEAR(r.control_norm_min(k), std::abs(u), 1e-14) << k;
    }
  }
  {
    const auto p = statlin::load_problem("powered_descent_open_loop", {});
    const MonteCarloResult r =
        run(*p.ocp, 10.0, ControlLaw::constant(Eigen::Vector2d(0.3, 0.4)), 50, 0, 2, 100, 5);
    for (int k = 0; k < 5; ++k) {
      EXPECT_EQ(r.control_norm_min(k), r.control_norm_max(k)) << k;
      EXPECT_EQ(r.control_norm_mean(k), r.control_norm_max(k)) << k;
      EXPECT_DOUBLE_EQ(r.control_norm_min(k), 0.5) << k;
    }
  }
}

TEST(MonteCarloPaths, RejectsPathsOutsideTheSamples) {
  const auto p = statlin::load_problem("linear_oscillator", {});
  const ControlLaw law = ControlLaw::constant(Eigen::VectorXd::Ones(1));
  EXPECT_THROW(run(*p.ocp, 2.0, law, 10, -1, 1, 40, 5), statlin::InputError);
  EXPECT_THROW(run(*p.ocp, 2.0, law, 10, 11, 1, 40, 5), statlin::InputError);
  try {
    run(*p.ocp, 2.0, law, 10, 11, 1, 40, 5);
  } catch (const statlin::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--paths"), std::string::npos) << e.what();
  }
  EXPECT_EQ(run(*p.ocp, 2.0, law, 10, 10, 1, 40, 5).path_states.size(), 10u);
}

}  // namespace
}  // namespace statlin::testing
