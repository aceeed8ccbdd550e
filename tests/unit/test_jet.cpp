// Forward-mode Jets (src/ad/jet.hpp, src/ad/hessian_jet.hpp), the smooth saturation of the feedback
// problems (problems/smooth_saturation.hpp) and the normal quantile of the
// chance constraints (src/core/normal_quantile.hpp).
//
// Every derivative is checked against central finite differences through
// src/core/derivative_check.hpp. The functions below are smooth and O(1) with
// O(1) derivatives on the sampled points, so with a step h = 1e-5 the central
// difference has truncation error ~ h^2/6 |f'''| ~ 1e-11 and rounding error
// ~ 1e-16/h ~ 1e-11: a tolerance of 1e-8 in the mixed relative metric of
// compare_jacobians leaves three orders of margin and still catches any wrong
// derivative rule (those show up at O(1)).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

#include "ad/hessian_jet.hpp"
#include "ad/jet.hpp"
#include "core/derivative_check.hpp"
#include "core/errors.hpp"
#include "core/normal_quantile.hpp"
#include "problems/smooth_saturation.hpp"

namespace statlin::testing {
namespace {

using ad::Jet;

constexpr double kFdStep = 1e-5;
constexpr double kFdTol = 1e-8;

// Composite test functions R^3 -> R^4, written once for double and any Jet,
// together covering every operator and elementary function of jet.hpp:
// Jet (op) Jet, Jet (op) double, double (op) Jet for + - * /, unary -, the
// compound assignments, sqrt, exp, log, sin, cos, tanh, atan, pow, abs.
template <class T>
void composite(const T* x, T* y) {
  using std::abs;
  using std::atan;
  using std::cos;
  using std::exp;
  using std::log;
  using std::pow;
  using std::sin;
  using std::sqrt;
  using std::tanh;
  const T& a = x[0];
  const T& b = x[1];
  const T& c = x[2];
  // Products and quotients of Jets, Jet/double, double/Jet, double-Jet.
  y[0] = a * b / c + 3.0 / (a + 2.0) - 0.5 * c + (1.5 - b) * (c - 0.25) / 4.0;
  // Elementary functions of composite arguments.
  y[1] = sqrt(a * a + b * b + 1.0) * exp(-0.3 * c) + log(2.0 + sin(a * b)) - cos(c / (1.0 + b * b));
  // tanh, atan, pow (non-integer exponent), abs on both sides of 0, unary minus.
  y[2] =
      tanh(a - 2.0 * b) * atan(c * a) + pow(1.0 + c * c, 1.5) - abs(b - 0.1) * abs(-a) + -(a / b);
  // Compound assignments.
  T s = a;
  s += b;
  s *= c;
  s -= T(2.0) * a;
  s /= (b * b + 1.0);
  s += 1.0;
  y[3] = s * s;
}

Eigen::VectorXd eval_composite(const Eigen::VectorXd& x) {
  Eigen::VectorXd y(4);
  composite(x.data(), y.data());
  return y;
}

template <int N>
Eigen::MatrixXd jet_jacobian(const std::function<void(const Jet<double, N>*, Jet<double, N>*)>& f,
                             const Eigen::VectorXd& x, int m) {
  Jet<double, N> xj[N], yj[8];
  ad::seed(x.data(), N, 0, xj);
  f(xj, yj);
  Eigen::MatrixXd J(m, N);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < N; ++j) J(i, j) = yj[i].v[j];
  return J;
}

// Sample points kept away from the non-differentiable points of abs (b = 0.1, a = 0)
// and from the poles (c = 0, a = -2, b = 0).
std::vector<Eigen::Vector3d> sample_points() {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> d(0.3, 1.7);
  std::vector<Eigen::Vector3d> pts;
  for (int k = 0; k < 8; ++k) {
    Eigen::Vector3d x(d(rng), d(rng), d(rng));
    if (k % 2 == 1) x(0) = -x(0);  // negative a: abs(-a) on its other branch
    if (k % 4 >= 2) x(1) = -x(1);  // b < 0.1: abs(b - 0.1) on its other branch
    pts.push_back(x);
  }
  return pts;
}

TEST(Jet, ValuesEqualTheDoubleEvaluation) {
  for (const auto& x : sample_points()) {
    Jet<double, 3> xj[3], yj[4];
    ad::seed(x.data(), 3, 0, xj);
    composite(xj, yj);
    const Eigen::VectorXd y = eval_composite(x);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(yj[i].a, y(i), 1e-15 * std::max(1.0, std::abs(y(i))));
  }
}

TEST(Jet, FirstDerivativesMatchCentralDifferences) {
  for (const auto& x : sample_points()) {
    const Eigen::MatrixXd J =
        jet_jacobian<3>([](const Jet<double, 3>* a, Jet<double, 3>* b) { composite(a, b); }, x, 4);
    const DerivativeCheck c = check_jacobian(eval_composite, x, J, kFdStep);
    EXPECT_LE(c.max_error, kFdTol) << "at x = " << x.transpose() << ": " << c.report();
  }
}

// Each elementary function alone, so that a wrong rule is named by the failure.
TEST(Jet, ElementaryFunctionsOneByOne) {
  struct Case {
    const char* name;
    std::function<double(double)> f;
    std::function<Jet<double, 1>(const Jet<double, 1>&)> fj;
    std::vector<double> at;
  };
  using J1 = Jet<double, 1>;
  const std::vector<Case> cases = {
      {"sqrt",
       [](double x) { return std::sqrt(x); },
       [](const J1& x) { return sqrt(x); },
       {0.01, 0.5, 3.0, 100.0}},
      {"exp",
       [](double x) { return std::exp(x); },
       [](const J1& x) { return exp(x); },
       {-3.0, 0.0, 1.2}},
      {"log",
       [](double x) { return std::log(x); },
       [](const J1& x) { return log(x); },
       {0.05, 1.0, 40.0}},
      {"sin",
       [](double x) { return std::sin(x); },
       [](const J1& x) { return sin(x); },
       {-2.0, 0.0, 0.7, 3.0}},
      {"cos",
       [](double x) { return std::cos(x); },
       [](const J1& x) { return cos(x); },
       {-2.0, 0.0, 0.7, 3.0}},
      {"tanh",
       [](double x) { return std::tanh(x); },
       [](const J1& x) { return tanh(x); },
       {-2.5, 0.0, 0.4}},
      {"atan",
       [](double x) { return std::atan(x); },
       [](const J1& x) { return atan(x); },
       {-4.0, 0.0, 0.9}},
      {"pow 2.5",
       [](double x) { return std::pow(x, 2.5); },
       [](const J1& x) { return pow(x, 2.5); },
       {0.2, 1.0, 3.0}},
      {"pow -1.5",
       [](double x) { return std::pow(x, -1.5); },
       [](const J1& x) { return pow(x, -1.5); },
       {0.2, 1.0, 3.0}},
      {"abs",
       [](double x) { return std::abs(x); },
       [](const J1& x) { return abs(x); },
       {-1.3, -0.01, 0.02, 2.0}},
      {"1/x",
       [](double x) { return 1.0 / x; },
       [](const J1& x) { return 1.0 / x; },
       {-3.0, 0.1, 2.0}},
      {"x/3", [](double x) { return x / 3.0; }, [](const J1& x) { return x / 3.0; }, {-1.0, 2.0}},
      {"2-x", [](double x) { return 2.0 - x; }, [](const J1& x) { return 2.0 - x; }, {-1.0, 2.0}},
  };
  for (const auto& cs : cases)
    for (double x0 : cs.at) {
      J1 x(x0);
      x.v[0] = 1.0;
      const J1 y = cs.fj(x);
      EXPECT_NEAR(y.a, cs.f(x0), 1e-15 * std::max(1.0, std::abs(cs.f(x0)))) << cs.name;
      // Step relative to x0 so that sqrt/log/pow near 0.01..0.2 stay in their domain.
      const double step = 1e-5 * std::min(1.0, std::abs(x0) > 0 ? std::abs(x0) : 1.0);
      const auto fv = [&](const Eigen::VectorXd& v) {
        return Eigen::VectorXd::Constant(1, cs.f(v(0)));
      };
      const Eigen::MatrixXd fd = central_difference(fv, Eigen::VectorXd::Constant(1, x0), step);
      const DerivativeCheck c = compare_jacobians(Eigen::MatrixXd::Constant(1, 1, y.v[0]), fd);
      EXPECT_LE(c.max_error, kFdTol) << cs.name << " at " << x0 << ": " << c.report();
    }
}

// The gradient of output `i` of `composite` by a first-order Jet.
Eigen::VectorXd composite_gradient(const Eigen::VectorXd& v, int i) {
  Jet<double, 3> xj[3], yj[4];
  ad::seed(v.data(), 3, 0, xj);
  composite(xj, yj);
  return Eigen::Vector3d(yj[i].v[0], yj[i].v[1], yj[i].v[2]);
}

// ---- second and third derivatives through nested Jets ----------------------------

using J3 = Jet<double, 3>;
using H3 = Jet<J3, 3>;

// Seeds x as a second-order variable: inner and outer directions both e_i.
void seed2(const Eigen::Vector3d& x, H3* out) {
  J3 inner[3];
  ad::seed(x.data(), 3, 0, inner);
  ad::seed(inner, 3, 0, out);
}

// The Hessian of output `i` of `composite`, H(r, c) = d^2 y_i / dx_r dx_c.
Eigen::Matrix3d nested_hessian(const Eigen::Vector3d& x, int i, Eigen::Vector3d* gradient_outer,
                               Eigen::Vector3d* gradient_inner, double* value) {
  H3 xh[3], yh[4];
  seed2(x, xh);
  composite(xh, yh);
  Eigen::Matrix3d H;
  for (int r = 0; r < 3; ++r) {
    (*gradient_outer)(r) = yh[i].v[r].a;
    (*gradient_inner)(r) = yh[i].a.v[r];
    for (int c = 0; c < 3; ++c) H(r, c) = yh[i].v[r].v[c];
  }
  *value = yh[i].a.a;
  return H;
}

TEST(Jet, NestedSecondDerivativesMatchDifferencesOfTheGradient) {
  for (const auto& x : sample_points()) {
    for (int i = 0; i < 4; ++i) {
      Eigen::Vector3d go, gi;
      double value;
      const Eigen::Matrix3d H = nested_hessian(x, i, &go, &gi, &value);
      // Both first-order parts of the nested Jet are the gradient, and the value is exact.
      const Eigen::VectorXd y = eval_composite(x);
      EXPECT_NEAR(value, y(i), 1e-15 * std::max(1.0, std::abs(y(i))));
      const Eigen::MatrixXd J1 = jet_jacobian<3>(
          [](const Jet<double, 3>* a, Jet<double, 3>* b) { composite(a, b); }, x, 4);
      for (int r = 0; r < 3; ++r) {
        EXPECT_NEAR(go(r), J1(i, r), 1e-14 * std::max(1.0, std::abs(J1(i, r))));
        EXPECT_NEAR(gi(r), J1(i, r), 1e-14 * std::max(1.0, std::abs(J1(i, r))));
      }
      // Symmetry: the two orders of differentiation are computed by different code paths.
      EXPECT_LE((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-13 * std::max(1.0, H.norm()))
          << "output " << i << " at " << x.transpose();
      // Against central differences of the (first-order Jet) gradient.
      const auto grad = [i](const Eigen::VectorXd& v) { return composite_gradient(v, i); };
      const DerivativeCheck c = check_jacobian(grad, x, H, kFdStep);
      EXPECT_LE(c.max_error, 1e-7)
          << "output " << i << " at " << x.transpose() << ": " << c.report();
    }
  }
}

// Third derivatives (the order the shooting Jacobian needs, docs/methods.md):
// Jet<Jet<Jet<double,2>,2>,2> on a two-variable function, against central
// differences of the nested-Jet Hessian; the third-derivative tensor must be
// symmetric in all three indices.
template <class T>
T cubic_test(const T& a, const T& b) {
  using std::exp;
  using std::sin;
  using std::sqrt;
  return sin(a * b) * exp(0.5 * a) / (1.0 + b * b) + sqrt(2.0 + a * a * b);
}

using L1 = Jet<double, 2>;
using L2 = Jet<L1, 2>;
using L3 = Jet<L2, 2>;

// cubic_test through the triple-nested Jet, every level seeded with x.
L3 cubic_third_order(const Eigen::Vector2d& x) {
  L1 i1[2];
  ad::seed(x.data(), 2, 0, i1);
  L2 i2[2];
  ad::seed(i1, 2, 0, i2);
  L3 i3[2];
  ad::seed(i2, 2, 0, i3);
  return cubic_test(i3[0], i3[1]);
}

TEST(Jet, TripleNestedThirdDerivatives) {
  const auto hessian = [](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    L1 i1[2];
    ad::seed(x.data(), 2, 0, i1);
    L2 i2[2];
    ad::seed(i1, 2, 0, i2);
    const L2 y = cubic_test(i2[0], i2[1]);
    Eigen::VectorXd h(4);
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 2; ++c) h(2 * r + c) = y.v[r].v[c];
    return h;
  };
  for (const Eigen::Vector2d& x :
       {Eigen::Vector2d(0.4, 0.9), Eigen::Vector2d(-0.7, 1.3), Eigen::Vector2d(1.1, -0.5)}) {
    const L3 y = cubic_third_order(x);
    EXPECT_NEAR(ad::value_of(y), cubic_test(x(0), x(1)), 1e-15);
    double T3[2][2][2];
    for (int p = 0; p < 2; ++p)
      for (int q = 0; q < 2; ++q)
        for (int r = 0; r < 2; ++r) T3[p][q][r] = y.v[p].v[q].v[r];
    for (int p = 0; p < 2; ++p)
      for (int q = 0; q < 2; ++q)
        for (int r = 0; r < 2; ++r) {
          EXPECT_NEAR(T3[p][q][r], T3[q][p][r], 1e-13 * std::max(1.0, std::abs(T3[p][q][r])));
          EXPECT_NEAR(T3[p][q][r], T3[p][r][q], 1e-13 * std::max(1.0, std::abs(T3[p][q][r])));
        }
    // d/dx_p of H(q, r): row 2q + r, column p.
    Eigen::MatrixXd analytic(4, 2);
    for (int q = 0; q < 2; ++q)
      for (int r = 0; r < 2; ++r)
        for (int p = 0; p < 2; ++p) analytic(2 * q + r, p) = T3[p][q][r];
    const DerivativeCheck c = check_jacobian(hessian, x, analytic, kFdStep);
    EXPECT_LE(c.max_error, 1e-7) << "at " << x.transpose() << ": " << c.report();
  }
}

// Mixed constants at a nested level: T(2) and arithmetic constants must not
// carry derivatives; comparisons act on the innermost value.
TEST(Jet, ConstantsAndComparisonsAtNestedLevels) {
  H3 c(2.5);
  EXPECT_EQ(c.a.a, 2.5);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(c.v[i].a, 0.0);
    EXPECT_EQ(c.a.v[i], 0.0);
    for (int j = 0; j < 3; ++j) EXPECT_EQ(c.v[i].v[j], 0.0);
  }
  H3 x[3];
  seed2(Eigen::Vector3d(-1.0, 0.5, 2.0), x);
  EXPECT_TRUE(x[0] < 0.0);
  EXPECT_TRUE(x[1] > x[0]);
  EXPECT_TRUE(2.0 >= x[2]);
  EXPECT_FALSE(x[2] != 2.0);
  // abs at a nested level flips every derivative level with the sign of the value.
  const H3 a = abs(x[0] * x[1]);  // value -0.5 -> 0.5
  EXPECT_EQ(ad::value_of(a), 0.5);
  EXPECT_EQ(a.v[0].a, -0.5);     // d|ab|/da = -b
  EXPECT_EQ(a.v[0].v[1], -1.0);  // d^2|ab|/da db = -1
}

