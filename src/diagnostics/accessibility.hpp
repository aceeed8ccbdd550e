#pragma once
// The accessibility test of the statistical linearization (paper §4.2, eq.
// suffcondition2, from bonalli2022). With 𝔣 = {f(·, u) : u admissible} and
//   I(𝔣) = span{f1 - f2, [g1, [g2, ..., [g_{k-1}, g_k]]] : f_i, g_i ∈ 𝔣, k >= 2},
// the SL system is accessible on an open dense set of (m, P) if at every m
//   dim span{(X(m), DX(m) + DX(m)^T) : X ∈ I(𝔣)} = n + n(n+1)/2,
// with [X, Y] = DY X - DX Y. The Remark after the paper's Lemma uses the
// deterministic system's own rank, dim span{X(m) : X ∈ I(𝔣)} (target n); both
// come out of one computation.
//
// Design: Taylor jets plus polynomial bracket algebra, not one nested-Jet
// evaluation per bracket word.
//  * The r-jet (Taylor polynomial of degree r) of [X, Y] at m depends only on
//    the (r+1)-jets of X and Y. So one expansion of each sampled f(·, u) to
//    degree D+1 (nested ad::Jet, exact) is the only model evaluation needed for
//    brackets up to depth D plus the DX that the condition needs; the brackets
//    themselves are exact polynomial arithmetic in floating point.
//  * I(𝔣) is a linear space and the bracket is bilinear, so the brackets of
//    depth l+1 are spanned by [z, y] with z in a basis of span 𝔣 and y in a
//    basis of the depth-l brackets. On jets these spans are finite-dimensional
//    and are reduced to a basis (SVD) after every depth: the cost grows
//    linearly in D, where bracket words would grow as k^(D+1) for k sampled
//    controls, each word needing D+1 nested Jet levels. (Why the basis is
//    U Sigma / sigma_1 and not U: accessibility.cpp, weighted_basis.)
//  * The only model-specific code is the Taylor expansion (ModelFieldFamily<Model>,
//    one virtual call per control); everything else is compiled once.
// The Jets are seeded in scaled coordinates h, x = m + S h with S = diag(state
// scale): the powered descent mixes 1e3 m, 1e2 m/s and 4e4 kg, and the rank of
// unscaled jets would be decided by units. The rank in these coordinates at
// P = I is the rank of {(X, DX P + P DX^T)} at P = S^2 in the original ones
// (the map (a, B) -> (S^-1 a, S^-1 B S^-1) is invertible and independent of X),
// which is what the theorem needs: a rank that holds on an open dense set of P.
#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "ad/jet.hpp"
#include "model/model_hooks.hpp"
#include "model/problem_data.hpp"

namespace statlin {

// Depth D needs jets of degree D + 1; five nested levels of Jet<·, 5> are
// 7776 doubles per scalar, which bounds the depth at 4.
inline constexpr int kMaxTaylorOrder = 5;
inline constexpr int kMaxBracketDepth = kMaxTaylorOrder - 1;

// The multi-indices alpha in N^n with |alpha| <= max_order, graded (all of
// degree 0, then 1, ...), so that a jet of degree r is a prefix of length size(r).
class MultiIndexTable {
 public:
  MultiIndexTable(int n, int max_order);

  int n() const { return n_; }
  int max_order() const { return max_order_; }
  int size(int order) const { return count_[order]; }
  int degree(int k) const { return degree_[k]; }
  int exponent(int k, int j) const { return alpha_[k * n_ + j]; }
  double factorial(int k) const { return factorial_[k]; }         // alpha!
  int index(const int* alpha) const;                              // -1 when |alpha| > max_order
  int raised(int k, int j) const { return raised_[k * n_ + j]; }  // alpha_k + e_j, or -1

  // c[t.c] += a[t.a] * b[t.b] over the first products_up_to(r) terms is the
  // product truncated at degree r (terms are sorted by the degree of t.c).
  struct Term {
    int a, b, c;
  };
  const std::vector<Term>& products() const { return products_; }
  int products_up_to(int order) const { return product_count_[order]; }

