// Direct multiple shooting (IPOPT, CVODES sensitivities) and single shooting
// (NLopt SLSQP) on one discretisation: piecewise-constant controls, exact flow.
//
// Here the long tests; the tests that run the statlin binary and the in-process tests are in
// tests/cli/test_direct_multiple_shooting.cpp and tests/unit/test_direct_multiple_shooting.cpp.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include "core/derivative_check.hpp"
#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "support/direct_multiple_shooting_support.hpp"

namespace statlin::testing {
namespace {

TEST(MultipleShooting, OpenLoopPoweredDescentAgreesWithCollocation) {
  const auto p = load_problem("powered_descent_open_loop_as_printed", {});
  const double umin = p.config.number("umin"), umax = p.config.number("umax");
  const DirectSolution ms = shoot(p, 20);
  print("multiple shooting K = 20", ms);
  ASSERT_TRUE(ms.summary.converged) << ms.summary.report();
  const Eigen::VectorXd zf = ms.z.col(ms.z.cols() - 1);
  for (int i = 0; i < 4; ++i) EXPECT_LE(std::abs(zf(i)), 1e-6) << "target component " << i;
  for (int k = 0; k < ms.u.cols(); ++k) {
    const double n2 = ms.u.col(k).squaredNorm();
    EXPECT_GE(n2, umin * umin - 1e-8) << "node " << k;
    EXPECT_LE(n2, umax * umax + 1e-8) << "node " << k;
  }
  DirectOptions co;
  co.nodes = 41;
  const DirectSolution col = solve_collocation(p.ocp, co);
  print("collocation N = 41", col);
  ASSERT_TRUE(col.summary.converged) << col.summary.report();
  EXPECT_LT(std::abs(ms.tf - col.tf) / col.tf, 1e-2) << ms.tf << " vs " << col.tf;
  EXPECT_NEAR(ms.cost.fuel, -zf(4), 1e-9 * std::abs(zf(4)));
}

TEST(MultipleShooting, SlsqpSingleShootingSolvesTheSameNlp) {
  const auto p = load_problem("powered_descent_open_loop_as_printed", {});
  const DirectSolution ms = shoot(p, 10);
  print("multiple shooting K = 10", ms);
  ASSERT_TRUE(ms.summary.converged) << ms.summary.report();
  const DirectSolution ss = solve_single_shooting_nlopt(p.ocp, 10, 1e-10, 2000);
  print("single shooting SLSQP K = 10", ss);
  ASSERT_TRUE(ss.summary.converged) << ss.summary.termination;
  EXPECT_LT(std::abs(ss.tf - ms.tf) / ms.tf, 1e-4) << ss.tf << " vs " << ms.tf;
  EXPECT_LT(std::abs(ss.cost.total - ms.cost.total) / std::abs(ms.cost.total), 1e-4)
      << ss.cost.total << " vs " << ms.cost.total;
}

// The continuity rows' sensitivities (and the Simpson cost's gradient, as the
// last row) against central differences, in the variables of one interior
// interval (z_k, u_k) and tf, at a point off the feasible manifold. Compared in
// the NLP's own scaled units (IPOPT's user scaling: rows and variables by the
// states' magnitudes, the cost row by its largest entry), the measure in which
// CVODES' relative tolerance bounds the error: unscaled, a small entry next to
// a large state (dP_yz/du ~ 0.4 with P_yz ~ 1e4) shows the 1e-10 tolerance as 1e-6.
TEST(MultipleShooting, ContinuityJacobianMatchesFiniteDifferences) {
  const auto p = load_problem("powered_descent_open_loop_as_printed", {});
  MultipleShootingOptions o;
  o.intervals = 3;
  const InitialGuess guess = default_initial_guess(p.ocp, 4);
  MultipleShootingNlp nlp(p.ocp, o, guess);
  const int n = nlp.num_variables(), m = nlp.num_constraints(), nz = p.ocp->nz();
  double f_typ;
  std::vector<double> xs, gs;
  nlp.typical_magnitudes(f_typ, xs, gs);
  ASSERT_EQ(static_cast<int>(xs.size()), n);
  ASSERT_EQ(static_cast<int>(gs.size()), m);
  Eigen::VectorXd x(n);
  nlp.initial_point(x.data());
  const int k = 1;
  x.segment(nlp.u_index(k), p.ocp->nu()) << 0.3, 0.6;
  x(nlp.tf_index()) = 27.0;
  x.segment(nlp.z_index(k), nz) *= 1.01;
  std::vector<int> cols;
  for (int j = 0; j < nz + p.ocp->nu(); ++j) cols.push_back(nlp.z_index(k) + j);
  cols.push_back(nlp.tf_index());
  const int nk = static_cast<int>(cols.size());

  Eigen::VectorXd grad(n);
  nlp.objective_gradient(x.data(), grad.data());
  double cost_scale = 0.0;
  for (int j : cols) cost_scale = std::max(cost_scale, std::abs(grad(j) * xs[j]));
  auto f = [&](const Eigen::VectorXd& y) {
    Eigen::VectorXd xx = x;
    for (int j = 0; j < nk; ++j) xx(cols[j]) = y(j) * xs[cols[j]];
    Eigen::VectorXd out(m + 1);
    nlp.constraints(xx.data(), out.data());
    for (int i = 0; i < m; ++i) out(i) /= gs[i];
    out(m) = nlp.objective(xx.data()) / cost_scale;
    return out;
  };
  const Eigen::MatrixXd J = nlp.dense_jacobian(x.data());
  Eigen::MatrixXd analytic(m + 1, nk);
  Eigen::VectorXd y(nk);
  for (int j = 0; j < nk; ++j) {
    const int c = cols[j];
    for (int i = 0; i < m; ++i) analytic(i, j) = J(i, c) * xs[c] / gs[i];
    analytic(m, j) = grad(c) * xs[c] / cost_scale;
    y(j) = x(c) / xs[c];
  }
  // Continuity k-1 is the identity in z_k; continuity k carries the sensitivities.
  EXPECT_GT(analytic.block(k * nz, 0, nz, nz).cwiseAbs().maxCoeff(), 0.5);
  const DerivativeCheck c = check_jacobian_best_step(f, y, analytic);
  EXPECT_LE(c.max_error, 1e-6) << c.report();
}

// The difference Hessian of the Lagrangian sigma f + lambda . g against central
// differences of the Lagrangian's exact gradient (sensitivities), on Problem 8
// (feedback controls, chance constraints: every kind of block, including the
// last node's constraints on (z_K, u_{K-1})) with 3 intervals, in the NLP's
// scaled units. The two differ in step (sqrt(rtol) forward against the best
// central step) and in what is differenced (each interval's gradient against
// the whole Lagrangian's), and must agree to the forward difference's
// accuracy (~1e-6); entries outside the declared structure must be zero.
TEST(MultipleShooting, DifferenceHessianMatchesDifferencesOfTheLagrangianGradient) {
  const auto p = load_problem("powered_descent_chance", {});
  MultipleShootingOptions o;
  o.intervals = 3;
  const InitialGuess guess = default_initial_guess(p.ocp, 4);
  MultipleShootingNlp nlp(p.ocp, o, guess);
  const int n = nlp.num_variables(), m = nlp.num_constraints();
  double f_typ;
  std::vector<double> xs, gs;
  nlp.typical_magnitudes(f_typ, xs, gs);
  Eigen::VectorXd x(n);
  nlp.initial_point(x.data());
  // Off the feasible manifold, with gains so that the feedback terms are live.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  for (int k = 0; k < o.intervals; ++k)
    for (int i = 2; i < p.ocp->nu(); ++i) x(nlp.u_index(k) + i) = 2e-3 * d(rng);
  x.segment(nlp.z_index(2), p.ocp->nz()) *= 1.01;
  Eigen::VectorXd lambda(m);
  for (int i = 0; i < m; ++i) lambda(i) = f_typ * d(rng) / gs[i];
  const double sigma = 0.7;
  // The columns of the last interval (z_2, u_2), z_3 and tf: every block kind.
  std::vector<int> cols;
  for (int j = nlp.z_index(2); j < n; ++j) cols.push_back(j);
  const int nk = static_cast<int>(cols.size());
  const auto grad_lagrangian = [&](const Eigen::VectorXd& y) -> Eigen::VectorXd {
    Eigen::VectorXd xx = x;
    for (int j = 0; j < nk; ++j) xx(cols[j]) = y(j) * xs[cols[j]];
    Eigen::VectorXd g(n);
    nlp.objective_gradient(xx.data(), g.data());
    g = sigma * g + nlp.dense_jacobian(xx.data()).transpose() * lambda;
    Eigen::VectorXd out(nk);
    for (int j = 0; j < nk; ++j) out(j) = g(cols[j]) * xs[cols[j]] / f_typ;
    return out;
  };
  std::vector<double> values(nlp.hessian_rows().size());
  nlp.hessian_values(x.data(), sigma, lambda.data(), values.data());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (std::size_t e = 0; e < values.size(); ++e) {
    const int r = nlp.hessian_rows()[e], c = nlp.hessian_cols()[e];
    ASSERT_GE(r, c) << "IPOPT takes the lower triangle";
    const double v = values[e] * xs[r] * xs[c] / f_typ;
    H(r, c) += v;
    if (r != c) H(c, r) += v;
  }
  Eigen::MatrixXd Hk(nk, nk);
  Eigen::VectorXd y(nk);
  for (int j = 0; j < nk; ++j) {
    y(j) = x(cols[j]) / xs[cols[j]];
    for (int i = 0; i < nk; ++i) Hk(i, j) = H(cols[i], cols[j]);
  }
  // Gains of 2e-3 (scale 1 here) curve the Lagrangian strongly: a small central step.
  const Eigen::MatrixXd R = central_difference(grad_lagrangian, y, 1e-6);
  ASSERT_GT(Hk.cwiseAbs().maxCoeff(), 1e-3);
  // Each entry against the larger of its row's and its column's largest entry:
  // the entries span 1e-3 to 1e8 in these units, and a forward difference is
  // accurate relative to the curvature around an entry, not to the entry itself.
  const Eigen::VectorXd row_max = R.cwiseAbs().rowwise().maxCoeff();
  double worst = 0.0;
  int wi = 0, wj = 0;
  for (int i = 0; i < nk; ++i)
    for (int j = 0; j < nk; ++j) {
      const double e = std::abs(Hk(i, j) - R(i, j)) / std::max({row_max(i), row_max(j), 1e-12});
      if (e > worst) worst = e, wi = i, wj = j;
    }
  EXPECT_LE(worst, 1e-5) << "at (" << wi << ", " << wj << "): " << Hk(wi, wj) << " against "
                         << R(wi, wj);
}

// The intervals on several threads (each with its own integrator): the same
// iterates bit for bit, here through the difference Hessian's perturbed
// integrations too, on the open-loop descent (a few iterations suffice: any
// difference in any evaluation would show in x).
TEST(MultipleShooting, ThreadsGiveTheSameBits) {
  const auto p = load_problem("powered_descent_open_loop_as_printed", {});
  auto solve = [&](int threads) {
    MultipleShootingOptions o;
    o.intervals = 9;
    o.difference_hessian = true;
    o.ipopt.max_iter = 5;
    o.threads = threads;
    return solve_multiple_shooting(p.ocp, o);
  };
  const DirectSolution one = solve(1), three = solve(3);
  EXPECT_EQ(one.summary.iterations, 5);
  EXPECT_EQ(one.summary.iterations, three.summary.iterations);
  EXPECT_EQ(one.tf, three.tf);
  EXPECT_TRUE(one.z == three.z);
  EXPECT_TRUE(one.u == three.u);
  EXPECT_EQ(one.cost.total, three.cost.total);
}

}  // namespace
}  // namespace statlin::testing
