// The Hamiltonian of the indirect method (shooting/hamiltonian.hpp), for every
// registered problem: its gradient and Hessian against central differences,
// the state-costate flow's Jacobian (with the implicit du*/dY term) against
// central differences of the flow, the structure of a Hamiltonian flow, and
// the two control maximisations (closed form for the norm-bounded thrust,
// Newton with Legendre-Clebsch for smooth controls).
//
// Here the in-process tests; the long tests are in tests/regression/test_indirect_hamiltonian.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "core/derivative_check.hpp"
#include "ocp/ocp_model.hpp"
#include "problems/registry.hpp"
#include "shooting/hamiltonian.hpp"
#include "shooting/shooting_function.hpp"
#include "support/indirect_hamiltonian_support.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {
namespace {

using testing::sci;

// Keeps |u| strictly inside the thrust annulus of a norm-bounded problem.
void make_admissible(const ControlMaximisation& m, Eigen::VectorXd& u) {
  if (m.kind != ControlMaximisation::Kind::norm_bounded) return;
  const double n = u.norm();
  const double target = m.norm_min + (0.25 + 0.5 * std::fmod(n, 1.0)) * (m.norm_max - m.norm_min);
  u *= target / std::max(n, 1e-12);
}

TEST_P(IndirectHamiltonian, GradientAndHessianMatchFiniteDifferences) {
  const auto problem = load_problem(GetParam(), {});
  const auto ocp = problem.ocp;
  const int nz = ocp->nz(), nu = ocp->nu();
  const Config& c = problem.config;
  std::vector<ControlMaximisation> variants = {ocp->data().control_maximisation};
  if (ocp->nc() > 0 && variants[0].kind == ControlMaximisation::Kind::smooth) {
    variants.push_back(variants[0]);
    variants.back().barrier = 1e-2;  // the interior penalty on the path constraints
  }
  for (const auto& variant : variants) {
    const Hamiltonian h(ocp, variant);
    HamiltonianData d(*ocp);
    std::mt19937 rng(11);
    for (int trial = 0; trial < 3; ++trial) {
      testing::SamplePoint p =
          testing::sample_point(*ocp, rng, testing::Gains::normalized, 0, config_or(c, "umin", 0.2),
                                config_or(c, "umax", 0.8), config_or(c, "eps", 0.02));
      make_admissible(variant, p.u);
      const Eigen::VectorXd lambda = sample_costate(*ocp, p.z, rng);
      Eigen::VectorXd w(nz + nu);
      w << p.z, p.u;
      ASSERT_TRUE(std::isfinite(h.value(p.z.data(), lambda.data(), p.u.data(), d)))
          << GetParam() << ": the sample point lies outside the barrier's domain";
      h.hessian(p.z.data(), lambda.data(), p.u.data(), d);
      Eigen::MatrixXd grad(1, nz + nu);
      grad << d.Hz.transpose(), d.Hu.transpose();
      const Eigen::MatrixXd W = d.W;
      EXPECT_LE((W - W.transpose()).cwiseAbs().maxCoeff(), 1e-12 * (1 + W.cwiseAbs().maxCoeff()));
      // The u-u block alone (the Newton ascent's Hessian), barrier terms included.
      d.W.setZero();
      h.control_hessian(p.z.data(), lambda.data(), p.u.data(), d);
      EXPECT_LE((d.W.bottomRightCorner(nu, nu) - W.bottomRightCorner(nu, nu)).cwiseAbs().maxCoeff(),
                1e-12 * (1 + W.bottomRightCorner(nu, nu).cwiseAbs().maxCoeff()))
          << GetParam() << ": control_hessian against the u-u block of hessian";
      EXPECT_EQ(d.W.topLeftCorner(nz, nz + nu).cwiseAbs().maxCoeff(), 0.0)
          << "control_hessian writes the u-u block only";
      d.W = W;

      Eigen::VectorXd scale(nz + nu);
      scale << testing::state_scale(*ocp, p.z), testing::control_scale(*ocp, p.z.head(ocp->nx()));
      auto value = [&](const Eigen::VectorXd& v) {
        return Eigen::VectorXd::Constant(1, h.value(v.data(), lambda.data(), v.data() + nz, d));
      };
      const double hscale = std::max(1.0, std::abs(d.H));
      const DerivativeCheck g =
          testing::scaled_check(value, w, grad, scale, Eigen::VectorXd::Constant(1, hscale), 1e-5);
      RecordProperty("gradient_fd_error", sci(g.max_error));
      EXPECT_LE(g.max_error, 1e-7) << GetParam() << " gradient: " << g.report();

      auto gradient = [&](const Eigen::VectorXd& v) {
        h.gradient(v.data(), lambda.data(), v.data() + nz, d);
        Eigen::VectorXd out(nz + nu);
        out << d.Hz, d.Hu;
        return out;
      };
      // Entries of very different size (a gain's column next to a mass's):
      // each column gets its best step, as in test_node_hessian.cpp.
      const DerivativeCheck H = check_jacobian_best_step(
          [&](const Eigen::VectorXd& xi) {
            return Eigen::VectorXd(gradient(xi.cwiseProduct(scale)).cwiseProduct(scale) / hscale);
          },
          w.cwiseQuotient(scale), scale.asDiagonal() * W * scale.asDiagonal() / hscale);
      RecordProperty("hessian_fd_error", sci(H.max_error));
      EXPECT_LE(H.max_error, 3e-6) << GetParam() << " Hessian: " << H.report();
    }
  }
}

INSTANTIATE_TEST_SUITE_P(EveryProblem, IndirectHamiltonian, ::testing::ValuesIn(problem_names()),
                         [](const auto& info) { return info.param; });

// ---- the control maximisations --------------------------------------------------

TEST(IndirectControlMaximisation, SmoothNewtonFindsTheDoubleIntegratorControl) {
  // H = lambda1 v + lambda2 u - c - u^2/2: u* = lambda2 (the costate of docs/methods.md).
  const auto problem = load_problem("double_integrator", {"time_weight=0.5"});
  const Hamiltonian h(problem.ocp);
  HamiltonianData d(*problem.ocp);
  const Eigen::Vector2d z(0.3, -0.2), lambda(-4.0, 2.5);
  Eigen::VectorXd u = Eigen::VectorXd::Constant(1, -10.0);
  h.maximise(z.data(), lambda.data(), u.data(), d);
  EXPECT_NEAR(u(0), 2.5, 1e-14);
  EXPECT_LE(d.newton_iterations, 2);  // H is quadratic in u: one Newton step
  EXPECT_NEAR(h.value(z.data(), lambda.data(), u.data(), d),
              -4.0 * -0.2 + 2.5 * 2.5 - 0.5 - 0.5 * 2.5 * 2.5, 1e-14);
}

// The closed form rests on H(u) = H0 + <w, u> - c |u| (F affine in u but for
// the mass flow): check the identity at random controls, then that the
// maximiser beats 1000 sampled admissible controls.
TEST(IndirectControlMaximisation, NormBoundedClosedFormIsTheMaximum) {
  const auto problem =
      load_problem("powered_descent_open_loop", {"eps_b=0.1", "thrust_up_only=false"});
  const auto ocp = problem.ocp;
  const Hamiltonian h(ocp);
  ASSERT_EQ(h.maximisation().kind, ControlMaximisation::Kind::norm_bounded);
  HamiltonianData d(*ocp);
  const double a = h.maximisation().norm_min, b = h.maximisation().norm_max;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    testing::SamplePoint p = testing::sample_point(*ocp, rng, testing::Gains::raw, 0, a, b, 0.0);
    const Eigen::VectorXd lambda = sample_costate(*ocp, p.z, rng);
    auto H = [&](const Eigen::Vector2d& u) {
      return h.value_without_barrier(p.z.data(), lambda.data(), u.data(), d);
    };
    // H(u) - H(-u) = 2 <w, u> and H(u) + H(-u) = 2 (H0 - c |u|): affine in |u| along rays.
    const Eigen::Vector2d e0(1, 0), e1(0, 1);
    const double H0 = 2 * H(e0) - H(2 * e0);
    const double c = H0 + 0.5 * (H(e0) - H(-e0)) - H(e0);
    const Eigen::Vector2d w(0.5 * (H(e0) - H(-e0)), 0.5 * (H(e1) - H(-e1)));
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector2d u(U(rng), U(rng));
      EXPECT_NEAR(H(u), H0 + w.dot(u) - c * u.norm(), 1e-9 * (std::abs(H0) + w.norm() + 1));
    }
    Eigen::VectorXd u_star(2);
    h.maximise(p.z.data(), lambda.data(), u_star.data(), d);
    const double n = u_star.norm();
    EXPECT_GT(n, a);
    EXPECT_LT(n, b);
    EXPECT_NEAR(u_star.normalized().dot(w.normalized()), 1.0, 1e-12);
    const double best = h.value(p.z.data(), lambda.data(), u_star.data(), d);
    for (int k = 0; k < 1000; ++k) {
      const double r = a + (b - a) * (0.5 + 0.5 * U(rng));
      const double th = M_PI * U(rng);
      const Eigen::Vector2d u(r * std::cos(th), r * std::sin(th));
      ASSERT_LE(h.value(p.z.data(), lambda.data(), u.data(), d), best + 1e-9 * std::abs(best));
    }
    // Stationarity of H~ at u*: the closed form solves dH~/du = 0.
    h.gradient(p.z.data(), lambda.data(), u_star.data(), d);
    EXPECT_LE(d.Hu.norm(), 1e-8 * w.norm());
  }
}

