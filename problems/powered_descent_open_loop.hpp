#pragma once
// Paper Problem 5: the thrust u in R^2 is the control, umin <= |u| <= umax,
// cost -mu(tf) + tr(Qf P(tf)) + int tr(Q P).
#include <cmath>

#include "problems/powered_descent.hpp"

namespace statlin {

struct PoweredDescentOpenLoop {
  static constexpr int nx = powered_descent::nx;
  static constexpr int nu = 2;
  static constexpr int nw_max = powered_descent::nw_max;
  static constexpr int nc = 2;
  static constexpr bool stochastic = true;

  explicit PoweredDescentOpenLoop(const Config& config);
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
  void sde_drift(const double* x, const double* u, double* dx) const { f(x, u, dx); }
  double control_norm(const double*, const double* u) const { return std::hypot(u[0], u[1]); }

  const powered_descent::Parameters& parameters() const { return p_; }
  double eps_b() const { return eps_b_; }

 private:
  powered_descent::Parameters p_;
  ProblemData data_;
  double eps_b_ = 1.0;  // log-barrier weight of the indirect method (issue: indirect shooting)
};

}  // namespace statlin
