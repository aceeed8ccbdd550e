// The shooting function (shooting/shooting_function.hpp): its Jacobian from
// CVODES forward sensitivities against central differences of S, for single
// and multiple shooting, fixed and free tf; the equations at the analytic
// solution of the double integrator; and the layout of unknowns and equations.
//
// Here the in-process tests; the long tests are in tests/regression/test_indirect_shooting.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <sstream>

#include "core/derivative_check.hpp"
#include "io/solution_file.hpp"
#include "ocp/ocp_model.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "shooting/shooting_function.hpp"
#include "support/indirect_shooting_support.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {
namespace {

using testing::sci;

// Compares J(x) with Richardson-extrapolated central differences of S, in the
// unknowns scaled by max(1, |x_i|) and each equation scaled by the largest
// entry of its scaled Jacobian row (the equilibration the Newton solver uses)
// or by |S_i| where that is larger: an equation is only known to ~rtol times
// its own size, and H(tf) = lambda . F - l away from a solution is ~1e4 times
// its derivatives in Problem 5.
JacobianReport check_shooting_jacobian(ShootingFunction& shooting, const Eigen::VectorXd& x,
                                       double step = 1e-4) {
  JacobianReport r;
  Eigen::VectorXd S;
  Eigen::MatrixXd J;
  auto t0 = std::chrono::steady_clock::now();
  shooting.evaluate(x, S);
  r.evaluate_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  t0 = std::chrono::steady_clock::now();
  shooting.evaluate(x, S, J);
  r.jacobian_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Eigen::VectorXd col = x.cwiseAbs().cwiseMax(1.0);
  Eigen::VectorXd row(S.size());
  const Eigen::MatrixXd Js = J * col.asDiagonal();
  for (int i = 0; i < S.size(); ++i)
    row(i) = std::max({1e-300, Js.row(i).cwiseAbs().maxCoeff(), std::abs(S(i))});
  auto f = [&](const Eigen::VectorXd& v) {
    Eigen::VectorXd out;
    shooting.evaluate(v, out);
    return out;
  };
  r.check = testing::richardson_check(f, x, J, col, row, step);
  return r;
}

TEST(IndirectShooting, LayoutOfUnknownsAndEquations) {
  const auto p = load_problem("double_integrator", {"tf_free=true", "time_weight=1"});
  ShootingFunction shooting(p.ocp, tight(3));
  // lambda(0) (2), two interior nodes of (z, lambda) (4 each), tf.
  EXPECT_EQ(shooting.size(), 2 + 2 * 4 + 1);
  EXPECT_EQ(shooting.node_index(1), 2);
  EXPECT_EQ(shooting.node_index(2), 6);
  EXPECT_EQ(shooting.tf_index(), 10);
  EXPECT_EQ(shooting.unknown_names().front(), "lambda_m_x(0)");
  EXPECT_EQ(shooting.unknown_names().back(), "tf");
  EXPECT_EQ(shooting.equation_names()[8], "m_x(tf) = target");
  EXPECT_EQ(shooting.equation_names().back(), "H(tf) = 0");
  const auto open_loop = load_problem("powered_descent_open_loop", {});
  ShootingFunction single(open_loop.ocp, tight(1));
  EXPECT_EQ(single.size(), 21);  // docs/methods.md: (lambda(0), tf) for the 2-D descent
  EXPECT_EQ(single.equation_names()[4], "lambda_m_mu(tf) = -dPhi/dm_mu");
}

// At the closed-form extremal (lambda(0) = (-beta, alpha) in the convention of
// docs/methods.md) every equation vanishes, on one arc or several.
TEST(IndirectShooting, AnalyticExtremalOfTheDoubleIntegratorIsARoot) {
  const auto p = load_problem("double_integrator", {});
  const DoubleIntegrator model(p.config);
  const auto exact = model.analytic_solution(1.0);
  for (int arcs : {1, 4}) {
    ShootingFunction shooting(p.ocp, tight(arcs));
    const Eigen::VectorXd x = shooting.unknowns(exact.costate(0.0), 1.0);
    for (int k = 1; k < arcs; ++k) {
      const double t = shooting.node_s(k);
      EXPECT_LE((x.segment(shooting.node_index(k), 2) - exact.state(t)).cwiseAbs().maxCoeff(),
                1e-10);
      EXPECT_LE((x.segment(shooting.node_index(k) + 2, 2) - exact.costate(t)).cwiseAbs().maxCoeff(),
                1e-10);
    }
    Eigen::VectorXd S;
    shooting.evaluate(x, S);
    EXPECT_LE(S.cwiseAbs().maxCoeff(), 1e-10) << arcs << " arcs: S = " << S.transpose();
  }
}

// A deadline stops an integration from inside (an evaluation of S on Problem
// 7 has taken minutes), with a SolverError the Newton solve reports; cleared,
// the same evaluation succeeds.
TEST(IndirectShooting, DeadlineStopsAnIntegrationFromInside) {
  const auto p = load_problem("double_integrator", {});
  const DoubleIntegrator model(p.config);
  const auto exact = model.analytic_solution(1.0);
  ShootingFunction shooting(p.ocp, tight(1));
  const Eigen::VectorXd x = shooting.unknowns(exact.costate(0.0), 1.0);
  Eigen::VectorXd S;
  shooting.set_deadline(std::chrono::steady_clock::now() - std::chrono::seconds(1));
  try {
    shooting.evaluate(x, S);
    ADD_FAILURE() << "no SolverError past the deadline";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("wall-time limit"), std::string::npos) << e.what();
  }
  shooting.set_deadline(std::nullopt);
  shooting.evaluate(x, S);
  EXPECT_LE(S.cwiseAbs().maxCoeff(), 1e-10);
}