// Problem 8's barrier on the chance constraints is -inf on their boundary,
// where a direct solution's controls sit (active constraints). A warm start
// there, or beyond it, moves inside first; the Newton ascent then finds the
// barrier maximum. With lambda_vz > 0 only: H~ = lambda_vz s sin(a) T/mu - l +
// barrier sum log c, maximal at a = pi/2, zero gains (the gain penalty; the
// margins do not depend on them at first order at zero gains), and s where the
// thrust's pay balances the barrier of the upper bound, between mid-range and umax.
TEST(IndirectControlMaximisation, BarrierWarmStartOnTheConstraintBoundaryMovesInside) {
  const auto problem = load_problem("powered_descent_chance", {});
  const auto ocp = problem.ocp;
  const Hamiltonian h(ocp);
  ASSERT_GT(h.maximisation().barrier, 0.0);
  HamiltonianData d(*ocp);
  const Eigen::VectorXd z = ocp->initial_state();
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(ocp->nz());
  lambda(3) = 1e-4;
  const double umin = problem.config.number("umin"), umax = problem.config.number("umax");
  for (double s0 : {umax, umax + 0.05, umin}) {
    SCOPED_TRACE("warm start s = " + sci(s0));
    Eigen::VectorXd u = ocp->data().u_guess;
    u(0) = s0;
    u(2) = 1e-3;  // a gain: the chance margins are violated too
    Eigen::VectorXd c(ocp->nc());
    ocp->path_constraints(z.data(), u.data(), c.data());
    ASSERT_LE(c.minCoeff(), 0.0) << "the warm start must lie on or beyond a boundary";
    try {
      h.maximise(z.data(), lambda.data(), u.data(), d);
    } catch (const std::exception& e) {
      FAIL() << e.what();
    }
    ocp->path_constraints(z.data(), u.data(), c.data());
    EXPECT_GT(c.minCoeff(), 0.0);
    EXPECT_GT(u(0), 0.5 * (umin + umax));
    EXPECT_LT(u(0), umax);
    EXPECT_NEAR(u(1), M_PI / 2, 1e-8);
    EXPECT_LE(u.tail(ocp->nu() - 2).cwiseAbs().maxCoeff(), 1e-10);
    // A maximum: no sampled control nearby does better.
    const double best = h.value(z.data(), lambda.data(), u.data(), d);
    std::mt19937 rng(7);
    std::normal_distribution<double> n(0.0, 1.0);
    for (int k = 0; k < 200; ++k) {
      Eigen::VectorXd v = u;
      v(0) += 1e-3 * n(rng);
      v(1) += 1e-3 * n(rng);
      for (int i = 2; i < ocp->nu(); ++i) v(i) += 1e-6 * n(rng);
      const double Hv = h.value(z.data(), lambda.data(), v.data(), d);
      if (std::isfinite(Hv)) {
        EXPECT_LE(Hv, best);
      }
    }
  }
}

