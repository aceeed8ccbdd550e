#pragma once
// An open-loop control (or feedback-parameter) law on normalised time
// s = t / tf in [0, 1]: piecewise constant on the intervals of a grid, or
// piecewise linear between its knots. Its values are the parameters that
// sensitivities are taken with respect to.
#include <Eigen/Dense>
#include <vector>

namespace statlin {

enum class Interpolation { piecewise_constant, piecewise_linear };

// The interval k of increasing knots with s_k <= s < s_{k+1}, clamped to
// [0, size - 2] (so the last interval includes s = 1).
int interval_of(const std::vector<double>& knots, double s);

struct ControlLaw {
  Interpolation interpolation = Interpolation::piecewise_linear;
  std::vector<double> knots;  // 0 = s_0 < s_1 < ... < s_K = 1
  // nu x K (piecewise constant: one column per interval) or nu x (K+1) (linear: one per knot).
  Eigen::MatrixXd values;

  int nu() const { return static_cast<int>(values.rows()); }
  int num_intervals() const { return static_cast<int>(knots.size()) - 1; }
  int num_parameters() const { return static_cast<int>(values.size()); }

  // Throws InputError unless the knots increase strictly from 0 to 1 and the shapes agree.
  void validate() const;

  // The interval k with s_k <= s < s_{k+1} (the last one includes s = 1).
  int interval_of(double s) const;

  // u(s) on interval k, reading the values from `params` (column-major, like `values`):
  // the integrators pass their own copy so that CVODES' difference quotients can perturb it.
  void evaluate(double s, int k, const double* params, double* u) const;

  // The interpolation weights of the value columns k and k+1 at s on interval k
  // (piecewise constant: only column k, weight 1).
  void weights(double s, int k, double& w_k, double& w_next) const;

  // A constant law.
  static ControlLaw constant(const Eigen::VectorXd& u);
};

}  // namespace statlin
