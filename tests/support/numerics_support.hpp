#pragma once
// Shared helpers of the numerical tests (test_moment_system.cpp,
// test_cvodes_integrator.cpp): seeded admissible sample points for any
// registered problem, the natural scales of z and u, and a finite-difference
// check in scaled variables built on src/core/derivative_check.hpp.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/derivative_check.hpp"
#include "moments/packing.hpp"
#include "ocp/ocp.hpp"

namespace statlin::testing {

// A number in 3-digit scientific notation, for test reports and properties.
inline std::string sci(double v) {
  std::ostringstream s;
  s.precision(3);
  s << std::scientific << v;
  return s.str();
}

// The partial-feedback problems (paper Problems 7, 8): nu = (rho, theta, Kn[4], Kd[4]).
inline bool is_feedback(const Ocp& ocp) {
  const auto& names = ocp.data().control_names;
  return ocp.nu() == 10 && !names.empty() && names[0] == "rho";
}

// Packs a full symmetric matrix into z (after the mean).
inline void set_covariance(const Ocp& ocp, const Eigen::MatrixXd& P, Eigen::VectorXd& z) {
  if (!ocp.has_moments()) return;
  const Eigen::MatrixXd Pc = P;  // symmetric: column-major data is the row-major matrix
  pack_upper(Pc.data(), ocp.nx(), z.data() + ocp.nx());
}

// The natural magnitude of each component of z at a state z_ref: max(1, |m_i|)
// for the mean, sqrt(s_i s_j) for P_ij with s_i = max(P_ii, 1e-12 max_k P_kk).
// Derivatives are compared in the variables z_i / scale_i, so that entries of
// very different units (m, kg, m/s; P_mu_mu ~ 1e3 next to P_vz_vz ~ 1) are all O(1).
inline Eigen::VectorXd state_scale(const Ocp& ocp, const Eigen::VectorXd& z_ref) {
  const int nx = ocp.nx();
  Eigen::VectorXd s(ocp.nz());
  for (int i = 0; i < nx; ++i) s(i) = std::max(1.0, std::abs(z_ref(i)));
  if (ocp.has_moments()) {
    const Eigen::MatrixXd P = ocp.covariance(z_ref.data());
    const double floor = std::max(1e-300, 1e-12 * P.diagonal().cwiseAbs().maxCoeff());
    Eigen::VectorXd d(nx);
    for (int i = 0; i < nx; ++i) d(i) = std::sqrt(std::max(P(i, i), floor));
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j) s(nx + packed_index(i, j, nx)) = d(i) * d(j);
  }
  return s;
}

// The natural magnitude of each control component: for the feedback
// parameters, rho and theta are O(1) and a gain K_i is measured by K_i * m_i
// (the change of thrust norm or angle it causes), so its scale is 1/max(1, |m_i|);
// otherwise max(1, |u_guess_i|).
inline Eigen::VectorXd control_scale(const Ocp& ocp, const Eigen::VectorXd& m) {
  Eigen::VectorXd s(ocp.nu());
  if (is_feedback(ocp)) {
    s(0) = s(1) = 1.0;
    for (int i = 0; i < 4; ++i) s(2 + i) = s(6 + i) = 1.0 / std::max(1.0, std::abs(m(i)));
  } else {
    for (int i = 0; i < ocp.nu(); ++i) s(i) = std::max(1.0, std::abs(ocp.data().u_guess(i)));
  }
  return s;
}

// A random symmetric positive-definite covariance resembling P0: a random
// correlation matrix (off-diagonals up to ~0.6) scaled by perturbed P0 variances.
inline Eigen::MatrixXd random_covariance(const Ocp& ocp, std::mt19937& rng) {
  const int nx = ocp.nx();
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  Eigen::MatrixXd B(nx, nx);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nx; ++j) B(i, j) = d(rng);
  Eigen::MatrixXd C = B * B.transpose() + 0.5 * nx * Eigen::MatrixXd::Identity(nx, nx);
  const Eigen::VectorXd isd = C.diagonal().cwiseSqrt().cwiseInverse();
  C = isd.asDiagonal() * C * isd.asDiagonal();
  const Eigen::MatrixXd P0 = ocp.data().P0;
  const double p0max = std::max(1e-6, P0.diagonal().maxCoeff());
  Eigen::VectorXd sd(nx);
  for (int i = 0; i < nx; ++i)
    sd(i) = std::sqrt(std::max(P0(i, i), 1e-3 * p0max)) * std::exp(0.5 * d(rng));
  return sd.asDiagonal() * C * sd.asDiagonal();
}