// ---- the symmetric second-order HessianJet ------------------------------------------

// Every operation of `composite` through HessianJet<3>: value and gradient equal
// the first-order Jet, the Hessian equals the nested Jet's (different code, the
// same derivative rules up to rounding) and central differences of the gradient.
TEST(HessianJet, EqualsTheNestedJetAndDifferencesOnEveryOperation) {
  using HJ = ad::HessianJet<3>;
  for (const auto& x : sample_points()) {
    HJ xh[3], yh[4];
    for (int r = 0; r < 3; ++r) xh[r] = HJ::variable(x(r), r);
    composite(xh, yh);
    const Eigen::VectorXd y = eval_composite(x);
    const Eigen::MatrixXd J1 =
        jet_jacobian<3>([](const Jet<double, 3>* a, Jet<double, 3>* b) { composite(a, b); }, x, 4);
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(yh[i].a, y(i), 1e-15 * std::max(1.0, std::abs(y(i))));
      Eigen::Vector3d go, gi;
      double value;
      const Eigen::Matrix3d Hn = nested_hessian(x, i, &go, &gi, &value);
      Eigen::Matrix3d H;
      for (int r = 0; r < 3; ++r) {
        EXPECT_NEAR(yh[i].g[r], J1(i, r), 1e-14 * std::max(1.0, std::abs(J1(i, r))));
        for (int c = 0; c < 3; ++c) H(r, c) = yh[i].hessian(r, c);
      }
      EXPECT_LE((H - Hn).cwiseAbs().maxCoeff(), 1e-13 * std::max(1.0, Hn.norm()))
          << "output " << i << " at " << x.transpose();
      const auto grad = [i](const Eigen::VectorXd& v) { return composite_gradient(v, i); };
      const DerivativeCheck c = check_jacobian(grad, x, H, kFdStep);
      EXPECT_LE(c.max_error, 1e-7)
          << "output " << i << " at " << x.transpose() << ": " << c.report();
    }
  }
}