TEST(IndirectControlMaximisation, SmoothMaximisationRefusesWhereThereIsNoMaximum) {
  // Without the command's box bound (a margin beyond reach), H has no maximum.
  const auto problem = load_problem("powered_descent_saturated", {"command_margin=1e6"});
  const auto ocp = problem.ocp;
  const Hamiltonian h(ocp);
  HamiltonianData d(*ocp);
  const Eigen::VectorXd z = ocp->initial_state();
  // lambda_vz large: thrusting up always pays, without the covariance terms to
  // stop it: the ascent runs up the saturation's asymptote until the curvature
  // there vanishes, and is refused with its reason.
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(ocp->nz());
  lambda(3) = 1e3;
  lambda(4) = 1.0;
  const Eigen::VectorXd u0 = ocp->data().u_guess;
  Eigen::VectorXd u = u0;
  try {
    h.maximise(z.data(), lambda.data(), u.data(), d);
    FAIL() << "returned u = " << u.transpose();
  } catch (const ControlMaximisationError& e) {
    const std::string what = e.what();
    EXPECT_TRUE(what.find("did not converge") != std::string::npos ||
                what.find("numerically singular") != std::string::npos ||
                what.find("Legendre-Clebsch") != std::string::npos)
        << what;
  }
  EXPECT_EQ(u, u0);  // unchanged on failure

  // A point where H~_uu has a positive eigenvalue: the Jacobian refuses too.
  std::mt19937 rng(2);
  bool found = false;
  for (int trial = 0; trial < 50 && !found; ++trial) {
    const Eigen::VectorXd l = sample_costate(*ocp, z, rng);
    Eigen::VectorXd v = u0;
    v(0) = 0.2 + 0.02 * (trial % 3);  // near umin, where the saturation is convex
    h.hessian(z.data(), l.data(), v.data(), d);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(d.W.bottomRightCorner(ocp->nu(), ocp->nu()));
    if (eig.eigenvalues().maxCoeff() <= 0.0) continue;
    found = true;
    Eigen::VectorXd Y(2 * ocp->nz()), dY(2 * ocp->nz());
    Y << z, l;
    Eigen::MatrixXd J(2 * ocp->nz(), 2 * ocp->nz());
    try {
      h.flow_jacobian(Y.data(), v.data(), dY.data(), J.data(), nullptr, d);
      FAIL() << "no Legendre-Clebsch failure reported";
    } catch (const ControlMaximisationError& e) {
      EXPECT_NE(std::string(e.what()).find("Legendre-Clebsch"), std::string::npos) << e.what();
    }
  }
  EXPECT_TRUE(found);
}