// How the feedback gains of a sample are drawn.
enum class Gains {
  raw,        // |K_i| in [1e-3, 1e-2] as numbers: K.m is large, the thrust command saturates
  normalized  // |K_i m_i| in [1e-3, 1e-2]: the command rho + Kn.m stays near rho
};

struct SamplePoint {
  Eigen::VectorXd z, u;
};

// A seeded admissible point: m = m0 perturbed by up to 5% (of max(1, |m0_i|)),
// P a random SPD matrix like P0, u = u_guess perturbed. For the feedback
// problems rho is drawn in (umin, umax) - in the middle, or within 2 eps of a
// bound when `near_bound` (the region where the smooth saturation bends) -
// theta near pi/2, and the gains small and nonzero with random signs.
inline SamplePoint sample_point(const Ocp& ocp, std::mt19937& rng, Gains gains, int near_bound,
                                double umin, double umax, double eps) {
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  std::uniform_real_distribution<double> mag(1e-3, 1e-2);
  SamplePoint p;
  p.z = ocp.initial_state();
  for (int i = 0; i < ocp.nx(); ++i) p.z(i) += 0.05 * d(rng) * std::max(1.0, std::abs(p.z(i)));
  set_covariance(ocp, random_covariance(ocp, rng), p.z);
  p.u = ocp.data().u_guess;
  if (is_feedback(ocp)) {
    if (near_bound < 0)
      p.u(0) = umin + 2 * eps * std::abs(d(rng)) + 1e-3;
    else if (near_bound > 0)
      p.u(0) = umax - 2 * eps * std::abs(d(rng)) - 1e-3;
    else
      p.u(0) = 0.5 * (umin + umax) + 0.2 * (umax - umin) * d(rng);
    p.u(1) = M_PI / 2 + 0.2 * d(rng);
    for (int i = 0; i < 8; ++i) {
      const double sign = d(rng) < 0 ? -1.0 : 1.0;
      const double m_i = std::max(1.0, std::abs(p.z(i % 4)));
      p.u(2 + i) = sign * mag(rng) / (gains == Gains::normalized ? m_i : 1.0);
    }
  } else {
    for (int i = 0; i < ocp.nu(); ++i) {
      p.u(i) += 0.2 * d(rng) * std::max(1.0, std::abs(p.u(i)));
      p.u(i) = std::clamp(p.u(i), ocp.data().u_lower(i), ocp.data().u_upper(i));
    }
  }
  return p;
}

// check_jacobian in the scaled variables xi = x / col_scale, outputs y / row_scale:
// compares diag(1/row) J diag(col) with the central difference (step `step`
// in xi) in the mixed relative metric of compare_jacobians.
inline DerivativeCheck scaled_check(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                    const Eigen::VectorXd& x, const Eigen::MatrixXd& J,
                                    const Eigen::VectorXd& col_scale,
                                    const Eigen::VectorXd& row_scale, double step) {
  const Eigen::VectorXd xi = x.cwiseQuotient(col_scale);
  const auto g = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
    return f(v.cwiseProduct(col_scale)).cwiseQuotient(row_scale);
  };
  const Eigen::MatrixXd Js = row_scale.cwiseInverse().asDiagonal() * J * col_scale.asDiagonal();
  return check_jacobian(g, xi, Js, step);
}

}  // namespace statlin::testing

namespace statlin::testing {

// Like scaled_check, with the central differences at steps h and h/2 combined
// by one Richardson step, (4 D(h/2) - D(h)) / 3, which cancels the h^2 term of
// the truncation error. For functions that are only available to ~1e-11
// (integrated flows), this allows a step large enough to keep the integration
// noise (~1e-11 / h) small while the remaining truncation error is O(h^4).
inline DerivativeCheck richardson_check(
    const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x,
    const Eigen::MatrixXd& J, const Eigen::VectorXd& col_scale, const Eigen::VectorXd& row_scale,
    double step) {
  const Eigen::VectorXd xi = x.cwiseQuotient(col_scale);
  const auto g = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
    return f(v.cwiseProduct(col_scale)).cwiseQuotient(row_scale);
  };
  const Eigen::MatrixXd Js = row_scale.cwiseInverse().asDiagonal() * J * col_scale.asDiagonal();
  const Eigen::MatrixXd d1 = central_difference(g, xi, step);
  const Eigen::MatrixXd d2 = central_difference(g, xi, 0.5 * step);
  return compare_jacobians(Js, (4.0 * d2 - d1) / 3.0);
}

}  // namespace statlin::testing
