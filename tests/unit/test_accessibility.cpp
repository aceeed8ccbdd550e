// The accessibility test of the paper's §4.2 (src/diagnostics/accessibility.hpp):
// the jets and Lie brackets against finite differences, the paper's results
// (the Lemma: rank <= 9 open loop; the Remark: the unperturbed rank is 5; the
// partial feedback: 20), linear systems below target, a nonlinear system
// checked by hand, and the `statlin accessibility` command.
//
// Finite differences are taken in the scaled coordinates h of the jets
// (x = m + S h), where the fields and their derivatives are O(1) or smaller.
// A central step of 1e-5 then has truncation error ~1e-10 times a third
// derivative of O(1) and rounding error ~1e-16 / 1e-5 = 1e-11 per level, so a
// tolerance of 1e-6 keeps a margin of 1e3 for one nested difference (measured
// in this build: <= 1.1e-10 over all checks); a wrong term of a bracket (a
// sign, DX^T for DX) is O(|field|) ~ 1e-3..1.
//
// Here the in-process tests; the tests that run the statlin binary are in
// tests/cli/test_accessibility.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/derivative_check.hpp"
#include "core/errors.hpp"
#include "diagnostics/accessibility.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// x' = x^2 + u (n = 1, target 2). By hand: differences are the constant field
// c, with image (c, 0); [f_a, f_b] = f_b' f_a - f_a' f_b = 2x (u_a - u_b), with
// X = 2cx, DX + DX^T = 4c, image (2cx, 4c). The two are independent at every x
// (also at x = 0), so the condition holds with rank 2 everywhere.
struct QuadraticDrift {
  static constexpr int nx = 1, nu = 1;
  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    dx[0] = x[0] * x[0] + u[0];
  }
};

// A unicycle (px, py, theta)' = (v cos theta, v sin theta, w), target 9. By
// hand, with (c, s) = (cos theta, sin theta) and images (X | S11, S12, S13,
// S22, S23, S33) of S = DX + DX^T: differences span e = (c, s, 0) with image
// (c, s, 0 | 0, 0, -s, 0, c, 0) and (0, 0, 1) with image (0, 0, 1 | 0);
// [f_1, f_2] = (v2 w1 - v1 w2) e' with e' = (-s, c, 0), image
// (-s, c, 0 | 0, 0, -c, 0, -s, 0); [f, e'] = -w e brings nothing new. So the
// rank is 3 = n: the unperturbed system is accessible, its SL fails the
// condition (every S is fixed by its X).
struct Unicycle {
  static constexpr int nx = 3, nu = 2;
  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    using std::cos;
    using std::sin;
    dx[0] = u[0] * cos(x[2]);
    dx[1] = u[0] * sin(x[2]);
    dx[2] = u[1];
  }
};

AccessibilityProblem problem_named(const std::string& name,
                                   const std::vector<std::string>& overrides = {}) {
  const ProblemInstance p = load_problem(name, overrides);
  return p.entry.accessibility(p.config);
}

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(v.size()));
  int i = 0;
  for (double a : v) x(i++) = a;
  return x;
}

// ---- jets and brackets against finite differences ---------------------------------------

// The field S^-1 f(m + S h, u) as a function of h.
Eigen::VectorXd scaled_field(const VectorFieldFamily& F, const Eigen::VectorXd& m,
                             const Eigen::VectorXd& S, const Eigen::VectorXd& u,
                             const Eigen::VectorXd& h) {
  const Eigen::VectorXd x = m + S.cwiseProduct(h);
  Eigen::VectorXd dx(F.nx());
  F.evaluate(x.data(), u.data(), dx.data());
  return dx.cwiseQuotient(S);
}

// Value and Jacobian (in h) of a degree >= 1 jet.
Eigen::VectorXd jet_value(const PolynomialField& p) {
  return p.coeff.row(0).transpose();
}
Eigen::MatrixXd jet_jacobian(const PolynomialField& p) {
  // Rows 1..n of a graded table are the degree-1 monomials, in the table's order.
  const int n = static_cast<int>(p.coeff.cols());
  const MultiIndexTable table(n, 1);
  Eigen::MatrixXd J(n, n);
  for (int j = 0; j < n; ++j) J.col(j) = p.coeff.row(table.raised(0, j)).transpose();
  return J;
}

class BracketsAgainstFiniteDifferences : public ::testing::TestWithParam<std::string> {};

