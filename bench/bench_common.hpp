#pragma once
// Control laws shared by the benchmarks (bench_*.cpp): deterministic, smooth,
// admissible (thrust norm in [umin, umax] = [0.2, 0.8]), not optima.
#include <cmath>

#include "integrators/control_law.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "problems/registry.hpp"

namespace statlin_bench {

using statlin::ControlLaw;
using statlin::CvodesIntegrator;

inline constexpr double kTf = 30.0;    // s
inline constexpr int kIntervals = 30;  // piecewise-linear control: 31 knots

// A piecewise-linear thrust of norm in [0.2, 0.8] (0.5 +- 0.3) and angle
// around 1.3 rad from the horizontal: smooth, admissible, not an optimum.
inline ControlLaw thrust_law(int intervals = kIntervals) {
  ControlLaw law;
  law.interpolation = statlin::Interpolation::piecewise_linear;
  law.values.resize(2, intervals + 1);
  for (int k = 0; k <= intervals; ++k) {
    const double s = static_cast<double>(k) / intervals;
    law.knots.push_back(s);
    const double r = 0.5 + 0.3 * std::sin(7.0 * s + 0.3);
    const double a = 1.3 + 0.2 * std::cos(5.0 * s);
    law.values(0, k) = r * std::cos(a);
    law.values(1, k) = r * std::sin(a);
  }
  law.knots.back() = 1.0;
  return law;
}

// Feedback parameters nu = (rho, theta, Kn, Kd) (absolute form) that
// reproduce `thrust_law` along the open-loop mean trajectory, with small gains.
inline ControlLaw feedback_law(int intervals = kIntervals) {
  const auto open_loop = statlin::load_problem("powered_descent_open_loop", {});
  const ControlLaw base = thrust_law(intervals);
  CvodesIntegrator integrator(open_loop.ocp);
  const auto mean = integrator.integrate(open_loop.ocp->initial_state(), kTf, base, base.knots);
  const double Kn[4] = {-2e-4, -2e-4, -4e-3, -4e-3}, Kd[4] = {1e-4, -1e-4, 2e-3, -2e-3};
  ControlLaw law;
  law.interpolation = statlin::Interpolation::piecewise_linear;
  law.knots = base.knots;
  law.values.resize(10, intervals + 1);
  for (int k = 0; k <= intervals; ++k) {
    double kn = 0.0, kd = 0.0;
    for (int i = 0; i < 4; ++i) {
      kn += Kn[i] * mean.z(i, k);
      kd += Kd[i] * mean.z(i, k);
    }
    law.values(0, k) = std::hypot(base.values(0, k), base.values(1, k)) - kn;
    law.values(1, k) = std::atan2(base.values(1, k), base.values(0, k)) - kd;
    for (int i = 0; i < 4; ++i) {
      law.values(2 + i, k) = Kn[i];
      law.values(6 + i, k) = Kd[i];
    }
  }
  return law;
}

}  // namespace statlin_bench