// x' = cos u, l = w (u - 1)^2: H(u) = lambda cos u - w (u - 1)^2 has a local
// maximum near every multiple of 2 pi; for lambda = 1, w = 0.05 the global one
// is near u = 0.05 (H ~ 0.95) and the one near 2 pi is lower (H ~ -0.41).
struct TwoMaxima {
  static constexpr int nx = 1;
  static constexpr int nu = 1;
  static constexpr int nw_max = 1;
  static constexpr int nc = 0;
  static constexpr bool stochastic = false;
  explicit TwoMaxima(std::vector<Eigen::VectorXd> offsets) {
    data_.name = "two_maxima";
    data_.state_names = {"x"};
    data_.control_names = {"u"};
    data_.m0 = Eigen::VectorXd::Zero(1);
    data_.P0 = data_.Q = data_.Qf = Eigen::MatrixXd::Zero(1, 1);
    data_.u_lower = Eigen::VectorXd::Constant(1, -1e300);
    data_.u_upper = Eigen::VectorXd::Constant(1, 1e300);
    data_.u_guess = Eigen::VectorXd::Zero(1);
    data_.control_maximisation.restart_offsets = std::move(offsets);
  }
  const ProblemData& data() const { return data_; }
  template <class T>
  void f(const T*, const T* u, T* dx) const {
    using std::cos;
    dx[0] = cos(u[0]);
  }
  template <class T>
  void G(const T*, const T*, T* g) const {
    g[0] = T(0.0);
  }
  template <class T>
  T running_cost(const T*, const T* u) const {
    return 0.05 * (u[0] - 1.0) * (u[0] - 1.0);
  }
  template <class T>
  T regularization(const T*) const {
    return T(0.0);
  }
  template <class T>
  T terminal_cost(const T*) const {
    return T(0.0);
  }
  template <class T>
  void path_constraints(const T*, const T*, const T*, T*) const {}
  void sde_drift(const double* x, const double* u, double* dx) const { f(x, u, dx); }
  double control_norm(const double*, const double* u) const { return std::abs(u[0]); }
  ProblemData data_;
};