// Taylor coefficients: the degree-1 part against central differences of f, and
// the degree-2 part against central differences of the AD Jacobian.
TEST_P(BracketsAgainstFiniteDifferences, TaylorCoefficients) {
  const AccessibilityProblem acc = problem_named(GetParam());
  const auto& F = *acc.fields;
  const auto& S = acc.sampling.state_scale;
  const auto controls = sample_controls(acc.sampling, 3, 7);
  const auto points = sample_points(acc.sampling, 2, 7);
  const int n = F.nx();
  for (const auto& m : points)
    for (const auto& u : controls) {
      const MultiIndexTable table(n, 2);
      const PolynomialField p = F.taylor(m.data(), u.data(), S.data(), 2, table);
      const Eigen::VectorXd h0 = Eigen::VectorXd::Zero(n);
      auto field = [&](const Eigen::VectorXd& h) { return scaled_field(F, m, S, u, h); };
      EXPECT_LT((jet_value(p) - field(h0)).cwiseAbs().maxCoeff(), 1e-13);
      const auto c1 = check_jacobian(field, h0, jet_jacobian(p), 1e-5);
      EXPECT_LT(c1.max_error, 1e-6) << c1.report();
      // d/dh_j of Jacobian column k is alpha! times the coefficient of h_j h_k.
      for (int k = 0; k < n; ++k) {
        auto column = [&](const Eigen::VectorXd& h) -> Eigen::VectorXd {
          const Eigen::VectorXd x = m + S.cwiseProduct(h);
          const PolynomialField q =
              F.taylor(x.data(), u.data(), S.data(), 1, MultiIndexTable(n, 1));
          return jet_jacobian(q).col(k);
        };
        Eigen::MatrixXd H(n, n);
        for (int j = 0; j < n; ++j) {
          std::vector<int> alpha(n, 0);
          ++alpha[j];
          ++alpha[k];
          H.col(j) = p.coeff.row(table.index(alpha.data())).transpose() * (j == k ? 2.0 : 1.0);
        }
        const auto c2 = check_jacobian(column, h0, H, 1e-5);
        EXPECT_LT(c2.max_error, 1e-6) << "column " << k << ": " << c2.report();
      }
    }
}

// [X, Y](m) = DY X - DX Y with the Jacobians by central differences, for
// right-nested words of depth 1..3: the inner bracket's values at shifted
// points come from the (already checked) shorter word, so each depth is
// checked against differences of the one below; and each bracket's own
// derivative (the DX the condition needs) against differences of its values.
TEST_P(BracketsAgainstFiniteDifferences, NestedBrackets) {
  const AccessibilityProblem acc = problem_named(GetParam());
  const auto& F = *acc.fields;
  const auto& S = acc.sampling.state_scale;
  const auto controls = sample_controls(acc.sampling, 4, 11);
  const Eigen::VectorXd m = sample_points(acc.sampling, 1, 11)[0];
  const int n = F.nx();
  const Eigen::VectorXd h0 = Eigen::VectorXd::Zero(n);
  int nonzero = 0;
  for (int length = 2; length <= 4; ++length) {
    std::vector<Eigen::VectorXd> word(controls.begin(), controls.begin() + length);
    const PolynomialField B = nested_bracket(F, m, word, S);
    const std::vector<Eigen::VectorXd> inner(word.begin() + 1, word.end());
    auto inner_value = [&](const Eigen::VectorXd& h) -> Eigen::VectorXd {
      return jet_value(nested_bracket(F, m + S.cwiseProduct(h), inner, S));
    };
    auto outer_field = [&](const Eigen::VectorXd& h) { return scaled_field(F, m, S, word[0], h); };
    const Eigen::VectorXd Y = inner_value(h0), X = outer_field(h0);
    const Eigen::VectorXd fd = central_difference(inner_value, h0, 1e-5) * X -
                               central_difference(outer_field, h0, 1e-5) * Y;
    const auto cv = compare_jacobians(jet_value(B), fd);
    EXPECT_LT(cv.max_error, 1e-6) << "depth " << length - 1 << ": " << cv.report();
    if (jet_value(B).norm() > 1e-8) ++nonzero;
    auto value = [&](const Eigen::VectorXd& h) -> Eigen::VectorXd {
      return jet_value(nested_bracket(F, m + S.cwiseProduct(h), word, S));
    };
    const auto cd = check_jacobian(value, h0, jet_jacobian(B), 1e-5);
    EXPECT_LT(cd.max_error, 1e-6) << "D of depth " << length - 1 << ": " << cd.report();
  }
  // A bracket that vanishes identically (depth >= 2 of the double integrator:
  // [f, c] = -A c = 0 for its constant differences c) agrees with its
  // differences trivially; a problem all of whose brackets vanish has nothing
  // to check here.
  RecordProperty("nonvanishing_depths", nonzero);
  if (nonzero == 0) GTEST_SKIP() << "every bracket of " << GetParam() << " vanishes";
}

