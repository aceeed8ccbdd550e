#pragma once
// lanes::Pack: kWidth doubles operated on element-wise, the scalar type with
// which Monte Carlo evaluates a model's templated f and G for kWidth samples at
// once (GCC/Clang vector extensions: SSE2 registers at the default flags,
// wider ones where the target has them).
//
// Contract: every operation is element-wise and is, lane by lane, exactly the
// IEEE operation a double would do (+ - * / sqrt, comparisons, selection), so
// a lane's result does not depend on the other lanes or on which lane a value
// occupies. Nothing here reassociates or contracts: the build does not enable
// FMA at the default flags, and these functions are written without it, so
// a lane gives the bits of the same formula evaluated on one double.
//
// log, sin and cos are polynomial (fdlibm's kernels) with errors below 1 ulp
// over the arguments Monte Carlo gives them (tests/unit/test_lanes.cpp
// measures them against long double); they are not std::log etc. and differ
// from them in the last bit now and then.
#include <cmath>
#include <cstdint>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

// Pack's functions pass 32-byte vectors by value; GCC notes (-Wpsabi) that
// their ABI differs without AVX. They are inline and internal to each
// program, so the note is silenced for every file that includes this one
// (GCC issues it at the end of the file, where a push/pop would have ended).
#pragma GCC diagnostic ignored "-Wpsabi"

namespace statlin::lanes {

inline constexpr int kWidth = 4;

using VecD = double __attribute__((vector_size(kWidth * sizeof(double))));
using VecU = std::uint64_t __attribute__((vector_size(kWidth * sizeof(std::uint64_t))));
using VecI = std::int64_t __attribute__((vector_size(kWidth * sizeof(std::int64_t))));

inline VecU bits(VecD x) {
  return __builtin_bit_cast(VecU, x);
}
inline VecD from_bits(VecU x) {
  return __builtin_bit_cast(VecD, x);
}

struct Pack {
  VecD v;

  Pack() = default;
  // A constant in a model formula, as for a Jet. Each lane set (0 + s would turn -0 into +0).
  Pack(double s) {  // NOLINT(google-explicit-constructor)
    for (int i = 0; i < kWidth; ++i) v[i] = s;
  }
  explicit Pack(VecD x) : v(x) {}

  double operator[](int i) const { return v[i]; }
  void set(int i, double s) { v[i] = s; }

