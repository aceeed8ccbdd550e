#pragma once
// A Dubins vehicle (x, y, heading theta) at constant speed v, steered by its
// turn rate omega, with process noise on the heading:
//   dx = v cos(theta) dt,   dy = v sin(theta) dt,   dtheta = omega dt + sigma dW.
// It goes from m0 to a target position in minimum time (free tf), plus the
// spread of its final position tr(Qf P(tf)) and a small turn-rate penalty, and
// keeps clear of two discs with probability at least p at every time.
//
// The chance constraint of a disc (centre o, radius r), linearised as in the
// library's Problem 8: with d = m_xy - o, the mean's clearance
// delta = |d| - r, and sigma_n^2 = n^T P_xy n the variance of the position along
// the normal n = d / |d|, ask
//   delta >= Phi^{-1}(p) sigma_n,
// i.e. the mean stays outside the disc pushed out by Phi^{-1}(p) standard
// deviations. The half-plane tangent to the disc at its nearest point
// contains no point of the disc, so for a Gaussian position the probability of
// being clear is at least Phi(delta / sigma_n) >= p. It is written as the pair
//   c_clear = delta >= 0,   c_chance = delta^2 - k^2 sigma_n^2 >= 0   (k = Phi^{-1}(p)),
// squared, as Problem 8's, so that no square root of a variance appears.
//
// Only installed headers are included (the include convention of an installed
// statlin: "model/...", "problems/...").
#include <array>
#include <limits>
#include <string>

#include "config/config.hpp"
#include "core/errors.hpp"
#include "core/normal_quantile.hpp"
#include "model/config_matrices.hpp"
#include "model/problem_data.hpp"

namespace dubins {

// A disc the vehicle must keep clear of.
struct Disc {
  double x = 0.0, y = 0.0, r = 1.0;
};

struct DubinsObstacles {
  static constexpr int nx = 3;      // (x, y, theta)
  static constexpr int nu = 1;      // omega
  static constexpr int nw_max = 1;  // one Brownian motion, on the heading
  static constexpr int nc = 4;      // (clear, chance) for each of the two discs
  static constexpr bool stochastic = true;

  explicit DubinsObstacles(const statlin::Config& config) {
    using statlin::InputError;
    speed_ = statlin::positive_from_config(config, "speed");
    sigma_ = statlin::positive_from_config(config, "sigma", true) *
             statlin::positive_from_config(config, "sigma_scale", true);
    control_weight_ = statlin::positive_from_config(config, "control_weight", true);
    const double p = config.number("p");
    // Below 1/2 the margin k sigma_n is negative and the squared form would no
    // longer be equivalent to delta >= k sigma_n.
    if (!(p >= 0.5 && p < 1.0)) throw InputError("config key 'p' must lie in [0.5, 1)");
    p_ = p;
    quantile_ = statlin::normal_quantile(p);
    for (int i = 0; i < 2; ++i) {
      const std::string key = i == 0 ? "obstacle_a" : "obstacle_b";
      const Eigen::VectorXd v = statlin::vector_from_config(config, key, 3);
      if (!(v(2) > 0.0)) throw InputError("config key '" + key + "': the radius must be positive");
      discs_[i] = Disc{v(0), v(1), v(2)};
    }
    data_.name = config.string("problem");
    data_.state_names = {"x", "y", "theta"};
    data_.control_names = {"omega"};
    data_.path_constraint_names = {"clear_a", "chance_a", "clear_b", "chance_b"};
    data_.m0 = statlin::vector_from_config(config, "m0", nx);
    data_.P0 = statlin::covariance_from_config(config, "P0", nx);
    data_.Q = statlin::diagonal_weight_from_config(config, "Q", nx);
    data_.Qf = statlin::diagonal_weight_from_config(config, "Qf", nx);
    const Eigen::VectorXd target = statlin::vector_from_config(config, "target", 2);
    data_.target = {{0, target(0)}, {1, target(1)}};
    data_.tf.free = true;
    data_.tf.value = statlin::positive_from_config(config, "tf_guess");
    data_.tf.min = 0.0;
    data_.tf.max = statlin::positive_from_config(config, "tf_max");
    const double omega_max = statlin::positive_from_config(config, "omega_max");
    data_.u_lower = Eigen::VectorXd::Constant(nu, -omega_max);
    data_.u_upper = Eigen::VectorXd::Constant(nu, omega_max);
    data_.u_guess = Eigen::VectorXd::Constant(nu, config.number("omega_guess"));
    if (!(std::abs(data_.u_guess(0)) <= omega_max))
      throw InputError("config key 'omega_guess' must lie in [-omega_max, omega_max]");
  }
  const statlin::ProblemData& data() const { return data_; }

  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    using std::cos;
    using std::sin;
    dx[0] = speed_ * cos(x[2]);
    dx[1] = speed_ * sin(x[2]);
    dx[2] = u[0];
  }
  // Row-major nx x nw_max: the noise enters the heading only.
  template <class T>
  void G(const T*, const T*, T* g) const {
    g[0] = T(0.0);
    g[1] = T(0.0);
    g[2] = T(sigma_);
  }
  // Minimum time: L = 1 integrates to tf (reported as solution.json's `fuel`).
  template <class T>
  T running_cost(const T*, const T*) const {
    return T(1.0);
  }
  template <class T>
  T regularization(const T* u) const {
    return 0.5 * control_weight_ * u[0] * u[0];
  }
  // c = (clear_a, chance_a, clear_b, chance_b) >= 0; P is row-major nx x nx.
  template <class T>
  void path_constraints(const T* m, const T* P, const T*, T* c) const {
    using std::sqrt;
    for (int i = 0; i < 2; ++i) {
      const Disc& o = discs_[i];
      const T dx = m[0] - o.x;
      const T dy = m[1] - o.y;
      const T d2 = dx * dx + dy * dy;
      const T clearance = sqrt(d2) - o.r;
      const T normal_variance = (dx * dx * P[0] + 2.0 * dx * dy * P[1] + dy * dy * P[nx + 1]) / d2;
      c[2 * i] = clearance;
      c[2 * i + 1] = clearance * clearance - (quantile_ * quantile_) * normal_variance;
    }
  }

  const std::array<Disc, 2>& discs() const { return discs_; }
  double chance_level() const { return p_; }
  double speed() const { return speed_; }
  double quantile() const { return quantile_; }

 private:
  statlin::ProblemData data_;
  std::array<Disc, 2> discs_;
  double speed_ = 1.0;
  double sigma_ = 0.0;
  double control_weight_ = 0.0;
  double p_ = 0.99;
  double quantile_ = 0.0;
};

}  // namespace dubins