 private:
  int n_, max_order_;
  std::vector<int> alpha_, degree_, raised_, count_, product_count_;
  std::vector<double> factorial_;
  std::vector<Term> products_;
  std::vector<long long> code_;  // sorted codes of the indices, for index()
  std::vector<int> code_index_;
};

// A vector field's Taylor polynomial of degree `order` at a point:
// coeff(k, i) is the coefficient of h^alpha_k in component i.
struct PolynomialField {
  int order = 0;
  Eigen::MatrixXd coeff;  // table.size(order) x n
};

// Keeps the terms of degree <= order.
PolynomialField truncate(const PolynomialField& X, int order, const MultiIndexTable& table);

// [X, Y] = DY X - DX Y; the result has degree min(X.order, Y.order) - 1.
PolynomialField lie_bracket(const PolynomialField& X, const PolynomialField& Y,
                            const MultiIndexTable& table);

// The family 𝔣 = {f(·, u)} of a model, behind a run-time interface because
// the CLI picks the problem by name.
class VectorFieldFamily {
 public:
  virtual ~VectorFieldFamily() = default;
  virtual int nx() const = 0;
  virtual int nu() const = 0;
  // f(x, u) in doubles, for finite-difference checks.
  virtual void evaluate(const double* x, const double* u, double* dx) const = 0;
  // The Taylor polynomial at h = 0, of degree `order` (1..kMaxTaylorOrder), of
  // the field in scaled coordinates, h -> S^-1 f(m + S h, u), S = diag(scale).
  virtual PolynomialField taylor(const double* m, const double* u, const double* scale, int order,
                                 const MultiIndexTable& table) const = 0;
};

namespace detail {

template <int Order, int N>
struct NestedJet {
  using type = ad::Jet<typename NestedJet<Order - 1, N>::type, N>;
};
template <int N>
struct NestedJet<0, N> {
  using type = double;
};

// x_i = m_i + s_i h_i with h_i a variable at every level, so that the derivative
// reached through v[i1].v[i2]... is d^k f / dh_i1 dh_i2 ... .
template <class J>
J seeded(double m, double s, int i) {
  if constexpr (std::is_same_v<J, double>) {
    (void)s, (void)i;
    return m;
  } else {
    using Inner = std::decay_t<decltype(std::declval<J>().a)>;
    J x(seeded<Inner>(m, s, i));
    x.v[i] = Inner(s);
    return x;
  }
}

// Visits every derivative once: the path v[i1]...v[ik] with i1 <= ... <= ik,
// then the values (value_of descends along .a) — one path per multi-index.
template <class J, class Visit>
void visit_derivatives(const J& y, int first, int* alpha, const Visit& visit) {
  visit(alpha, ad::value_of(y));
  if constexpr (ad::is_jet<J>::value) {
    constexpr int N = static_cast<int>(std::tuple_size<decltype(y.v)>::value);
    for (int i = first; i < N; ++i) {
      ++alpha[i];
      visit_derivatives(y.v[i], i, alpha, visit);
      --alpha[i];
    }
  }
}

}  // namespace detail

// A model needs only `nx`, `nu` and the templated `f(x, u, dx)`.
template <class Model>
class ModelFieldFamily final : public VectorFieldFamily {
 public:
  static constexpr int NX = Model::nx, NU = Model::nu;

  explicit ModelFieldFamily(Model model) : model_(std::move(model)) {}

  int nx() const override { return NX; }
  int nu() const override { return NU; }
  void evaluate(const double* x, const double* u, double* dx) const override { model_.f(x, u, dx); }
  PolynomialField taylor(const double* m, const double* u, const double* scale, int order,
                         const MultiIndexTable& table) const override {
    switch (order) {
      case 1:
        return taylor_to<1>(m, u, scale, table);
      case 2:
        return taylor_to<2>(m, u, scale, table);
      case 3:
        return taylor_to<3>(m, u, scale, table);
      case 4:
        return taylor_to<4>(m, u, scale, table);
      case 5:
        return taylor_to<5>(m, u, scale, table);
      default:
        throw std::invalid_argument("taylor: order must lie in 1..kMaxTaylorOrder");
    }
  }

 private:
  template <int Order>
  PolynomialField taylor_to(const double* m, const double* u, const double* scale,
                            const MultiIndexTable& table) const {
    static_assert(Order <= kMaxTaylorOrder);
    using J = typename detail::NestedJet<Order, NX>::type;
    // On the heap: at order 5 one scalar is (NX+1)^5 doubles.
    std::vector<J> x(NX), uj(NU), dx(NX);
    for (int i = 0; i < NX; ++i) x[i] = detail::seeded<J>(m[i], scale[i], i);
    for (int i = 0; i < NU; ++i) uj[i] = J(u[i]);
    model_.f(x.data(), uj.data(), dx.data());
    PolynomialField p;
    p.order = Order;
    p.coeff = Eigen::MatrixXd::Zero(table.size(Order), NX);
    std::array<int, NX> alpha{};
    for (int i = 0; i < NX; ++i)
      detail::visit_derivatives(dx[i], 0, alpha.data(), [&](const int* a, double d) {
        const int k = table.index(a);
        p.coeff(k, i) = d / (table.factorial(k) * scale[i]);
      });
    return p;
  }

