#pragma once
// Second-order forward mode with a symmetric Hessian: value, gradient over N
// variables and the upper triangle of the Hessian.
//
// The nested Jet<Jet<double, N>, N> of jet.hpp gives the same numbers but
// carries the Hessian twice (H and H^T) and the gradient twice, so every
// product costs about twice the work; this type is what the collocation's
// node Hessian runs on (OcpModel::moment_hessian, where it is the innermost
// scalar of a Jet over the mean for A = D_x f, i.e. third derivatives of f).
// The nested form stays as the reference that tests compare against.
//
// It is a scalar for the model templates like Jet: arithmetic with itself and
// with doubles, the elementary functions of jet.hpp, comparisons on the value,
// and usable as the T of a Jet<T, M>.
#include <array>
#include <cmath>
#include <type_traits>

#include "ad/jet.hpp"

namespace statlin::ad {

template <int N>
struct HessianJet {
  static_assert(N > 0, "a HessianJet needs at least one variable");
  static constexpr int packed = N * (N + 1) / 2;
  double a = 0.0;             // value
  std::array<double, N> g{};  // gradient
  std::array<double, packed>
      h{};  // Hessian, upper triangle row by row: (0,0), (0,1), ..., (1,1), ...

  constexpr HessianJet() = default;
  template <class S, std::enable_if_t<std::is_arithmetic_v<S>, int> = 0>
  constexpr HessianJet(S value) : a(static_cast<double>(value)) {}

  // The independent variable number i with the given value.
  static HessianJet variable(double value, int i) {
    HessianJet x(value);
    x.g[i] = 1.0;
    return x;
  }
  // The (r, c) second derivative, either order.
  double hessian(int r, int c) const {
    if (r > c) std::swap(r, c);
    return h[r * N - r * (r - 1) / 2 + (c - r)];
  }