std::vector<std::string> problem_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(Problems, BracketsAgainstFiniteDifferences,
                         ::testing::ValuesIn(problem_names()));

TEST(LieBracket, HandComputedPolynomialFields) {
  // X = (x2, 0), Y = (0, x1^2) on R^2: DY X - DX Y = (0, 2 x1 x2) - (x1^2, 0).
  const MultiIndexTable t(2, 3);
  auto at = [&](int a1, int a2) {
    const int alpha[2] = {a1, a2};
    return t.index(alpha);
  };
  PolynomialField X{3, Eigen::MatrixXd::Zero(t.size(3), 2)};
  PolynomialField Y = X;
  X.coeff(at(0, 1), 0) = 1.0;
  Y.coeff(at(2, 0), 1) = 1.0;
  const PolynomialField B = lie_bracket(X, Y, t);
  ASSERT_EQ(B.order, 2);
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(t.size(2), 2);
  expected(at(2, 0), 0) = -1.0;
  expected(at(1, 1), 1) = 2.0;
  EXPECT_EQ(B.coeff, expected);
}

// ---- the paper's results -----------------------------------------------------------------

AccessibilityReport report_for(const AccessibilityProblem& acc, int points, int depth,
                               int controls = 0) {
  AccessibilityOptions o;
  o.points = points;
  o.depth = depth;
  o.controls = controls;
  o.seed = 3;
  return accessibility_report(*acc.fields, acc.sampling, o);
}

// The Lemma: every X in I(𝔣) depends on mu alone and X_5 is constant, so the
// rank is at most 5 + 4 = 9 < 20 at every point, whatever the depth.
TEST(Accessibility, OpenLoopLemmaRankAtMostNine) {
  const auto acc = problem_named("powered_descent_open_loop");
  const auto r = report_for(acc, 6, 3);
  EXPECT_EQ(r.target, 20);
  for (const auto& p : r.points) {
    EXPECT_LE(p.sl.rank, 9);
    EXPECT_GT(p.sl.gap, 1e6) << "the decision must be clear";
  }
  EXPECT_EQ(r.max_rank, 9) << "the bound of the Lemma is attained";
}

// The Remark after the Lemma: the unperturbed system's own rank is n = 5,
// with the controls it names (u = (0,0), (0,1), (1,0), (1,1)/sqrt 2, outside
// umin <= |u|, which does not matter for the span) and brackets of depth 1
// only; and with sampled admissible controls at depth 3. u = (0,0) is taken
// as (1e-9, 0): at 0 the Jet of |u| is NaN (see ControlWhereTheJetIsNotFinite),
// and f is continuous in u, so the five vectors move by ~1e-9.
TEST(Accessibility, OpenLoopRemarkUnperturbedRankFive) {
  const auto acc = problem_named("powered_descent_open_loop");
  const double r2 = 1.0 / std::sqrt(2.0);
  const std::vector<Eigen::VectorXd> remark = {vec({1e-9, 0}), vec({0, 1}), vec({1, 0}),
                                               vec({r2, r2})};
  for (const auto& m : sample_points(acc.sampling, 4, 5)) {
    const auto p = accessibility_at(*acc.fields, m, remark, acc.sampling.state_scale, 1, 1e-8);
    EXPECT_EQ(p.unperturbed.rank, 5);
    EXPECT_GT(p.unperturbed.gap, 1e6);
  }
  const auto r = report_for(acc, 4, 3);
  EXPECT_EQ(r.min_unperturbed_rank, 5);
  EXPECT_EQ(r.max_unperturbed_rank, 5);
}

TEST(Accessibility, ControlWhereTheJetIsNotFinite) {
  const auto acc = problem_named("powered_descent_open_loop");
  const std::vector<Eigen::VectorXd> controls = {vec({0, 0}), vec({0, 0.5})};
  EXPECT_THROW(
      accessibility_at(*acc.fields, acc.sampling.state_scale.cwiseProduct(vec({1, 1, -1, -1, 1})),
                       controls, acc.sampling.state_scale, 1, 1e-8),
      SolverError);
}