// The restarts find the global maximum where the ascent from the warm start
// stops at a local one; the winner's chord factorisation serves the next call.
TEST(IndirectControlMaximisation, RestartOffsetsReachTheGlobalMaximum) {
  const double z = 0.0, lambda = 1.0;
  const Hamiltonian single(make_ocp(TwoMaxima({})));
  const Hamiltonian multi(make_ocp(TwoMaxima(
      {Eigen::VectorXd::Constant(1, 2 * M_PI), Eigen::VectorXd::Constant(1, -2 * M_PI)})));
  HamiltonianData ds(single.ocp()), dm(multi.ocp());
  double u_single = 6.0, u_multi = 6.0;
  single.maximise(&z, &lambda, &u_single, ds);
  multi.maximise(&z, &lambda, &u_multi, dm);
  // Stationary points of cos u - 0.05 (u - 1)^2: sin u = -0.1 (u - 1).
  EXPECT_NEAR(std::sin(u_single), -0.1 * (u_single - 1.0), 1e-12);
  EXPECT_NEAR(std::sin(u_multi), -0.1 * (u_multi - 1.0), 1e-12);
  EXPECT_GT(u_single, 5.5);
  EXPECT_LT(std::abs(u_multi), 0.5);
  const double H_single = single.value(&z, &lambda, &u_single, ds);
  const double H_multi = multi.value(&z, &lambda, &u_multi, dm);
  EXPECT_GT(H_multi, H_single + 1.0);
  // No control on a fine grid does better than the restarts' maximum.
  for (double v = -10.0; v <= 10.0; v += 1e-3)
    EXPECT_LE(multi.value(&z, &lambda, &v, dm), H_multi + 1e-12) << v;
  // Called again at its own result, the chords of the winner confirm it.
  double again = u_multi;
  multi.maximise(&z, &lambda, &again, dm);
  EXPECT_NEAR(again, u_multi, 1e-12);
}

