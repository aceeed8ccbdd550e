#pragma once
// Helpers shared by tests/unit/test_monte_carlo.cpp and tests/regression/test_monte_carlo.cpp.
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

namespace statlin::testing {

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

inline ControlLaw oscillator_control() {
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

inline Moments sl_moments(const statlin::ProblemInstance& p, const ControlLaw& law, int outputs) {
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

// 95% half-widths at snapshot k: at tf those of MonteCarloResult, elsewhere from
// the Gaussian fourth moments, Var(P_ij) = (P_ii P_jj + P_ij^2) / N.
struct HalfWidths {
  Eigen::VectorXd mean;
  Eigen::MatrixXd cov;
};

// The same from a covariance P for N samples (used with the exact P).
inline HalfWidths gaussian_half_widths(const Eigen::MatrixXd& P, long samples) {
  const double n = static_cast<double>(samples);
  HalfWidths h{Eigen::VectorXd(P.rows()), Eigen::MatrixXd(P.rows(), P.cols())};
  for (int i = 0; i < P.rows(); ++i) {
    h.mean(i) = z95 * std::sqrt(P(i, i) / n);
    for (int j = 0; j < P.cols(); ++j)
      h.cov(i, j) = z95 * std::sqrt((P(i, i) * P(j, j) + P(i, j) * P(i, j)) / n);
  }
  return h;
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
  inline static statlin::ProblemInstance* problem_ = nullptr;
  inline static MonteCarloResult* mc_ = nullptr;
  inline static Moments* sl_ = nullptr;
};

}  // namespace statlin::testing
