#pragma once
// A deterministic OCP with a closed-form solution, for testing solvers:
//   x1' = x2, x2' = u, x(0) = x0, x(tf) = xf,  min int (c + u^2/2) dt.
// For fixed tf the optimal control is affine, u = alpha + beta t, and in the
// maximum form of the paper's convention (H = lambda.F - l) the costate is
// lambda1 = -beta, lambda2 = u. With c > 0 and tf free, from x0 = (0, 0) to
// xf = (1, 0) the cost is c tf + 6/tf^3, minimal at tf = (18/c)^(1/4).
#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <type_traits>

#include "ad/hessian_jet.hpp"
#include "ad/jet.hpp"
#include "config/config.hpp"
#include "core/errors.hpp"
#include "core/lanes.hpp"
#include "model/config_matrices.hpp"
#include "model/problem_data.hpp"
#include "problems/registry.hpp"

namespace statlin {

struct DoubleIntegrator {
  static constexpr int nx = 2;
  static constexpr int nu = 1;
  static constexpr int nw_max = 1;
  static constexpr int nc = 0;
  static constexpr bool stochastic = false;

  explicit DoubleIntegrator(const Config& config) {
    data_.name = config.string("problem");
    time_weight_ = positive_from_config(config, "time_weight", true);
    fault_nan_beyond_ = config.number("fault_nan_beyond");
    data_.state_names = {"x", "v"};
    data_.control_names = {"a"};
    data_.m0 = vector_from_config(config, "x0", nx);
    data_.P0 = Eigen::MatrixXd::Zero(nx, nx);
    data_.Q = data_.Qf = Eigen::MatrixXd::Zero(nx, nx);
    const Eigen::VectorXd xf = vector_from_config(config, "xf", nx);
    data_.target = {{0, xf(0)}, {1, xf(1)}};
    data_.tf.free = config.boolean("tf_free");
    data_.tf.value = positive_from_config(config, "tf");
    data_.tf.min = positive_from_config(config, "tf_min", true);
    data_.tf.max = positive_from_config(config, "tf_max");
    if (data_.tf.free && time_weight_ <= 0.0)
      throw InputError("config key 'time_weight' must be positive when tf_free = true");
    const double inf = std::numeric_limits<double>::infinity();
    data_.u_lower = Eigen::VectorXd::Constant(nu, -inf);
    data_.u_upper = Eigen::VectorXd::Constant(nu, inf);
    data_.u_guess = Eigen::VectorXd::Zero(nu);
  }
  const ProblemData& data() const { return data_; }

  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    dx[0] = x[1];
    dx[1] = u[0];
    if (fault_nan_beyond_ > 0) dx[1] = nan_beyond(x[0], dx[1]);
  }
  // Fault injection for the tests of non-finite values (tests/cli/check_faults.py):
  // v' is NaN where x > fault_nan_beyond, lane by lane for the Monte Carlo's packs.
  template <class T>
  T nan_beyond(const T& x, const T& v) const {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if constexpr (std::is_same_v<T, lanes::Pack>) {
      T out = v;
      for (int l = 0; l < lanes::kWidth; ++l)
        if (x[l] > fault_nan_beyond_) out.set(l, nan);
      return out;
    } else {
      return ad::value_of(x) > fault_nan_beyond_ ? T(nan) : v;
    }
  }
  template <class T>
  void G(const T*, const T*, T* g) const {
    g[0] = g[1] = T(0.0);
  }
  template <class T>
  T running_cost(const T*, const T* u) const {
    return time_weight_ + 0.5 * u[0] * u[0];
  }
  template <class T>
  T regularization(const T*) const {
    return T(0.0);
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

  // The closed-form solution for a fixed tf.
  struct Solution {
    double alpha, beta;  // u(t) = alpha + beta t
    Eigen::Vector2d state(double t) const {
      return {x0(0) + x0(1) * t + alpha * t * t / 2 + beta * t * t * t / 6,
              x0(1) + alpha * t + beta * t * t / 2};
    }
    Eigen::Vector2d costate(double t) const { return {-beta, alpha + beta * t}; }
    double control(double t) const { return alpha + beta * t; }
    Eigen::Vector2d x0;
  };
  Solution analytic_solution(double tf) const {
    // x2(tf) - x2(0) = alpha tf + beta tf^2/2,
    // x1(tf) - x1(0) - x2(0) tf = alpha tf^2/2 + beta tf^3/6.
    Eigen::Matrix2d M;
    M << tf, tf * tf / 2, tf * tf / 2, tf * tf * tf / 6;
    const Eigen::Vector2d x0 = data_.m0;
    const Eigen::Vector2d rhs(data_.target[1].value - x0(1),
                              data_.target[0].value - x0(0) - x0(1) * tf);
    const Eigen::Vector2d ab = M.partialPivLu().solve(rhs);
    return Solution{ab(0), ab(1), x0};
  }

 private:
  ProblemData data_;
  double time_weight_ = 0.0;
  double fault_nan_beyond_ = 0.0;  // > 0: v' is NaN where x exceeds it
};

STATLIN_REGISTER_PROBLEM(DoubleIntegrator, "double_integrator",
                         "deterministic OCP x'' = u with a closed-form solution");

}  // namespace statlin