  Pack& operator+=(const Pack& b) { return v += b.v, *this; }
  Pack& operator-=(const Pack& b) { return v -= b.v, *this; }
  Pack& operator*=(const Pack& b) { return v *= b.v, *this; }
  Pack& operator/=(const Pack& b) { return v /= b.v, *this; }
};

inline Pack operator+(const Pack& a, const Pack& b) {
  return Pack(a.v + b.v);
}
inline Pack operator-(const Pack& a, const Pack& b) {
  return Pack(a.v - b.v);
}
inline Pack operator*(const Pack& a, const Pack& b) {
  return Pack(a.v * b.v);
}
inline Pack operator/(const Pack& a, const Pack& b) {
  return Pack(a.v / b.v);
}
inline Pack operator-(const Pack& a) {
  return Pack(-a.v);
}
inline Pack operator+(const Pack& a) {
  return a;
}

// Element-wise select by bits: where `mask` is all ones, a; where zero, b.
// (GCC lowers a vector `?:` wider than the target's registers lane by lane.)
inline VecD select(VecU mask, VecD a, VecD b) {
  return from_bits((bits(a) & mask) | (bits(b) & ~mask));
}
inline VecU mask(VecI comparison) {
  return __builtin_bit_cast(VecU, comparison);
}

// As std::max / std::min (and so std::clamp): max(a, b) = a < b ? b : a, min(a, b) = b < a ? b : a.
inline Pack max(const Pack& a, const Pack& b) {
  return Pack(select(mask(a.v < b.v), b.v, a.v));
}
inline Pack min(const Pack& a, const Pack& b) {
  return Pack(select(mask(b.v < a.v), b.v, a.v));
}
inline Pack abs(const Pack& a) {
  return Pack(from_bits(bits(a.v) & ~(VecU{} + (1ull << 63))));
}

// Correctly rounded per lane (IEEE), as std::sqrt. Spelled with the SSE2
// instruction where there is one: the element-wise loop would keep a scalar
// square root and its errno branch per lane (-fmath-errno is GCC's default).
inline Pack sqrt(const Pack& a) {
#if defined(__SSE2__)
  static_assert(kWidth == 4);
  using Half = double __attribute__((vector_size(2 * sizeof(double))));
  const Half lo = _mm_sqrt_pd(__builtin_shufflevector(a.v, a.v, 0, 1));
  const Half hi = _mm_sqrt_pd(__builtin_shufflevector(a.v, a.v, 2, 3));
  return Pack(__builtin_shufflevector(lo, hi, 0, 1, 2, 3));
#else
  Pack r;
  for (int i = 0; i < kWidth; ++i) r.v[i] = std::sqrt(a.v[i]);
  return r;
#endif
}

// The natural logarithm of normal positive finite lanes (Monte Carlo's
// uniforms in (0, 1)): fdlibm's e_log.c without its special cases
// (zero, negative, subnormal, infinite and NaN arguments are not handled).
inline Pack log(const Pack& a) {
  constexpr double ln2_hi = 6.93147180369123816490e-01;  // 3fe62e42 fee00000
  constexpr double ln2_lo = 1.90821492927058770002e-10;  // 3dea39ef 35793c76
  constexpr double Lg1 = 6.666666666666735130e-01, Lg2 = 3.999999999940941908e-01,
                   Lg3 = 2.857142874366239149e-01, Lg4 = 2.222219843214978396e-01,
                   Lg5 = 1.818357216161805012e-01, Lg6 = 1.531383769920937332e-01,
                   Lg7 = 1.479819860511658591e-01;
  // a = 2^k (1 + f) with sqrt(2)/2 < 1 + f < sqrt(2), on the high 32 bits as fdlibm does.
  VecU x = bits(a.v);
  VecU hx = (x >> 32) + (0x3ff00000u - 0x3fe6a09eu);
  const VecU e = (hx >> 20) & 0x7ffu;  // k + 1023
  hx = (hx & 0x000fffffu) + 0x3fe6a09eu;
  x = (hx << 32) | (x & 0xffffffffu);
  // k exactly as a double: 2^52 + e has e in its low mantissa bits.
  const VecD dk = from_bits(e | 0x4330000000000000ull) - (0x1p52 + 1023.0);
  const VecD f = from_bits(x) - 1.0;
  const VecD hfsq = 0.5 * f * f;
  const VecD s = f / (2.0 + f);
  const VecD z = s * s;
  const VecD w = z * z;
  const VecD t1 = w * (Lg2 + w * (Lg4 + w * Lg6));
  const VecD t2 = z * (Lg1 + w * (Lg3 + w * (Lg5 + w * Lg7)));
  const VecD R = t2 + t1;
  return Pack(s * (hfsq + R) + dk * ln2_lo - hfsq + f + dk * ln2_hi);
}

namespace detail {
// fdlibm's k_sin.c and k_cos.c kernels on |x| <= pi/4 (no tail).
inline VecD kernel_sin(VecD x) {
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  const VecD z = x * x;
  const VecD w = z * z;
  const VecD r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
  const VecD v = z * x;
  return x + v * (S1 + z * r);
}
inline VecD kernel_cos(VecD x) {
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const VecD z = x * x;
  const VecD w = z * z;
  const VecD r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  const VecD hz = 0.5 * z;
  const VecD one_minus = 1.0 - hz;
  return one_minus + (((1.0 - one_minus) - hz) + z * r);
}
// sin and cos of 2 pi t for |t| <= 1/8 (2 pi t rounded once: <= pi/4).
inline void kernel_sincos_turns(VecD t, VecD& s, VecD& c) {
  const VecD x = t * 6.283185307179586;
  s = kernel_sin(x);
  c = kernel_cos(x);
}
// The quadrant sign and swap of sin/cos(2 pi (t + q/4)), q = 0..3.
// (The mask by arithmetic: SSE2 has no 64-bit integer comparison.)
inline void rotate_quadrant(VecU q, VecD& s, VecD& c) {
  const VecU swap = VecU{} - (q & 1u);  // all ones where q is odd
  const VecD s1 = select(swap, c, s), c1 = select(swap, s, c);
  s = from_bits(bits(s1) ^ ((q & 2u) << 62));
  c = from_bits(bits(c1) ^ (((q + 1u) & 2u) << 62));
}
}  // namespace detail

// sin(2 pi u) and cos(2 pi u) for u in [0, 1] (Box–Muller's angle in turns):
// the reduction to |t| <= 1/8 is exact (u - q/4 for the nearest quarter q/4).
inline void sincos_turns(const Pack& u, Pack& s, Pack& c) {
  constexpr double round = 0x1.8p52;  // adding it rounds 4u (< 2^51) to an integer
  const VecD shifted = 4.0 * u.v + round;
  const VecD q = shifted - round;
  const VecD t = u.v - 0.25 * q;
  detail::kernel_sincos_turns(t, s.v, c.v);
  detail::rotate_quadrant(bits(shifted), s.v, c.v);
}

// sin and cos of an angle of modest size (|a| below about 1e5; the feedback
// law's thrust angle): reduced by the nearest multiple of pi/2 in three
// parts (Cody–Waite, exact products for |q| < 2^20), then the kernels.
inline void sincos(const Pack& a, Pack& s, Pack& c) {
  constexpr double two_over_pi = 6.36619772367581382433e-01;
  // pi/2 = pio2_1 + pio2_2 + pio2_3 (fdlibm's rem_pio2: 33 + 33 + 53 bits).
  constexpr double pio2_1 = 1.57079632673412561417e+00, pio2_2 = 6.07710050630396597660e-11,
                   pio2_3 = 2.02226624871116645580e-21;
  constexpr double round = 0x1.8p52;
  const VecD shifted = a.v * two_over_pi + round;
  const VecD q = shifted - round;
  const VecD r = ((a.v - q * pio2_1) - q * pio2_2) - q * pio2_3;
  s.v = detail::kernel_sin(r);
  c.v = detail::kernel_cos(r);
  detail::rotate_quadrant(bits(shifted), s.v, c.v);
}
inline Pack sin(const Pack& a) {
  Pack s, c;
  sincos(a, s, c);
  return s;
}
inline Pack cos(const Pack& a) {
  Pack s, c;
  sincos(a, s, c);
  return c;
}

}  // namespace statlin::lanes
