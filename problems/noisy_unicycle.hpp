#pragma once
// A unicycle driven to a point under noise on its position and heading:
//   dp = v (cos theta, sin theta) dt + sigma_p dW_1,2,   dtheta = omega dt + sigma_theta dW_3,
// min tr(Qf P(tf)) + int tr(Q P) + control_weight (v^2 + omega^2) / 2,
// with the mean position at the target at tf. The smallest nonlinear
// stochastic problem (SL is an approximation here); the example of
// docs/adding-a-problem.md.
#include <limits>

#include "config/config.hpp"
#include "model/config_matrices.hpp"
#include "model/problem_data.hpp"
#include "problems/registry.hpp"

namespace statlin {

struct NoisyUnicycle {
  static constexpr int nx = 3;      // (px, py, theta)
  static constexpr int nu = 2;      // (v, omega)
  static constexpr int nw_max = 3;  // one Brownian motion per state
  static constexpr bool stochastic = true;

  explicit NoisyUnicycle(const Config& config) {
    const Eigen::VectorXd sigma = vector_from_config(config, "sigma", nx);
    const double scale = positive_from_config(config, "sigma_scale", true);
    for (int i = 0; i < nx; ++i) sigma_[i] = scale * sigma(i);
    control_weight_ = positive_from_config(config, "control_weight");
    data_.name = config.string("problem");
    data_.state_names = {"px", "py", "theta"};
    data_.control_names = {"v", "omega"};
    data_.m0 = vector_from_config(config, "m0", nx);
    data_.P0 = covariance_from_config(config, "P0", nx);
    data_.Q = diagonal_weight_from_config(config, "Q", nx);
    data_.Qf = diagonal_weight_from_config(config, "Qf", nx);
    const Eigen::VectorXd target = vector_from_config(config, "target", 2);
    data_.target = {{0, target(0)}, {1, target(1)}};
    data_.tf.free = false;
    data_.tf.value = data_.tf.min = data_.tf.max = positive_from_config(config, "tf");
    const double inf = std::numeric_limits<double>::infinity();
    data_.u_lower = Eigen::VectorXd::Constant(nu, -inf);
    data_.u_upper = Eigen::VectorXd::Constant(nu, inf);
    data_.u_guess = Eigen::Vector2d(0.5, 0.0);
  }
  const ProblemData& data() const { return data_; }

  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    using std::cos;
    using std::sin;
    dx[0] = u[0] * cos(x[2]);
    dx[1] = u[0] * sin(x[2]);
    dx[2] = u[1];
  }
  // Row-major nx x nw_max: g[i * nw_max + w] is the effect of dW_w on state i.
  template <class T>
  void G(const T*, const T*, T* g) const {
    for (int i = 0; i < nx * nw_max; ++i) g[i] = T(0.0);
    for (int i = 0; i < nx; ++i) g[i * nw_max + i] = T(sigma_[i]);
  }
  static constexpr bool sde_lanes = true;
  // R(u); the library adds tr(Q P) and tr(Qf P(tf)).
  template <class T>
  T regularization(const T* u) const {
    return 0.5 * control_weight_ * (u[0] * u[0] + u[1] * u[1]);
  }

 private:
  ProblemData data_;
  double sigma_[nx] = {};
  double control_weight_ = 1.0;
};

STATLIN_REGISTER_PROBLEM(NoisyUnicycle, "noisy_unicycle",
                         "unicycle to a point with noisy position and heading (nonlinear SL)");

}  // namespace statlin
