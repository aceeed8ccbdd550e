#pragma once
// The saturation of the paper's §4.3: sat_a^b(s) = (a+b)/2 + (|s-a| - |s-b|)/2,
// exact, and smoothed by replacing |s| with sqrt(s^2 + eps^2) (eq. sat2).
#include <algorithm>
#include <cmath>

#include "core/lanes.hpp"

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
// The same per lane (lanes::min and max are std::min and max, so std::clamp).
inline lanes::Pack exact_saturation(const lanes::Pack& s, double a, double b) {
  return min(max(s, lanes::Pack(a)), lanes::Pack(b));
}

}  // namespace statlin
