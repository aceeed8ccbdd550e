#pragma once
// The saturation of the paper's §4.3: sat_a^b(s) = (a+b)/2 + (|s-a| - |s-b|)/2,
// exact, and smoothed by replacing |s| with sqrt(s^2 + eps^2) (eq. sat2).
#include <algorithm>
#include <cmath>

namespace statlin {

template <class T>
T smooth_saturation(const T& s, double a, double b, double eps) {
  using std::sqrt;
  const T da = s - a;
  const T db = s - b;
  return 0.5 * (a + b) + 0.5 * (sqrt(da * da + eps * eps) - sqrt(db * db + eps * eps));
}

inline double exact_saturation(double s, double a, double b) {
  return std::clamp(s, a, b);
}

}  // namespace statlin