  Model model_;
};

template <class Model>
std::shared_ptr<const VectorFieldFamily> make_field_family(Model model) {
  return std::make_shared<ModelFieldFamily<Model>>(std::move(model));
}

// Where the test samples its controls and points, and in which coordinates it works.
struct AccessibilitySampling {
  Eigen::VectorXd u_lower, u_upper;  // finite box of the controls
  Eigen::VectorXd m_lower, m_upper;  // box of the points m
  Eigen::VectorXd state_scale;       // S of the scaled coordinates (see the header comment)
  // Optional: rejects sampled controls (e.g. umin <= |u| <= umax of Problem 5).
  std::function<bool(const Eigen::VectorXd&)> admissible;
};

// From a problem's data: S_i = max(|m0_i|, sqrt(P0_ii), 1); points uniform in
// m0 ± S/2; controls in the box [u_lower, u_upper], an infinite side replaced
// by u_guess ± max(1, |u_guess|).
AccessibilitySampling default_sampling(const ProblemData& data);

// A control is admissible when the model's path constraints hold at the
// initial mean with P = 0 (Problem 5: umin <= |u| <= umax). Only for models
// whose path constraints are written in the same control as f.
template <class Model>
std::function<bool(const Eigen::VectorXd&)> admissible_at_initial_mean(const Model& model) {
  if constexpr (model_nc<Model>() == 0) {
    (void)model;
    return {};
  } else {
    return [model](const Eigen::VectorXd& u) {
      const Eigen::VectorXd& m0 = model.data().m0;
      std::array<double, Model::nx * Model::nx> P{};
      std::array<double, model_nc<Model>()> c{};
      model.path_constraints(m0.data(), P.data(), u.data(), c.data());
      for (double ci : c)
        if (!(ci >= 0.0)) return false;
      return true;
    };
  }
}

// What the registry hands the accessibility command for one problem.
struct AccessibilityProblem {
  std::shared_ptr<const VectorFieldFamily> fields;
  AccessibilitySampling sampling;
};

struct AccessibilityOptions {
  int points = 8;
  int depth = 3;     // brackets nested up to depth D ([f1, f2] has depth 1)
  int controls = 0;  // sampled controls; 0: 2 nu + 2
  std::uint64_t seed = 1;
  // sigma_i counts towards the rank when sigma_i > rank_tolerance * sigma_1.
  // Each block of columns is normalised to unit size, so sigma_1 = O(1) and
  // rounding noise sits at ~1e-15.
  double rank_tolerance = 1e-8;
};

struct RankDecision {
  int rank = 0;
  std::vector<double> singular_values;  // descending
  // sigma_rank / sigma_{rank+1}, a missing or smaller sigma_{rank+1} taken as
  // DBL_EPSILON * sigma_1; 0 when rank = 0.
  double gap = 0.0;
};

// Numerical rank of M by its singular values.
RankDecision decide_rank(const Eigen::MatrixXd& M, double rank_tolerance);

struct PointAccessibility {
  Eigen::VectorXd m;
  RankDecision sl;           // (X, vech(DX + DX^T)): target n + n(n+1)/2
  RankDecision unperturbed;  // X alone: target n
  // Dimensions, in jet space, of the differences and of each bracket depth 1..D.
  std::vector<int> span_dimensions;
};

// The condition at one point m for the given sampled controls.
PointAccessibility accessibility_at(const VectorFieldFamily& fields, const Eigen::VectorXd& m,
                                    const std::vector<Eigen::VectorXd>& controls,
                                    const Eigen::VectorXd& state_scale, int depth,
                                    double rank_tolerance);

// The degree-1 jet (value and derivative, in the scaled coordinates) at m of
// the right-nested bracket [f_{w0}, [f_{w1}, ..., [f_{w(k-2)}, f_{w(k-1)}]]] of
// the controls `word` (a single control: the field itself), for tests.
PolynomialField nested_bracket(const VectorFieldFamily& fields, const Eigen::VectorXd& m,
                               const std::vector<Eigen::VectorXd>& word,
                               const Eigen::VectorXd& state_scale);

// Seeded, reproducible samples (SampleStream: the same seed, the same numbers
// on every platform). Throws InputError if no admissible control turns up.
std::vector<Eigen::VectorXd> sample_controls(const AccessibilitySampling& sampling, int count,
                                             std::uint64_t seed);
std::vector<Eigen::VectorXd> sample_points(const AccessibilitySampling& sampling, int count,
                                           std::uint64_t seed);

struct AccessibilityReport {
  int target = 0, unperturbed_target = 0;
  int min_rank = 0, max_rank = 0, min_unperturbed_rank = 0, max_unperturbed_rank = 0;
  AccessibilityOptions options;
  std::vector<Eigen::VectorXd> controls;
  Eigen::VectorXd state_scale;
  std::vector<PointAccessibility> points;
  double wall_s = 0.0;
};

// Validates the options (InputError naming the option), samples, evaluates.
AccessibilityReport accessibility_report(const VectorFieldFamily& fields,
                                         const AccessibilitySampling& sampling,
                                         const AccessibilityOptions& options);

// {"target", "min_rank", "max_rank", "points": [{"m", "rank", "singular_values",
// "gap", ...}], ...} (docs/file-formats.md).
nlohmann::json accessibility_json(const AccessibilityReport& report, const std::string& problem);

}  // namespace statlin
