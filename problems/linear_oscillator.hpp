#pragma once
// A damped oscillator with additive noise, dx = (A x + B u) dt + G dW:
// the statistical linearization is exact here (the mean and covariance of a
// linear SDE with Gaussian initial state obey exactly m' = A m + B u,
// P' = A P + P A^T + G G^T), which makes it the test of record for the moment
// system and for Monte Carlo.
#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <limits>

#include "config/config.hpp"
#include "model/config_matrices.hpp"
#include "model/problem_data.hpp"
#include "problems/registry.hpp"

namespace statlin {

struct LinearOscillator {
  static constexpr int nx = 2;
  static constexpr int nu = 1;
  static constexpr int nw_max = 2;
  static constexpr int nc = 0;
  static constexpr bool stochastic = true;

  explicit LinearOscillator(const Config& config) {
    data_.name = config.string("problem");
    omega_ = positive_from_config(config, "omega");
    zeta_ = positive_from_config(config, "zeta", true);
    control_weight_ = positive_from_config(config, "control_weight");
    const Eigen::VectorXd sigma = vector_from_config(config, "sigma", 2);
    const double scale = positive_from_config(config, "sigma_scale", true);
    sigma_ = {scale * sigma(0), scale * sigma(1)};
    data_.state_names = {"x", "v"};
    data_.control_names = {"force"};
    data_.m0 = vector_from_config(config, "m0", nx);
    data_.P0 = covariance_from_config(config, "P0", nx);
    const double q_scale = positive_from_config(config, "Q_scale", true);
    data_.Q = diagonal_weight_from_config(config, "Q", nx, q_scale);
    data_.Qf = diagonal_weight_from_config(config, "Qf", nx, q_scale);
    data_.target = {{0, 0.0}, {1, 0.0}};
    data_.tf.free = false;
    data_.tf.value = positive_from_config(config, "tf");
    data_.tf.min = data_.tf.max = data_.tf.value;
    const double inf = std::numeric_limits<double>::infinity();
    data_.u_lower = Eigen::VectorXd::Constant(nu, -inf);
    data_.u_upper = Eigen::VectorXd::Constant(nu, inf);
    data_.u_guess = Eigen::VectorXd::Zero(nu);
  }
  const ProblemData& data() const { return data_; }

  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    dx[0] = x[1];
    dx[1] = -omega_ * omega_ * x[0] - 2.0 * zeta_ * omega_ * x[1] + u[0];
  }
  template <class T>
  void G(const T*, const T*, T* g) const {
    g[0] = T(sigma_[0]);
    g[1] = T(0.0);
    g[2] = T(0.0);
    g[3] = T(sigma_[1]);
  }
  template <class T>
  T running_cost(const T*, const T*) const {
    return T(0.0);
  }
  template <class T>
  T regularization(const T* u) const {
    return 0.5 * control_weight_ * u[0] * u[0];
  }
  template <class T>
  T terminal_cost(const T*) const {
    return T(0.0);
  }
  template <class T>
  void path_constraints(const T*, const T*, const T*, T*) const {}
  template <class T>
  void sde_drift(const T* x, const T* u, T* dx) const {
    f(x, u, dx);
  }
  static constexpr bool sde_lanes = true;
  double control_norm(const double*, const double* u) const { return std::abs(u[0]); }

  // The matrices of the linear SDE, for closed-form checks.
  Eigen::Matrix2d A() const {
    Eigen::Matrix2d A;
    A << 0.0, 1.0, -omega_ * omega_, -2.0 * zeta_ * omega_;
    return A;
  }
  Eigen::Vector2d B() const { return {0.0, 1.0}; }
  Eigen::Matrix2d GGt() const {
    return Eigen::Vector2d(sigma_[0] * sigma_[0], sigma_[1] * sigma_[1]).asDiagonal();
  }

 private:
  ProblemData data_;
  double omega_ = 1.0, zeta_ = 0.1, control_weight_ = 1.0;
  std::array<double, 2> sigma_{};
};

STATLIN_REGISTER_PROBLEM(LinearOscillator, "linear_oscillator",
                         "damped oscillator with additive noise (SL is exact)");

}  // namespace statlin
