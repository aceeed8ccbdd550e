#pragma once
// Powered descent of a space vehicle in 2-D (paper §4, eq. dynVL):
// x = (y, z, vy, vz, mu), r' = v, v' = (T/mu) u - (0, g0), mu' = -q |u|.
// The three paper problems share these parameters and dynamics and differ in
// their control: the thrust itself (Problem 5) or the parameters nu of a
// partial feedback on (r, v) (Problems 7 and 8).
#include <array>
#include <string>

#include "config/config.hpp"
#include "model/problem_data.hpp"

namespace statlin::powered_descent {

inline constexpr int nx = 5;
inline constexpr int nw_max = 5;

enum class Dispersion { column, diagonal };

struct Parameters {
  double T = 1e6, umin = 0.2, umax = 0.8, q = 300, g0 = 9.81;
  std::array<double, nx> sigma{};  // N; the dispersion is sigma_scale * sigma / mu
  double sigma_scale = 1.0;
  Dispersion dispersion = Dispersion::column;
};

// Reads the keys every powered-descent config has and fills the common parts
// of `data` (states, m0, P0, Q, Qf, target r = v = 0, tf bounds).
Parameters read_parameters(const Config& config, ProblemData& data);

// The unperturbed dynamics for a thrust u of norm `norm` (norm = |u|, passed in
// because the feedback problems know it without a square root).
template <class T>
void dynamics(const Parameters& p, const T* x, const T& uy, const T& uz, const T& norm, T* dx) {
  const T thrust_per_mass = p.T / x[4];
  dx[0] = x[2];
  dx[1] = x[3];
  dx[2] = thrust_per_mass * uy;
  dx[3] = thrust_per_mass * uz - p.g0;
  dx[4] = -p.q * norm;
}

// G = sigma_scale * sigma / mu: one Brownian column (the paper's §4.1), or one per state.
// Zeroed row by row: for doubles GCC turns one 25-entry fill into `rep stos`,
// whose start-up cost dominated the Monte Carlo step (bench_monte_carlo).
template <class T>
void dispersion(const Parameters& p, const T* x, T* g) {
  const T inv_mu = 1.0 / x[4];
  const bool column = p.dispersion == Dispersion::column;
  for (int i = 0; i < nx; ++i) {
    T* const row = g + i * nw_max;
    for (int w = 0; w < nw_max; ++w) row[w] = T(0.0);
    row[column ? 0 : i] = (p.sigma_scale * p.sigma[i]) * inv_mu;
  }
}

// The cost of Problems 5, 7, 8: psi = -mu(tf) (fuel), no running cost on the mean.
template <class T>
T terminal_cost(const T* x) {
  return -x[4];
}

}  // namespace statlin::powered_descent