TEST(IndirectShooting, JacobianMatchesFiniteDifferencesOnTheDoubleIntegrator) {
  for (bool free_tf : {false, true}) {
    const auto p = load_problem("double_integrator",
                                free_tf ? std::vector<std::string>{"tf_free=true", "time_weight=1"}
                                        : std::vector<std::string>{});
    for (int arcs : {1, 3}) {
      ShootingFunction shooting(p.ocp, tight(arcs));
      Eigen::VectorXd x = shooting.unknowns(Eigen::Vector2d(7.0, 3.0), 1.7);
      // Away from the extremal: perturb the interior nodes so continuity is not satisfied.
      for (int k = 1; k < arcs; ++k) x.segment(shooting.node_index(k), 4).array() += 0.1 * k;
      const JacobianReport r = check_shooting_jacobian(shooting, x);
      ::testing::Test::RecordProperty(std::string("double_integrator_") +
                                          (free_tf ? "free" : "fixed") + "_" +
                                          std::to_string(arcs) + "_arcs_fd_error",
                                      sci(r.check.max_error));
      EXPECT_LE(r.check.max_error, 1e-6)
          << (free_tf ? "free" : "fixed") << " tf, " << arcs << " arcs: " << r.check.report();
    }
  }
}

// x1' = cos u, x2' = 1, l = w (u - 2 pi x2 - a x1)^2, x1(1) = 0.6, tf = 1: H =
// lambda1 cos u + lambda2 - l has a maximum near u = 0 and one near 2 pi
// (restart offsets +-2 pi); the penalty's centre c = 2 pi x2 + a x1 moves
// between them, and they are equally high where c = pi. u* switches there,
// at a time that depends on x1, hence on lambda(0): the flow of lambda jumps
// (lambda' = 2 w (u - c) (a, 2 pi) changes sign), and so does dY/dlambda(0).
struct SwitchingMaxima {
  static constexpr int nx = 2;
  static constexpr int nu = 1;
  static constexpr int nw_max = 1;
  static constexpr int nc = 0;
  static constexpr bool stochastic = false;
  static constexpr double w = 0.05, a = 0.5;
  SwitchingMaxima() {
    data_.name = "switching_maxima";
    data_.state_names = {"x1", "x2"};
    data_.control_names = {"u"};
    data_.m0 = Eigen::VectorXd::Zero(2);
    data_.P0 = data_.Q = data_.Qf = Eigen::MatrixXd::Zero(2, 2);
    data_.u_lower = Eigen::VectorXd::Constant(1, -1e300);
    data_.u_upper = Eigen::VectorXd::Constant(1, 1e300);
    data_.u_guess = Eigen::VectorXd::Zero(1);
    data_.target = {TargetComponent{0, 0.6}};
    data_.tf.free = false;
    data_.tf.value = 1.0;
    data_.control_maximisation.restart_offsets = {Eigen::VectorXd::Constant(1, 2 * M_PI),
                                                  Eigen::VectorXd::Constant(1, -2 * M_PI)};
  }
  const ProblemData& data() const { return data_; }
  template <class T>
  void f(const T*, const T* u, T* dx) const {
    using std::cos;
    dx[0] = cos(u[0]);
    dx[1] = T(1.0);
  }
  template <class T>
  void G(const T*, const T*, T* g) const {
    g[0] = g[1] = T(0.0);
  }
  template <class T>
  T running_cost(const T* x, const T* u) const {
    const T e = u[0] - 2 * M_PI * x[1] - a * x[0];
    return w * e * e;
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

// With the switch as an event and the sensitivities' jump there, the Jacobian
// is that of S; with the restarts inside the right-hand side it misses the
// jump's term. Newton then converges quadratically to an extremal whose
// control is the global maximiser of H at every sample.
TEST(IndirectShooting, BranchSwitchesAreEventsWithTheSensitivityJump) {
  const auto ocp = make_ocp(SwitchingMaxima());
  const Eigen::VectorXd x0 = Eigen::Vector2d(0.8, -0.1);
  ShootingFunction shooting(ocp, tight(1));
  const JacobianReport r = check_shooting_jacobian(shooting, x0);
  ASSERT_EQ(shooting.last_switch_times().size(), 1u);
  const double t_switch = shooting.last_switch_times()[0];
  EXPECT_GT(t_switch, 0.3);
  EXPECT_LT(t_switch, 0.5);
  ::testing::Test::RecordProperty("switching_fd_error", sci(r.check.max_error));
  EXPECT_LE(r.check.max_error, 1e-6) << r.check.report();

  ShootingOptions plain = tight(1);
  plain.branch_switching = false;
  ShootingFunction without_events(ocp, plain);
  const JacobianReport r_plain = check_shooting_jacobian(without_events, x0);
  EXPECT_GT(r_plain.check.max_error, 1e-3) << r_plain.check.report();

  Eigen::VectorXd x = x0, S;
  Eigen::MatrixXd J;
  std::vector<double> residuals;
  for (int it = 0; it < 20; ++it) {
    shooting.evaluate(x, S, J);
    residuals.push_back(S.norm());
    if (S.norm() < 1e-12) break;
    // Backtracking on |S| (a full step from x0 leaves the branch near u = 0).
    const Eigen::VectorXd dx = J.partialPivLu().solve(S);
    Eigen::VectorXd trial_S;
    double t = 1.0;
    for (; t > 1e-3; t *= 0.5) {
      try {
        shooting.evaluate(x - t * dx, trial_S);
      } catch (const SolverError&) {
        continue;
      }
      if (trial_S.norm() < S.norm()) break;
    }
    x -= t * dx;
  }
  ASSERT_LT(residuals.back(), 1e-12) << "residuals " << ::testing::PrintToString(residuals);
  // Quadratic: once below 1e-3, each residual is below 10 times the square of
  // the last, down to the integration's floor (rtol 1e-12).
  ::testing::Test::RecordProperty("switching_newton_residuals",
                                  ::testing::PrintToString(residuals));
  int quadratic_steps = 0;
  for (std::size_t i = 1; i < residuals.size(); ++i)
    if (residuals[i - 1] < 1e-3 && residuals[i - 1] > 1e-6) {
      ++quadratic_steps;
      EXPECT_LT(residuals[i], 10 * residuals[i - 1] * residuals[i - 1])
          << ::testing::PrintToString(residuals);
    }
  EXPECT_GE(quadratic_steps, 1) << ::testing::PrintToString(residuals);
  const Extremal e = shooting.extremal(x, 201);
  ASSERT_EQ(e.switch_t.size(), 1u);
  HamiltonianData d(*ocp);
  const Hamiltonian& h = shooting.hamiltonian();
  for (int j = 0; j < e.u.cols(); ++j) {
    const double Hstar = h.value(e.z.col(j).data(), e.costate.col(j).data(), e.u.col(j).data(), d);
    for (double v = -8.0; v <= 14.0; v += 2e-3)
      ASSERT_LE(h.value(e.z.col(j).data(), e.costate.col(j).data(), &v, d),
                Hstar + 1e-9 * (1 + std::abs(Hstar)))
          << "t = " << e.s[j] << ", u = " << v << " beats u* = " << e.u(0, j);
  }
}

}  // namespace
}  // namespace statlin::testing
