#pragma once
// Paper Problem 5: the thrust u in R^2 is the control, umin <= |u| <= umax,
// cost -mu(tf) + tr(Qf P(tf)) + int tr(Q P).
#include <cmath>

#include "model/config_matrices.hpp"
#include "problems/powered_descent.hpp"
#include "problems/registry.hpp"

namespace statlin {

struct PoweredDescentOpenLoop {
  static constexpr int nx = powered_descent::nx;
  static constexpr int nu = 2;
  static constexpr int nw_max = powered_descent::nw_max;
  static constexpr int nc = 2;
  static constexpr bool stochastic = true;

  explicit PoweredDescentOpenLoop(const Config& config) {
    data_.name = config.string("problem");
    p_ = powered_descent::read_parameters(config, data_);
    eps_b_ = positive_from_config(config, "eps_b");
    data_.control_names = {"y", "z"};
    data_.control_prefix = "u_";
    data_.path_constraint_names = {"thrust_min", "thrust_max"};
    data_.u_lower = Eigen::VectorXd::Constant(nu, -p_.umax);
    data_.u_upper = Eigen::VectorXd::Constant(nu, p_.umax);
    // A reading of the paper's Problem 5 (issue: direct methods): thrust never
    // pointing down, which turns the minimum-time landing into a Min-Max thrust.
    if (config.boolean("thrust_up_only")) data_.u_lower(1) = 0.0;
    data_.control_maximisation.kind = ControlMaximisation::Kind::norm_bounded;
    data_.control_maximisation.norm_min = p_.umin;
    data_.control_maximisation.norm_max = p_.umax;
    data_.control_maximisation.eps_b = eps_b_;
    data_.u_guess.resize(nu);
    data_.u_guess << 0.0, 0.5 * (p_.umin + p_.umax);
  }
  const ProblemData& data() const { return data_; }

  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    using std::sqrt;
    powered_descent::dynamics(p_, x, u[0], u[1], sqrt(u[0] * u[0] + u[1] * u[1]), dx);
  }
  template <class T>
  void G(const T* x, const T*, T* g) const {
    powered_descent::dispersion(p_, x, g);
  }
  template <class T>
  T running_cost(const T*, const T*) const {
    return T(0.0);
  }
  template <class T>
  T regularization(const T*) const {
    return T(0.0);
  }
  template <class T>
  T terminal_cost(const T* x) const {
    return powered_descent::terminal_cost(x);
  }
  // umin^2 <= |u|^2 <= umax^2, squared so that the constraint is smooth at u = 0.
  template <class T>
  void path_constraints(const T*, const T*, const T* u, T* c) const {
    const T n2 = u[0] * u[0] + u[1] * u[1];
    c[0] = n2 - p_.umin * p_.umin;
    c[1] = p_.umax * p_.umax - n2;
  }
  template <class T>
  void sde_drift(const T* x, const T* u, T* dx) const {
    f(x, u, dx);
  }
  static constexpr bool sde_lanes = true;
  double control_norm(const double*, const double* u) const { return std::hypot(u[0], u[1]); }

  const powered_descent::Parameters& parameters() const { return p_; }
  double eps_b() const { return eps_b_; }

 private:
  powered_descent::Parameters p_;
  ProblemData data_;
  double eps_b_ = 1.0;  // log-barrier weight of the indirect method (issue: indirect shooting)
};

STATLIN_REGISTER_PROBLEM(PoweredDescentOpenLoop, "powered_descent_open_loop",
                         "paper Problem 5: open-loop thrust, umin <= |u| <= umax");

}  // namespace statlin
