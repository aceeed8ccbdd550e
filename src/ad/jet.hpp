#pragma once
// Forward-mode dual numbers of fixed size, nestable to any order.
//
// A `Jet<T, N>` carries a value of type T and N directional derivatives of type
// T. With T = double it gives first derivatives; with T = Jet<double, M> it
// gives second derivatives, and so on (the Ceres pattern: models are written
// once as templates and evaluated with whatever scalar the caller needs). The
// derivative part is a std::array, so nothing here ever touches the heap.
#include <array>
#include <cmath>
#include <type_traits>

namespace statlin::ad {

template <class T, int N>
struct Jet {
  static_assert(N > 0, "a Jet needs at least one derivative direction");
  T a{};                 // value
  std::array<T, N> v{};  // derivatives

  constexpr Jet() = default;
  // Implicit from arithmetic constants so that models can write `T(2) * x` or `x + 1.0`.
  template <class S, std::enable_if_t<std::is_arithmetic_v<S>, int> = 0>
  constexpr Jet(S value) : a(static_cast<double>(value)) {}
  // From the value type, when T is itself a Jet (nested levels).
  template <class U = T, std::enable_if_t<!std::is_arithmetic_v<U>, int> = 0>
  constexpr Jet(const T& value) : a(value) {}

  Jet& operator+=(const Jet& b) { return *this = *this + b; }
  Jet& operator-=(const Jet& b) { return *this = *this - b; }
  Jet& operator*=(const Jet& b) { return *this = *this * b; }
  Jet& operator/=(const Jet& b) { return *this = *this / b; }
};

template <class X>
struct is_jet : std::false_type {};
template <class T, int N>
struct is_jet<Jet<T, N>> : std::true_type {};

// The innermost double of any (nested) scalar.
inline double value_of(double x) {
  return x;
}
template <class T, int N>
double value_of(const Jet<T, N>& x) {
  return value_of(x.a);
}

// ---- arithmetic -------------------------------------------------------------

template <class T, int N>
Jet<T, N> operator+(const Jet<T, N>& x) {
  return x;
}
template <class T, int N>
Jet<T, N> operator-(const Jet<T, N>& x) {
  Jet<T, N> r;
  r.a = -x.a;
  for (int i = 0; i < N; ++i) r.v[i] = -x.v[i];
  return r;
}
template <class T, int N>
Jet<T, N> operator+(const Jet<T, N>& x, const Jet<T, N>& y) {
  Jet<T, N> r;
  r.a = x.a + y.a;
  for (int i = 0; i < N; ++i) r.v[i] = x.v[i] + y.v[i];
  return r;
}
template <class T, int N>
Jet<T, N> operator-(const Jet<T, N>& x, const Jet<T, N>& y) {
  Jet<T, N> r;
  r.a = x.a - y.a;
  for (int i = 0; i < N; ++i) r.v[i] = x.v[i] - y.v[i];
  return r;
}
template <class T, int N>
Jet<T, N> operator*(const Jet<T, N>& x, const Jet<T, N>& y) {
  Jet<T, N> r;
  r.a = x.a * y.a;
  for (int i = 0; i < N; ++i) r.v[i] = x.a * y.v[i] + x.v[i] * y.a;
  return r;
}
template <class T, int N>
Jet<T, N> operator/(const Jet<T, N>& x, const Jet<T, N>& y) {
  Jet<T, N> r;
  const T inv = T(1.0) / y.a;
  r.a = x.a * inv;
  for (int i = 0; i < N; ++i) r.v[i] = (x.v[i] - r.a * y.v[i]) * inv;
  return r;
}

// Mixed with a plain double: cheaper than promoting the constant to a Jet.
template <class T, int N>
Jet<T, N> operator+(const Jet<T, N>& x, double c) {
  Jet<T, N> r = x;
  r.a = x.a + c;
  return r;
}
template <class T, int N>
Jet<T, N> operator+(double c, const Jet<T, N>& x) {
  return x + c;
}
template <class T, int N>
Jet<T, N> operator-(const Jet<T, N>& x, double c) {
  Jet<T, N> r = x;
  r.a = x.a - c;
  return r;
}
template <class T, int N>
Jet<T, N> operator-(double c, const Jet<T, N>& x) {
  Jet<T, N> r = -x;
  r.a = c - x.a;
  return r;
}
template <class T, int N>
Jet<T, N> operator*(const Jet<T, N>& x, double c) {
  Jet<T, N> r;
  r.a = x.a * c;
  for (int i = 0; i < N; ++i) r.v[i] = x.v[i] * c;
  return r;
}
template <class T, int N>
Jet<T, N> operator*(double c, const Jet<T, N>& x) {
  return x * c;
}
template <class T, int N>
Jet<T, N> operator/(const Jet<T, N>& x, double c) {
  return x * (1.0 / c);
}
template <class T, int N>
Jet<T, N> operator/(double c, const Jet<T, N>& y) {
  Jet<T, N> r;
  const T inv = T(1.0) / y.a;
  r.a = c * inv;
  const T d = -r.a * inv;
  for (int i = 0; i < N; ++i) r.v[i] = d * y.v[i];
  return r;
}

// ---- comparisons act on the value (branching in a model is piecewise smooth) ----

#define STATLIN_JET_COMPARISON(op)                           \
  template <class T, int N>                                  \
  bool operator op(const Jet<T, N>& x, const Jet<T, N>& y) { \
    return x.a op y.a;                                       \
  }                                                          \
  template <class T, int N>                                  \
  bool operator op(const Jet<T, N>& x, double c) {           \
    return x.a op c;                                         \
  }                                                          \
  template <class T, int N>                                  \
  bool operator op(double c, const Jet<T, N>& x) {           \
    return c op x.a;                                         \
  }
STATLIN_JET_COMPARISON(<)
STATLIN_JET_COMPARISON(>)
STATLIN_JET_COMPARISON(<=)
STATLIN_JET_COMPARISON(>=)
STATLIN_JET_COMPARISON(==)
STATLIN_JET_COMPARISON(!=)
#undef STATLIN_JET_COMPARISON

// ---- elementary functions: chain rule with the derivative evaluated at level T ----

namespace detail {
template <class T, int N>
Jet<T, N> chain(const Jet<T, N>& x, const T& fx, const T& dfx) {
  Jet<T, N> r;
  r.a = fx;
  for (int i = 0; i < N; ++i) r.v[i] = dfx * x.v[i];
  return r;
}
}  // namespace detail

template <class T, int N>
Jet<T, N> sqrt(const Jet<T, N>& x) {
  using std::sqrt;
  const T s = sqrt(x.a);
  return detail::chain(x, s, T(0.5) / s);
}
template <class T, int N>
Jet<T, N> exp(const Jet<T, N>& x) {
  using std::exp;
  const T e = exp(x.a);
  return detail::chain(x, e, e);
}
template <class T, int N>
Jet<T, N> log(const Jet<T, N>& x) {
  using std::log;
  return detail::chain(x, log(x.a), T(1.0) / x.a);
}
template <class T, int N>
Jet<T, N> sin(const Jet<T, N>& x) {
  using std::cos;
  using std::sin;
  return detail::chain(x, sin(x.a), cos(x.a));
}
template <class T, int N>
Jet<T, N> cos(const Jet<T, N>& x) {
  using std::cos;
  using std::sin;
  return detail::chain(x, cos(x.a), -sin(x.a));
}
template <class T, int N>
Jet<T, N> tanh(const Jet<T, N>& x) {
  using std::tanh;
  const T t = tanh(x.a);
  return detail::chain(x, t, T(1.0) - t * t);
}
template <class T, int N>
Jet<T, N> atan(const Jet<T, N>& x) {
  using std::atan;
  return detail::chain(x, atan(x.a), T(1.0) / (T(1.0) + x.a * x.a));
}
template <class T, int N>
Jet<T, N> pow(const Jet<T, N>& x, double p) {
  using std::pow;
  return detail::chain(x, pow(x.a, p), T(p) * pow(x.a, p - 1.0));
}
// |x|: differentiable away from 0; the sign is taken from the value.
template <class T, int N>
Jet<T, N> abs(const Jet<T, N>& x) {
  return x < 0.0 ? -x : x;
}

// ---- seeding and extraction ---------------------------------------------------

// x_i as an independent variable in direction `offset + i`.
template <class J, class T>
void seed(const T* x, int count, int offset, J* out) {
  for (int i = 0; i < count; ++i) {
    out[i] = J(x[i]);
    out[i].v[offset + i] = T(1.0);
  }
}
// x_i as an independent variable of a second-order Jet<Jet<T, N>, M>: direction
// `offset + i` on both levels, so that out.v[r].v[c] is the (r, c) second derivative.
template <class J, class T>
void seed_twice(const T* x, int count, int offset, J* out) {
  using Inner = decltype(out->a);
  for (int i = 0; i < count; ++i) {
    out[i] = J(Inner(x[i]));
    out[i].a.v[offset + i] = T(1.0);
    out[i].v[offset + i].a = T(1.0);
  }
}

// x_i as constants (no derivative).
template <class J, class T>
void constant(const T* x, int count, J* out) {
  for (int i = 0; i < count; ++i) out[i] = J(x[i]);
}

}  // namespace statlin::ad
