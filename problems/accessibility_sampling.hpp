#pragma once
// Where the accessibility test (src/diagnostics/accessibility.hpp) samples each
// problem's controls: ProblemData's box by default, and windows of the natural
// size where a problem's controls are unbounded and of very different units.
#include <algorithm>
#include <cmath>

#include "diagnostics/accessibility.hpp"
#include "problems/powered_descent_feedback.hpp"

namespace statlin {

template <class Model>
AccessibilitySampling accessibility_sampling(const Model& model) {
  AccessibilitySampling s = default_sampling(model.data());
  s.admissible = admissible_at_initial_mean(model);
  return s;
}

// nu = (rho, theta, Kn, Kd) is unbounded. A gain multiplies a state of scale
// S_i (1e3 m, 1e2 m/s): the default window |K_i| <= 1 would make the thrust
// command ~1e3 and its angle wind ~1e3 rad across the sampling box, so the
// jets' coefficients would grow like 1e3^r. Sized instead by the effect over
// one state scale: |Kn_i S_i| <= 0.1 (of thrust fraction), |Kd_i S_i| <= 0.5
// (rad), rho in [umin, umax], theta within 1 rad of thrust-up. The rank of an
// analytic family is the same for any open set of its parameters, so the
// window changes the conditioning, not the answer. No admissibility filter:
// the paper's claim is over every nu (f_FB has no saturation in Problem 8), and
// the chance constraints bound (m, P), in the solver's parametrisation of nu,
// not this family's absolute one.
template <Saturation saturation>
AccessibilitySampling accessibility_sampling(const PoweredDescentFeedback<saturation>& model) {
  AccessibilitySampling s = default_sampling(model.data());
  const auto& p = model.parameters();
  Eigen::VectorXd half(10);
  half(0) = 0.5 * (p.umax - p.umin);
  half(1) = 1.0;
  for (int i = 0; i < 4; ++i) {
    half(2 + i) = 0.1 / s.state_scale(i);
    half(6 + i) = 0.5 / s.state_scale(i);
  }
  Eigen::VectorXd center = Eigen::VectorXd::Zero(10);
  center(0) = 0.5 * (p.umin + p.umax);
  center(1) = M_PI / 2;
  // Within the problem's own bounds (e.g. a finite gain_max) where it has them.
  const ProblemData& data = model.data();
  for (int i = 0; i < 10; ++i) {
    s.u_lower(i) = std::max(center(i) - half(i), data.u_lower(i));
    s.u_upper(i) = std::min(center(i) + half(i), data.u_upper(i));
  }
  return s;
}

}  // namespace statlin