// A restart point (absolute, NaN components from the warm start) reaches the
// global maximum that no offset of the warm start does.
TEST(IndirectControlMaximisation, RestartPointsReachTheGlobalMaximum) {
  const double z = 0.0, lambda = 1.0;
  TwoMaxima with_point({Eigen::VectorXd::Constant(1, 0.5)});  // an offset that stays local
  with_point.data_.control_maximisation.restart_points = {Eigen::VectorXd::Constant(1, 0.0)};
  const Hamiltonian multi(make_ocp(with_point));
  const Hamiltonian offset_only(make_ocp(TwoMaxima({Eigen::VectorXd::Constant(1, 0.5)})));
  HamiltonianData dm(multi.ocp()), d1(offset_only.ocp());
  double u_point = 6.0, u_offset = 6.0;
  multi.maximise(&z, &lambda, &u_point, dm);
  offset_only.maximise(&z, &lambda, &u_offset, d1);
  EXPECT_LT(std::abs(u_point), 0.5);
  EXPECT_GT(u_offset, 5.5);
  EXPECT_EQ(multi.restart_count(), 2);
  // A NaN component takes the warm start's value.
  TwoMaxima nan_point({});
  nan_point.data_.control_maximisation.restart_points = {Eigen::VectorXd::Constant(1, NAN)};
  const Hamiltonian h_nan(make_ocp(nan_point));
  Eigen::VectorXd start;
  h_nan.restart_start(0, Eigen::VectorXd::Constant(1, 6.0), start);
  EXPECT_EQ(start(0), 6.0);
}

// angle_restarts = n: the thrust angle turned by 2 pi k / (n + 1) in (-pi, pi],
// the smaller turns first; n = 3 is the +-pi/2, pi of before.
TEST(IndirectControlMaximisation, AngleRestartsFollowTheConfig) {
  for (const char* problem : {"powered_descent_saturated", "powered_descent_chance"}) {
    const auto p3 = load_problem(problem, {});
    const auto& o3 = p3.ocp->data().control_maximisation.restart_offsets;
    ASSERT_EQ(o3.size(), 3u) << problem;
    EXPECT_NEAR(o3[0](1), M_PI / 2, 1e-15);
    EXPECT_NEAR(o3[1](1), -M_PI / 2, 1e-15);
    EXPECT_NEAR(std::abs(o3[2](1)), M_PI, 1e-15);
    for (const auto& o : o3) EXPECT_EQ(o.norm(), std::abs(o(1)));  // the angle alone
    ASSERT_EQ(p3.ocp->data().control_maximisation.restart_points.size(), 1u);
    EXPECT_TRUE(std::isnan(p3.ocp->data().control_maximisation.restart_points[0](1)));
    const auto p11 = load_problem(problem, {"angle_restarts=11"});
    const auto& o11 = p11.ocp->data().control_maximisation.restart_offsets;
    ASSERT_EQ(o11.size(), 11u);
    for (std::size_t k = 1; k < o11.size(); ++k)
      EXPECT_LE(std::abs(o11[k - 1](1)), std::abs(o11[k](1)) + 1e-12);
    EXPECT_TRUE(load_problem(problem, {"angle_restarts=0"})
                    .ocp->data()
                    .control_maximisation.restart_offsets.empty());
    EXPECT_THROW(load_problem(problem, {"angle_restarts=-1"}), InputError);
  }
}

TEST(IndirectControlMaximisation, NormBoundedRefusesTheBangBangLimit) {
  const auto problem = load_problem("powered_descent_open_loop", {});
  ControlMaximisation m = problem.ocp->data().control_maximisation;
  m.eps_b = 0.0;
  EXPECT_THROW(Hamiltonian(problem.ocp, m), InputError);
}

