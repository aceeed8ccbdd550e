// The shooting function (shooting/shooting_function.hpp): its Jacobian from
// CVODES forward sensitivities against central differences of S, for single
// and multiple shooting, fixed and free tf; the equations at the analytic
// solution of the double integrator; and the layout of unknowns and equations.
//
// Here the long tests; the in-process tests are in tests/unit/test_indirect_shooting.cpp.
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

// The same (and the same scalings) in random directions d (entries +-1 in the scaled unknowns): J d
// against Richardson-extrapolated central differences of S along d. Each
// direction mixes every column, at 4 evaluations of S instead of 4 per column.
JacobianReport check_shooting_directions(ShootingFunction& shooting, const Eigen::VectorXd& x,
                                         int directions, double step) {
  JacobianReport r;
  Eigen::VectorXd S;
  Eigen::MatrixXd J;
  auto t0 = std::chrono::steady_clock::now();
  shooting.evaluate(x, S, J);
  r.jacobian_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Eigen::VectorXd col = x.cwiseAbs().cwiseMax(1.0);
  const Eigen::MatrixXd Js = J * col.asDiagonal();
  Eigen::VectorXd row(S.size());
  for (int i = 0; i < S.size(); ++i)
    row(i) = std::max({1e-300, Js.row(i).cwiseAbs().maxCoeff(), std::abs(S(i))});
  std::mt19937 rng(17);
  std::uniform_int_distribution<int> sign(0, 1);
  Eigen::MatrixXd D(x.size(), directions);
  for (int j = 0; j < directions; ++j)
    for (int i = 0; i < x.size(); ++i) D(i, j) = sign(rng) ? 1.0 : -1.0;
  // g(t) = S(x + diag(col) D t) / row, differenced at t = 0.
  auto g = [&](const Eigen::VectorXd& t) {
    Eigen::VectorXd out;
    shooting.evaluate(x + col.asDiagonal() * (D * t), out);
    return Eigen::VectorXd(out.cwiseQuotient(row));
  };
  const Eigen::MatrixXd analytic = row.cwiseInverse().asDiagonal() * Js * D;
  const Eigen::VectorXd t0v = Eigen::VectorXd::Zero(directions);
  // The rows mix terms of very different size (H(tf) cancels large products):
  // as in check_jacobian_best_step, each direction keeps the closest of three
  // steps; a wrong derivative disagrees at all of them.
  Eigen::MatrixXd best = Eigen::MatrixXd::Constant(analytic.rows(), directions, NAN);
  Eigen::VectorXd best_error = Eigen::VectorXd::Constant(directions, INFINITY);
  for (double h : {step, step / 3, step / 10}) {
    const Eigen::MatrixXd d1 = central_difference(g, t0v, h);
    const Eigen::MatrixXd d2 = central_difference(g, t0v, 0.5 * h);
    const Eigen::MatrixXd rich = (4.0 * d2 - d1) / 3.0;
    for (int j = 0; j < directions; ++j) {
      const double e = compare_jacobians(analytic.col(j), rich.col(j)).max_error;
      if (e < best_error(j)) {
        best_error(j) = e;
        best.col(j) = rich.col(j);
      }
    }
  }
  r.check = compare_jacobians(analytic, best);
  return r;
}

// Problem 5 with the barrier eps_b = 0.1: a costate shaped like a real one
// (lambda_mu = 1, lambda_P = -Qf from the transversality at t = 0, multipliers
// on r and v), free tf, single and two-arc shooting. The thrust direction is
// free (as printed): with u_z >= 0 this arbitrary costate reaches a point where
// w points down and w_y changes sign, and u* jumps from one horizontal
// direction to the other, where S has no derivative.
TEST(IndirectShooting, JacobianMatchesFiniteDifferencesOnTheOpenLoopDescent) {
  const auto p = load_problem("powered_descent_open_loop", {"eps_b=0.1", "thrust_up_only=false"});
  const auto& ocp = *p.ocp;
  Eigen::VectorXd phi(ocp.nz());
  ocp.terminal_cost_gradient(ocp.initial_state().data(), phi.data());
  Eigen::VectorXd l0 = -phi;
  l0.head(4) << 1.0, 2.0, 20.0, 60.0;
  for (int arcs : {1, 2}) {
    ShootingFunction shooting(p.ocp, tight(arcs));
    Eigen::VectorXd x = shooting.unknowns(l0, 10.0);
    shooting.set_typical_magnitudes(x);
    const JacobianReport r = check_shooting_directions(shooting, x, 3, 1e-3);
    ::testing::Test::RecordProperty("open_loop_" + std::to_string(arcs) + "_arcs_fd_error",
                                    sci(r.check.max_error));
    ::testing::Test::RecordProperty("open_loop_" + std::to_string(arcs) + "_arcs_jacobian_s",
                                    sci(r.jacobian_s));
    EXPECT_LE(r.check.max_error, 1e-6) << arcs << " arcs: " << r.check.report();
  }
}

