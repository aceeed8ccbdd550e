#pragma once
// A deterministic OCP with a closed-form solution, for testing solvers:
//   x1' = x2, x2' = u, x(0) = x0, x(tf) = xf,  min int (c + u^2/2) dt.
// For fixed tf the optimal control is affine, u = alpha + beta t, and in the
// maximum form of the paper's convention (H = lambda.F - l) the costate is
// lambda1 = -beta, lambda2 = u. With c > 0 and tf free, from x0 = (0, 0) to
// xf = (1, 0) the cost is c tf + 6/tf^3, minimal at tf = (18/c)^(1/4).
#include <Eigen/Dense>

#include "config/config.hpp"
#include "model/problem_data.hpp"

namespace statlin {

struct DoubleIntegrator {
  static constexpr int nx = 2;
  static constexpr int nu = 1;
  static constexpr int nw_max = 1;
  static constexpr int nc = 0;
  static constexpr bool stochastic = false;

  explicit DoubleIntegrator(const Config& config);
  const ProblemData& data() const { return data_; }

  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    dx[0] = x[1];
    dx[1] = u[0];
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
  void sde_drift(const double* x, const double* u, double* dx) const { f(x, u, dx); }
  double control_norm(const double*, const double* u) const { return std::abs(u[0]); }

  // The closed-form solution for a fixed tf.
  struct Solution {
    double alpha, beta;  // u(t) = alpha + beta t
    Eigen::Vector2d state(double t) const;
    Eigen::Vector2d costate(double t) const { return {-beta, alpha + beta * t}; }
    double control(double t) const { return alpha + beta * t; }
    Eigen::Vector2d x0;
  };
  Solution analytic_solution(double tf) const;

 private:
  ProblemData data_;
  double time_weight_ = 0.0;
};

}  // namespace statlin