// thrust_up_only (u_z >= 0): where w points down, the best admissible
// direction is horizontal and u_z is held at 0; u* still beats 1000 samples
// of the admissible half annulus, and du_z*/dY = 0 there.
TEST(IndirectControlMaximisation, NormBoundedHonoursASignConstraint) {
  const auto problem = load_problem("powered_descent_open_loop", {"thrust_up_only=true"});
  const auto ocp = problem.ocp;
  ASSERT_EQ(ocp->data().u_lower(1), 0.0);
  const Hamiltonian h(ocp);
  HamiltonianData d(*ocp);
  const double a = h.maximisation().norm_min, b = h.maximisation().norm_max;
  FlowPoint p;
  p.Y.resize(2 * ocp->nz());
  p.Y.head(ocp->nz()) = ocp->initial_state();
  std::mt19937 rng(8);
  p.Y.tail(ocp->nz()) = sample_costate(*ocp, p.Y.head(ocp->nz()), rng);
  p.Y(ocp->nz() + 3) = -50.0;  // lambda_vz < 0: w points down
  p.u = Eigen::Vector2d::Zero();
  h.maximise(p.Y.data(), p.Y.data() + ocp->nz(), p.u.data(), d);
  EXPECT_EQ(p.u(1), 0.0);
  EXPECT_GT(std::abs(p.u(0)), a);
  const double* z = p.Y.data();
  const double* l = p.Y.data() + ocp->nz();
  const double best = h.value(z, l, p.u.data(), d);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int k = 0; k < 1000; ++k) {
    const double r = a + (b - a) * U(rng), th = M_PI * U(rng);
    const Eigen::Vector2d u(r * std::cos(th), r * std::sin(th));
    ASSERT_LE(h.value(z, l, u.data(), d), best + 1e-9 * std::abs(best));
  }
  Eigen::MatrixXd Ud;
  const DerivativeCheck check = check_flow_jacobian(h, p, &Ud);
  EXPECT_LE(check.max_error, 1e-6) << check.report();
  EXPECT_EQ(Ud.row(1).cwiseAbs().maxCoeff(), 0.0);
}

// ---- H is a first integral ----------------------------------------------------

// Along an extremal of an autonomous problem H~ is constant (d/dt H~ = H~_u u' = 0).
void expect_constant_hamiltonian(const std::string& name, const std::vector<std::string>& set,
                                 const Eigen::VectorXd& costate0, double tf) {
  const auto problem = load_problem(name, set);
  ShootingOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-12;
  ShootingFunction shooting(problem.ocp, o);
  Eigen::VectorXd x = shooting.unknowns(costate0, tf);
  const Extremal e = shooting.extremal(x, 41);
  const double H0 = e.hamiltonian(0);
  const double drift = (e.hamiltonian.array() - H0).abs().maxCoeff();
  ::testing::Test::RecordProperty(name + "_relative_H_drift", sci(drift / std::abs(H0)));
  EXPECT_LE(drift, 1e-8 * std::abs(H0)) << name << ": H(0) = " << H0;
}

TEST(IndirectHamiltonianFlow, HamiltonianIsConstantAlongExtremals) {
  expect_constant_hamiltonian("double_integrator", {"time_weight=1"}, Eigen::Vector2d(3.0, 2.0),
                              2.0);
  {
    const auto p = load_problem("linear_oscillator", {});
    Eigen::VectorXd l0 = -Eigen::VectorXd::LinSpaced(p.ocp->nz(), 0.5, 2.0);
    expect_constant_hamiltonian("linear_oscillator", {}, l0, 2.0);
  }
  {
    const auto p = load_problem("powered_descent_open_loop", {"eps_b=0.1"});
    Eigen::VectorXd phi(p.ocp->nz());
    p.ocp->terminal_cost_gradient(p.ocp->initial_state().data(), phi.data());
    Eigen::VectorXd l0 = -phi;
    l0.head(4) << 1.0, 2.0, 20.0, 60.0;
    expect_constant_hamiltonian("powered_descent_open_loop", {"eps_b=0.1"}, l0, 20.0);
  }
}

}  // namespace
}  // namespace statlin::testing