// As the inner scalar of a Jet (how the node Hessian uses it, for A = D_x f):
// Jet<HessianJet<2>, 2> gives the third derivatives of the triple-nested Jet,
// and they match central differences of the HessianJet's own Hessian.
TEST(HessianJet, AsTheScalarOfAJetGivesThirdDerivatives) {
  using HJ = ad::HessianJet<2>;
  using JH = Jet<HJ, 2>;
  const auto hessian = [](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    const HJ y = cubic_test(HJ::variable(x(0), 0), HJ::variable(x(1), 1));
    Eigen::VectorXd h(4);
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 2; ++c) h(2 * r + c) = y.hessian(r, c);
    return h;
  };
  for (const Eigen::Vector2d& x :
       {Eigen::Vector2d(0.4, 0.9), Eigen::Vector2d(-0.7, 1.3), Eigen::Vector2d(1.1, -0.5)}) {
    JH xj[2];
    for (int p = 0; p < 2; ++p) {
      xj[p] = JH(HJ::variable(x(p), p));
      xj[p].v[p] = HJ(1.0);
    }
    const JH y = cubic_test(xj[0], xj[1]);
    const L3 ref = cubic_third_order(x);
    EXPECT_NEAR(ad::value_of(y), cubic_test(x(0), x(1)), 1e-15);
    Eigen::MatrixXd analytic(4, 2);
    for (int p = 0; p < 2; ++p)
      for (int q = 0; q < 2; ++q)
        for (int r = 0; r < 2; ++r) {
          const double t = y.v[p].hessian(q, r);
          EXPECT_NEAR(t, ref.v[p].v[q].v[r], 1e-13 * std::max(1.0, std::abs(t)));
          analytic(2 * q + r, p) = t;
        }
    const DerivativeCheck c = check_jacobian(hessian, x, analytic, kFdStep);
    EXPECT_LE(c.max_error, 1e-7) << "at " << x.transpose() << ": " << c.report();
  }
}