// §4.2.1: with the partial feedback nu in R^10 (no saturation: Problem 8's
// model), the condition holds: rank 20 = n + n(n+1)/2.
TEST(Accessibility, PartialFeedbackReachesTwenty) {
  const auto acc = problem_named("powered_descent_chance");
  const auto r = report_for(acc, 4, 2);
  EXPECT_EQ(r.target, 20);
  EXPECT_EQ(r.min_rank, 20);
  for (const auto& p : r.points) EXPECT_GT(p.sl.gap, 1e4) << "smallest sigma too close to noise";
}

// The scaled coordinates change the conditioning, not the rank (the header's
// argument: the rank at P = I in h is the rank at P = S^2 in x, and it is
// generic in P). In SI units (S = 1, the paper's P = I literally) the same
// ranks come out, with sigma_r / sigma_1 ~ 1e-8 for the open loop instead of
// ~1e-3, which is why the command scales.
TEST(Accessibility, RankDoesNotDependOnTheStateScale) {
  for (const std::string name : {"powered_descent_open_loop", "powered_descent_chance"}) {
    const auto acc = problem_named(name);
    const auto controls = sample_controls(acc.sampling, 8, 2);
    const Eigen::VectorXd m = sample_points(acc.sampling, 1, 2)[0];
    const Eigen::VectorXd S = acc.sampling.state_scale;
    const Eigen::VectorXd other = S.cwiseProduct(vec({0.5, 2.0, 0.7, 1.5, 3.0}));
    const int a = accessibility_at(*acc.fields, m, controls, S, 2, 1e-8).sl.rank;
    const int b = accessibility_at(*acc.fields, m, controls, other, 2, 1e-8).sl.rank;
    EXPECT_EQ(a, b) << name;
    EXPECT_EQ(a, name == "powered_descent_chance" ? 20 : 9);
  }
}

// The SL of a linear system is never accessible: differences are constant
// fields, brackets A^k B (u1 - u2) too, so DX = 0 and the rank is at most n.
TEST(Accessibility, LinearSystemsStayBelowTarget) {
  for (const std::string name : {"linear_oscillator", "double_integrator"}) {
    const auto r = report_for(problem_named(name), 4, 3);
    EXPECT_EQ(r.target, 5) << name;
    EXPECT_EQ(r.max_rank, 2) << name;
    EXPECT_EQ(r.min_unperturbed_rank, 2) << name;
  }
}

TEST(Accessibility, QuadraticDriftSatisfiesTheCondition) {
  const auto fields = make_field_family(QuadraticDrift{});
  const std::vector<Eigen::VectorXd> controls = {vec({-0.7}), vec({0.2}), vec({1.3})};
  for (double x : {-2.0, -0.3, 0.0, 0.5, 3.0}) {
    const auto p = accessibility_at(*fields, vec({x}), controls, vec({1.0}), 2, 1e-8);
    EXPECT_EQ(p.sl.rank, 2) << "x = " << x;
    EXPECT_GT(p.sl.gap, 1e8);
    EXPECT_EQ(p.unperturbed.rank, 1);
  }
}

TEST(Accessibility, UnicycleStopsAtThree) {
  const auto fields = make_field_family(Unicycle{});
  const std::vector<Eigen::VectorXd> controls = {vec({1.0, 0.3}), vec({-0.5, 1.1}),
                                                 vec({0.8, -0.9}), vec({0.2, 0.4})};
  const auto p =
      accessibility_at(*fields, vec({0.3, -1.2, 0.7}), controls, vec({1.0, 1.0, 1.0}), 3, 1e-8);
  EXPECT_EQ(p.sl.rank, 3);
  EXPECT_GT(p.sl.gap, 1e8);
  EXPECT_EQ(p.unperturbed.rank, 3);
}

TEST(Accessibility, SamplingIsReproducibleAndAdmissible) {
  const auto acc = problem_named("powered_descent_open_loop");
  const auto a = sample_controls(acc.sampling, 20, 9), b = sample_controls(acc.sampling, 20, 9);
  ASSERT_EQ(a.size(), 20u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i], b[i]);
    EXPECT_GE(a[i].norm(), 0.2 - 1e-15);  // umin <= |u| <= umax
    EXPECT_LE(a[i].norm(), 0.8 + 1e-15);
  }
  EXPECT_NE(sample_controls(acc.sampling, 20, 10)[0], a[0]);
}

}  // namespace
}  // namespace statlin::testing