  HessianJet& operator+=(const HessianJet& b) { return *this = *this + b; }
  HessianJet& operator-=(const HessianJet& b) { return *this = *this - b; }
  HessianJet& operator*=(const HessianJet& b) { return *this = *this * b; }
  HessianJet& operator/=(const HessianJet& b) { return *this = *this / b; }
};

template <int N>
double value_of(const HessianJet<N>& x) {
  return x.a;
}

// ---- arithmetic -------------------------------------------------------------

template <int N>
HessianJet<N> operator+(const HessianJet<N>& x) {
  return x;
}
template <int N>
HessianJet<N> operator-(const HessianJet<N>& x) {
  HessianJet<N> r;
  r.a = -x.a;
  for (int i = 0; i < N; ++i) r.g[i] = -x.g[i];
  for (int k = 0; k < HessianJet<N>::packed; ++k) r.h[k] = -x.h[k];
  return r;
}
template <int N>
HessianJet<N> operator+(const HessianJet<N>& x, const HessianJet<N>& y) {
  HessianJet<N> r;
  r.a = x.a + y.a;
  for (int i = 0; i < N; ++i) r.g[i] = x.g[i] + y.g[i];
  for (int k = 0; k < HessianJet<N>::packed; ++k) r.h[k] = x.h[k] + y.h[k];
  return r;
}
template <int N>
HessianJet<N> operator-(const HessianJet<N>& x, const HessianJet<N>& y) {
  HessianJet<N> r;
  r.a = x.a - y.a;
  for (int i = 0; i < N; ++i) r.g[i] = x.g[i] - y.g[i];
  for (int k = 0; k < HessianJet<N>::packed; ++k) r.h[k] = x.h[k] - y.h[k];
  return r;
}
// (xy)'' = x y'' + y x'' + x' y'^T + y' x'^T.
template <int N>
HessianJet<N> operator*(const HessianJet<N>& x, const HessianJet<N>& y) {
  HessianJet<N> r;
  r.a = x.a * y.a;
  for (int i = 0; i < N; ++i) r.g[i] = x.a * y.g[i] + y.a * x.g[i];
  int k = 0;
  for (int i = 0; i < N; ++i) {
    const double xi = x.g[i], yi = y.g[i];
    for (int j = i; j < N; ++j, ++k)
      r.h[k] = x.a * y.h[k] + y.a * x.h[k] + xi * y.g[j] + yi * x.g[j];
  }
  return r;
}
// q = x / y from x = q y: q'' = (x'' - q y'' - q' y'^T - y' q'^T) / y.
template <int N>
HessianJet<N> operator/(const HessianJet<N>& x, const HessianJet<N>& y) {
  HessianJet<N> r;
  const double inv = 1.0 / y.a;
  r.a = x.a * inv;
  for (int i = 0; i < N; ++i) r.g[i] = (x.g[i] - r.a * y.g[i]) * inv;
  int k = 0;
  for (int i = 0; i < N; ++i) {
    const double ri = r.g[i], yi = y.g[i];
    for (int j = i; j < N; ++j, ++k)
      r.h[k] = (x.h[k] - r.a * y.h[k] - ri * y.g[j] - yi * r.g[j]) * inv;
  }
  return r;
}

template <int N>
HessianJet<N> operator+(const HessianJet<N>& x, double c) {
  HessianJet<N> r = x;
  r.a += c;
  return r;
}
template <int N>
HessianJet<N> operator+(double c, const HessianJet<N>& x) {
  return x + c;
}
template <int N>
HessianJet<N> operator-(const HessianJet<N>& x, double c) {
  HessianJet<N> r = x;
  r.a -= c;
  return r;
}
template <int N>
HessianJet<N> operator-(double c, const HessianJet<N>& x) {
  HessianJet<N> r = -x;
  r.a += c;
  return r;
}
template <int N>
HessianJet<N> operator*(const HessianJet<N>& x, double c) {
  HessianJet<N> r;
  r.a = x.a * c;
  for (int i = 0; i < N; ++i) r.g[i] = x.g[i] * c;
  for (int k = 0; k < HessianJet<N>::packed; ++k) r.h[k] = x.h[k] * c;
  return r;
}
template <int N>
HessianJet<N> operator*(double c, const HessianJet<N>& x) {
  return x * c;
}
template <int N>
HessianJet<N> operator/(const HessianJet<N>& x, double c) {
  return x * (1.0 / c);
}
template <int N>
HessianJet<N> operator/(double c, const HessianJet<N>& y) {
  return HessianJet<N>(c) / y;
}

#define STATLIN_HESSIAN_JET_COMPARISON(op)                           \
  template <int N>                                                   \
  bool operator op(const HessianJet<N>& x, const HessianJet<N>& y) { \
    return x.a op y.a;                                               \
  }                                                                  \
  template <int N>                                                   \
  bool operator op(const HessianJet<N>& x, double c) {               \
    return x.a op c;                                                 \
  }                                                                  \
  template <int N>                                                   \
  bool operator op(double c, const HessianJet<N>& x) {               \
    return c op x.a;                                                 \
  }
STATLIN_HESSIAN_JET_COMPARISON(<)
STATLIN_HESSIAN_JET_COMPARISON(>)
STATLIN_HESSIAN_JET_COMPARISON(<=)
STATLIN_HESSIAN_JET_COMPARISON(>=)
STATLIN_HESSIAN_JET_COMPARISON(==)
STATLIN_HESSIAN_JET_COMPARISON(!=)
#undef STATLIN_HESSIAN_JET_COMPARISON

// ---- elementary functions: phi(x)'' = phi'(x) x'' + phi''(x) x' x'^T ----------

namespace detail {
template <int N>
HessianJet<N> chain2(const HessianJet<N>& x, double f, double df, double d2f) {
  HessianJet<N> r;
  r.a = f;
  for (int i = 0; i < N; ++i) r.g[i] = df * x.g[i];
  int k = 0;
  for (int i = 0; i < N; ++i) {
    const double xi = d2f * x.g[i];
    for (int j = i; j < N; ++j, ++k) r.h[k] = df * x.h[k] + xi * x.g[j];
  }
  return r;
}
}  // namespace detail

template <int N>
HessianJet<N> sqrt(const HessianJet<N>& x) {
  const double s = std::sqrt(x.a);
  const double d = 0.5 / s;
  return detail::chain2(x, s, d, -0.5 * d / x.a);
}
template <int N>
HessianJet<N> exp(const HessianJet<N>& x) {
  const double e = std::exp(x.a);
  return detail::chain2(x, e, e, e);
}
template <int N>
HessianJet<N> log(const HessianJet<N>& x) {
  const double inv = 1.0 / x.a;
  return detail::chain2(x, std::log(x.a), inv, -inv * inv);
}
template <int N>
HessianJet<N> sin(const HessianJet<N>& x) {
  const double s = std::sin(x.a);
  return detail::chain2(x, s, std::cos(x.a), -s);
}
template <int N>
HessianJet<N> cos(const HessianJet<N>& x) {
  const double c = std::cos(x.a);
  return detail::chain2(x, c, -std::sin(x.a), -c);
}
template <int N>
HessianJet<N> tanh(const HessianJet<N>& x) {
  const double t = std::tanh(x.a);
  const double d = 1.0 - t * t;
  return detail::chain2(x, t, d, -2.0 * t * d);
}
template <int N>
HessianJet<N> atan(const HessianJet<N>& x) {
  const double d = 1.0 / (1.0 + x.a * x.a);
  return detail::chain2(x, std::atan(x.a), d, -2.0 * x.a * d * d);
}
template <int N>
HessianJet<N> pow(const HessianJet<N>& x, double p) {
  return detail::chain2(x, std::pow(x.a, p), p * std::pow(x.a, p - 1.0),
                        p * (p - 1.0) * std::pow(x.a, p - 2.0));
}
template <int N>
HessianJet<N> abs(const HessianJet<N>& x) {
  return x < 0.0 ? -x : x;
}

}  // namespace statlin::ad