// ---- smooth saturation ------------------------------------------------------------

TEST(SmoothSaturation, DerivativesMatchCentralDifferences) {
  const double a = 0.2, b = 0.8;
  for (double eps : {0.2, 0.02, 1e-3}) {
    for (double s : {-1.0, 0.0, 0.19, 0.2, 0.21, 0.5, 0.79, 0.8, 0.81, 2.0}) {
      Jet<double, 1> sj(s);
      sj.v[0] = 1.0;
      const Jet<double, 1> y = smooth_saturation(sj, a, b, eps);
      EXPECT_EQ(y.a, smooth_saturation(s, a, b, eps));
      // The curvature near a kink is ~1/eps, the third derivative ~1/eps^2: scale the step
      // with eps so that the truncation error h^2 f'''/6 stays ~1e-10 relative.
      const double step = 1e-4 * eps;
      const auto f = [&](const Eigen::VectorXd& v) {
        return Eigen::VectorXd::Constant(1, smooth_saturation(v(0), a, b, eps));
      };
      const DerivativeCheck c =
          compare_jacobians(Eigen::MatrixXd::Constant(1, 1, y.v[0]),
                            central_difference(f, Eigen::VectorXd::Constant(1, s),
                                               step / std::max(1.0, std::abs(s))));
      EXPECT_LE(c.max_error, 1e-7) << "eps " << eps << ", s " << s << ": " << c.report();
      // Closed form of the derivative: ((s-a)/sqrt((s-a)^2+eps^2) - (s-b)/sqrt((s-b)^2+eps^2))/2.
      const double exact =
          0.5 * ((s - a) / std::hypot(s - a, eps) - (s - b) / std::hypot(s - b, eps));
      EXPECT_NEAR(y.v[0], exact, 1e-14);
    }
  }
}