// Problem 7's extremal at eps = 0.02 (data/p7_extremal_eps002.json) as 20-arc
// unknowns, with its controls as the maximisation's warm starts; moved off the
// root by `scale` (as a Newton iterate is).
struct Problem7Start {
  ProblemInstance problem = load_problem("powered_descent_saturated", {});
  StoredSolution stored =
      read_solution(std::string(STATLIN_SOURCE_DIR) + "/data/p7_extremal_eps002.json");
  Eigen::VectorXd unknowns(ShootingFunction& S, double scale) const {
    S.set_control_guess(stored.guess.s,
                        problem.ocp->import_controls(stored.guess.z, stored.guess.u));
    const Eigen::VectorXd x =
        S.unknowns(stored.costate0, stored.tf, stored.guess.s, stored.guess.z, stored.costate);
    S.set_typical_magnitudes(x);
    return scale * x;
  }
};

// Arcs on two threads: S, its Jacobian, the switch times and the extremal are
// the same bits as on one (each arc forgets the chord factorisations of the
// arc its workspace integrated before).
TEST(IndirectShooting, ThreadsGiveTheSameBits) {
  const Problem7Start p7;
  ShootingOptions one;
  one.arcs = 20;
  ShootingOptions two = one;
  two.threads = 2;
  ShootingFunction serial(p7.problem.ocp, one), parallel(p7.problem.ocp, two);
  const Eigen::VectorXd x = p7.unknowns(serial, 1.001);
  ASSERT_EQ(p7.unknowns(parallel, 1.001), x);
  Eigen::VectorXd S1, S2;
  Eigen::MatrixXd J1, J2;
  serial.evaluate(x, S1, J1);
  parallel.evaluate(x, S2, J2);
  EXPECT_EQ(S1, S2);
  EXPECT_EQ(J1, J2);
  EXPECT_EQ(serial.last_switch_times(), parallel.last_switch_times());
  EXPECT_FALSE(serial.last_switch_times().empty());
  const Extremal e1 = serial.extremal(x, 11), e2 = parallel.extremal(x, 11);
  EXPECT_EQ(e1.z, e2.z);
  EXPECT_EQ(e1.costate, e2.costate);
  EXPECT_EQ(e1.u, e2.u);
  EXPECT_EQ(e1.s, e2.s);
  EXPECT_EQ(e1.switch_t, e2.switch_t);
  // The extremal's outputs are interpolated inside the steps S takes: the same switches.
  ASSERT_EQ(e1.switch_t.size(), serial.last_switch_times().size());
  Eigen::VectorXd S0;
  serial.evaluate(x, S0);
  for (std::size_t i = 0; i < e1.switch_t.size(); ++i)
    EXPECT_NEAR(e1.switch_t[i], serial.last_switch_times()[i], 1e-6);
}

// With branch_search_interval = 0.002 the restarts that only found the
// current maximum again are repeated every 0.002 of normalised time instead of
// at every step (3x fewer ascents on Problem 7): at the extremal and at a 1%
// perturbation of it, S and the switches agree with the search at every step
// (the default) to the integration's accuracy.
TEST(IndirectShooting, SparserBranchSearchFindsTheSameSwitches) {
  const Problem7Start p7;
  ShootingOptions every_step;
  every_step.arcs = 20;
  every_step.threads = 2;
  ShootingOptions sparse = every_step;
  sparse.branch_search_interval = 0.002;
  ShootingFunction a(p7.problem.ocp, every_step), b(p7.problem.ocp, sparse);
  for (double scale : {1.0, 1.01}) {
    const Eigen::VectorXd x = p7.unknowns(a, scale);
    ASSERT_EQ(p7.unknowns(b, scale), x);
    Eigen::VectorXd Sa, Sb;
    a.evaluate(x, Sa);
    b.evaluate(x, Sb);
    ASSERT_EQ(a.last_switch_times().size(), b.last_switch_times().size()) << "scale " << scale;
    for (std::size_t i = 0; i < a.last_switch_times().size(); ++i)
      EXPECT_NEAR(a.last_switch_times()[i], b.last_switch_times()[i], 1e-9) << "scale " << scale;
    const double gap = (Sa - Sb).cwiseAbs().maxCoeff();
    ::testing::Test::RecordProperty(scale == 1.0 ? "gap_at_extremal" : "gap_perturbed", sci(gap));
    EXPECT_LE(gap, 1e-8 * (1.0 + Sa.cwiseAbs().maxCoeff())) << "scale " << scale;
  }
}

// A cap on the switches of one arc ends a chattering integration early, as a
// SolverError naming the arc (what the Newton solver treats as recoverable).
// Problem 7's extremal switches on some arc, so a cap of 0 must trip there.
TEST(IndirectShooting, TooManySwitchesOnAnArcEndItsIntegration) {
  const Problem7Start p7;
  ShootingOptions capped;
  capped.arcs = 20;
  capped.threads = 2;
  capped.max_switches_per_arc = 0;
  ShootingFunction f(p7.problem.ocp, capped);
  Eigen::VectorXd S;
  try {
    f.evaluate(p7.unknowns(f, 1.0), S);
    ADD_FAILURE() << "no SolverError with the cap at 0";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("more than 0 switches between maxima of H on arc"),
              std::string::npos)
        << e.what();
  }
  capped.max_switches_per_arc = -1;
  EXPECT_THROW(ShootingFunction(p7.problem.ocp, capped), InputError);
}

}  // namespace
}  // namespace statlin::testing
