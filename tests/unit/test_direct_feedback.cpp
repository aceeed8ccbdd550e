// Direct collocation on the partial-feedback problems (paper Problems 7 and 8)
// at a coarse grid: the staged start (gains held at 0, then freed) converges,
// the target and the chance constraints hold at every node, the variances stay
// non-negative, and the exported (absolute) law reproduces the solver's.
//
// Here the in-process tests; the long tests are in tests/regression/test_direct_feedback.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "direct/collocation.hpp"
#include "io/solution_file.hpp"
#include "moments/packing.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// The km / t reading of the weights with the printed mass variance (Q_scale =
// 1e-3, gain_penalty = 1e9): it converges at N = 30 in ~130 iterations, which
// keeps the test short; with the printed weights the gains grow without bound.
const std::vector<std::string> kReading = {"Q_scale=1e-3", "gain_penalty=1e9",
                                           "P0=[100,100,1,1,1600]"};

// The whole NLP (defects, chance constraints, covariance minors; objective),
// for each scheme, against central differences: the objective gradient, the Jacobian of g, and the
// Hessian of the Lagrangian sigma f + lambda.g as differences of its AD gradient.
TEST(DirectFeedback, CollocationNlpDerivativesMatchFiniteDifferences) {
  for (const Scheme scheme :
       {Scheme::trapezoidal, Scheme::hermite_simpson, Scheme::trapezoidal_hold}) {
    const ProblemInstance p = load_problem("powered_descent_chance", kReading);
    DirectOptions o;
    o.nodes = 4;
    o.scheme = scheme;
    const int points = scheme == Scheme::hermite_simpson ? 2 * o.nodes - 1 : o.nodes;
    auto nlp = make_collocation_nlp(p.ocp, o, default_initial_guess(p.ocp, points));
    const int n = nlp->num_variables(), m = nlp->num_constraints();
    Eigen::VectorXd x(n);
    nlp->initial_point(x.data());
    std::mt19937 rng(4242);
    std::uniform_real_distribution<double> d(-1.0, 1.0);
    // Nonzero gains (the start has none) and a perturbed trajectory.
    for (int i = 0; i < n; ++i) x(i) += 0.05 * d(rng) * std::max(1e-3, std::abs(x(i)));
    const int nw = p.ocp->nz() + p.ocp->nu();
    for (int q = 0; q < points; ++q)
      for (int i = 2; i < 10; ++i) x(q * nw + p.ocp->nz() + i) = 1e-3 * d(rng);
    Eigen::VectorXd lambda(m);
    for (int i = 0; i < m; ++i) lambda(i) = d(rng);
    const double sigma = 0.7;

    const auto& jr = nlp->jacobian_rows();
    const auto& jc = nlp->jacobian_cols();
    std::vector<double> jv(jr.size());
    nlp->jacobian_values(x.data(), jv.data());
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, n);
    for (std::size_t e = 0; e < jr.size(); ++e) J(jr[e], jc[e]) += jv[e];
    auto lagrangian_gradient = [&](const Eigen::VectorXd& xx) {
      Eigen::VectorXd g(n);
      nlp->objective_gradient(xx.data(), g.data());
      std::vector<double> v(jr.size());
      nlp->jacobian_values(xx.data(), v.data());
      Eigen::VectorXd out = sigma * g;
      for (std::size_t e = 0; e < jr.size(); ++e) out(jc[e]) += lambda(jr[e]) * v[e];
      return out;
    };
    const auto& hr = nlp->hessian_rows();
    const auto& hc = nlp->hessian_cols();
    std::vector<double> hv(hr.size());
    nlp->hessian_values(x.data(), sigma, lambda.data(), hv.data());
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    for (std::size_t e = 0; e < hr.size(); ++e) {
      H(hr[e], hc[e]) += hv[e];
      if (hr[e] != hc[e]) H(hc[e], hr[e]) += hv[e];
    }
    double worst_j = 0.0, worst_h = 0.0, worst_f = 0.0;
    Eigen::VectorXd gp(m), gm(m), grad(n);
    nlp->objective_gradient(x.data(), grad.data());
    for (int j = 0; j < n; ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(x(j)));
      Eigen::VectorXd xp = x, xm = x;
      xp(j) += h;
      xm(j) -= h;
      nlp->constraints(xp.data(), gp.data());
      nlp->constraints(xm.data(), gm.data());
      // Errors in units of the difference quotient's rounding floor plus a
      // relative part: the constraints reach 1e5 (P_yy P_mumu), so a plain
      // relative measure would test the rounding, not the derivative.
      const double fp = nlp->objective(xp.data()), fm = nlp->objective(xm.data());
      worst_f =
          std::max(worst_f, std::abs((fp - fm) / (2 * h) - grad(j)) /
                                (1e-12 * (1.0 + std::abs(fp)) / h + 1e-6 * std::abs(grad(j))));
      const Eigen::VectorXd dg = (gp - gm) / (2 * h);
      for (int i = 0; i < m; ++i) {
        const double floor = 1e-12 * (1.0 + std::abs(gp(i))) / h;
        worst_j = std::max(worst_j, std::abs(dg(i) - J(i, j)) / (floor + 1e-6 * std::abs(J(i, j))));
      }
      const Eigen::VectorXd lp = lagrangian_gradient(xp), lm = lagrangian_gradient(xm);
      const Eigen::VectorXd dl = (lp - lm) / (2 * h);
      for (int i = 0; i < n; ++i) {
        const double floor = 1e-12 * (1.0 + std::abs(lp(i))) / h;
        worst_h = std::max(worst_h, std::abs(dl(i) - H(i, j)) / (floor + 1e-5 * std::abs(H(i, j))));
      }
    }
    EXPECT_LE(worst_f, 1.0) << "objective gradient";
    EXPECT_LE(worst_j, 1.0) << "constraint Jacobian";
    EXPECT_LE(worst_h, 1.0) << "Lagrangian Hessian";
  }
}

TEST(DirectFeedback, FrozenControlsStayAtTheirStart) {
  const ProblemInstance p = load_problem("powered_descent_saturated", kReading);
  DirectOptions o;
  o.nodes = 15;
  o.frozen_controls = p.ocp->data().warm_start_frozen_controls;
  ASSERT_EQ(o.frozen_controls.size(), 8u);
  const DirectSolution sol = solve_collocation(p.ocp, o);
  ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
  EXPECT_EQ(sol.u.bottomRows(8).cwiseAbs().maxCoeff(), 0.0);
  // The command stays inside its margin around [umin, umax].
  const double margin = p.config.number("command_margin");
  EXPECT_LE(sol.u.row(0).maxCoeff(), p.config.number("umax") + margin + 1e-8);
  EXPECT_GE(sol.u.row(0).minCoeff(), p.config.number("umin") - margin - 1e-8);
}

}  // namespace
}  // namespace statlin::testing