// With d_a = sqrt((s-a)^2 + eps^2) - |s-a| in (0, eps] (max eps at s = a) and the same for b,
//   smooth - exact = (d_a - d_b)/2  in [-eps/2, eps/2],
// and at s = a the gap is (eps - (sqrt((b-a)^2+eps^2) - (b-a)))/2 >= eps/2 - eps^2/(4(b-a)):
// the bound eps/2 is attained to first order, so the convergence is exactly linear in eps.
TEST(SmoothSaturation, ConvergesToTheExactSaturationLinearlyInEps) {
  const double a = 0.2, b = 0.8;
  for (double eps : {0.1, 0.02, 1e-3, 1e-5}) {
    double max_gap = 0.0;
    double prev = -std::numeric_limits<double>::infinity();
    const int n = 20001;
    for (int k = 0; k < n; ++k) {
      const double s = -1.0 + 3.0 * k / (n - 1);  // [-1, 2], includes a and b on the grid
      const double y = smooth_saturation(s, a, b, eps);
      max_gap = std::max(max_gap, std::abs(y - exact_saturation(s, a, b)));
      EXPECT_GE(y, a) << "eps " << eps << ", s " << s;
      EXPECT_LE(y, b) << "eps " << eps << ", s " << s;
      EXPECT_GE(y, prev) << "not monotone at s = " << s;  // sat' > 0 everywhere
      prev = y;
    }
    EXPECT_LE(max_gap, 0.5 * eps * (1.0 + 1e-12)) << "eps " << eps;
    EXPECT_GE(max_gap, 0.5 * eps - eps * eps / (4.0 * (b - a)) - 1e-15) << "eps " << eps;
  }
  // Far outside [a, b] it stays inside and tends to the bounds.
  EXPECT_NEAR(smooth_saturation(1e6, a, b, 0.02), b, 1e-9);
  EXPECT_NEAR(smooth_saturation(-1e6, a, b, 0.02), a, 1e-9);
  EXPECT_DOUBLE_EQ(smooth_saturation(0.5 * (a + b), a, b, 0.02), 0.5 * (a + b));
}

// ---- normal quantile ----------------------------------------------------------------

double normal_cdf(double x) {
  return 0.5 * std::erfc(-x / std::sqrt(2.0));
}
double normal_ccdf(double x) {
  return 0.5 * std::erfc(x / std::sqrt(2.0));
}

// normal_quantile(p) is checked by its backward error: Phi(x) against p in the
// lower half (relative to p), and the complementary 1 - Phi(x) = Phi(-x)
// against 1 - p in the upper half (relative to 1 - p; 1 - p is exact there by
// Sterbenz). The attainable accuracy is limited by rounding x itself: an ulp of
// x moves Phi(x) by phi(x)/Phi(x) * |x| * 2^-53 ~ x^2 * 1.1e-16 relative in the
// tail (Mills ratio), so the tolerance is 1e-14 * max(1, x^2/16); over
// 1e-300 <= p <= 1 - 1e-16 this is at most ~1e-12 at x = -37.
TEST(NormalQuantile, InvertsTheNormalCdf) {
  std::vector<double> ps;
  for (int e = -300; e <= -1; e += 7) ps.push_back(std::pow(10.0, e));
  for (double p : {1e-16, 1e-10,   1e-5,    0.001,  0.01,  0.02424,  0.02425,   0.02426,  0.05,
                   0.1,   0.25,    0.3,     0.4999, 0.5,   0.5001,   0.6,       0.75,     0.9,
                   0.95,  0.97575, 0.97576, 0.99,   0.999, 1 - 1e-5, 1 - 1e-10, 1 - 1e-15})
    ps.push_back(p);
  for (int k = 1; k < 200; ++k) ps.push_back(k / 200.0);
  double worst = 0.0;
  for (double p : ps) {
    const double x = normal_quantile(p);
    ASSERT_TRUE(std::isfinite(x)) << p;
    const double err = p <= 0.5 ? std::abs(normal_cdf(x) - p) / p
                                : std::abs(normal_ccdf(x) - (1.0 - p)) / (1.0 - p);
    const double tol = 1e-14 * std::max(1.0, x * x / 16.0);
    EXPECT_LE(err, tol) << "p = " << p << ", x = " << x;
    worst = std::max(worst, err / tol);
  }
  {
    std::ostringstream os;
    os << std::scientific << worst;
    RecordProperty("worst_error_over_tolerance", os.str());
  }
}

TEST(NormalQuantile, KnownValuesAndSymmetry) {
  // Reference values (Abramowitz & Stegun / high-precision tables).
  EXPECT_NEAR(normal_quantile(0.5), 0.0, 1e-16);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 2e-15);
  EXPECT_NEAR(normal_quantile(0.99), 2.3263478740408408, 2e-15);
  EXPECT_NEAR(normal_quantile(0.999), 3.090232306167813, 4e-15);
  EXPECT_NEAR(normal_quantile(1e-10), -6.361340902404057, 1e-14);
  // The upper tail (40-digit references from mpmath, p the doubles nearest the decimal
  // literals). These fix a bug: the Halley step formed Phi(x) - p by cancellation, so for
  // p -> 1 the result kept only the ~1e-9 accuracy of the rational approximation
  // (p = 1 - 1e-10 gave 6.361340886788448, relative error 4.6e-10).
  EXPECT_NEAR(normal_quantile(1 - 1e-5), 4.264890793923841, 1e-14);
  EXPECT_NEAR(normal_quantile(1 - 1e-10), 6.361340889697422, 1e-14);
  EXPECT_NEAR(normal_quantile(1 - 1e-15), 7.941444487415978, 1e-14);
  // p and 1 - p exactly representable: x(1 - p) = -x(p) to rounding.
  for (int k = 1; k < 512; ++k) {
    const double p = k / 1024.0;
    EXPECT_NEAR(normal_quantile(1.0 - p), -normal_quantile(p),
                4e-16 * std::max(1.0, std::abs(normal_quantile(p))))
        << p;
  }
  // Strictly increasing.
  double prev = -std::numeric_limits<double>::infinity();
  for (int k = 1; k < 1000; ++k) {
    const double x = normal_quantile(k / 1000.0);
    EXPECT_GT(x, prev);
    prev = x;
  }
}

TEST(NormalQuantile, RejectsProbabilitiesOutsideTheOpenUnitInterval) {
  for (double p : {0.0, 1.0, -0.1, 1.5, -std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::infinity(), std::nan("")})
    EXPECT_THROW(normal_quantile(p), InputError) << p;
  EXPECT_NO_THROW(normal_quantile(std::numeric_limits<double>::min()));
  EXPECT_NO_THROW(normal_quantile(std::nextafter(1.0, 0.0)));
}

}  // namespace
}  // namespace statlin::testing
