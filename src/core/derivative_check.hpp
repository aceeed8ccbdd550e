#pragma once
// Central finite differences against an analytic (AD) Jacobian — the check
// every derivative test uses (after Ceres' gradient_checker). The step for
// x_j is h_j = step * max(1, |x_j|); the error of entry (i, j) is
// |J_ij - FD_ij| / max(1, |FD_ij|, |J_ij|) (callers scale their variables), and
// the report names the worst entry.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>
#include <string>

namespace statlin {

struct DerivativeCheck {
  double max_error = 0.0;
  int worst_row = -1, worst_col = -1;
  double analytic = 0.0, numeric = 0.0;
  std::string report() const {
    std::ostringstream s;
    s << "max error " << max_error << " at (" << worst_row << ", " << worst_col << "): analytic "
      << analytic << ", finite difference " << numeric;
    return s.str();
  }
};

// f maps R^n -> R^m; J is m x n.
inline Eigen::MatrixXd central_difference(
    const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x,
    double step = 1e-6) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (int j = 0; j < x.size(); ++j) {
    const double h = step * std::max(1.0, std::abs(x(j)));
    Eigen::VectorXd xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    J.col(j) = (f(xp) - f(xm)) / (2 * h);
  }
  return J;
}

inline DerivativeCheck compare_jacobians(const Eigen::MatrixXd& analytic,
                                         const Eigen::MatrixXd& numeric) {
  DerivativeCheck c;
  for (int i = 0; i < analytic.rows(); ++i)
    for (int j = 0; j < analytic.cols(); ++j) {
      const double a = analytic(i, j), n = numeric(i, j);
      const double e = std::abs(a - n) / std::max({1.0, std::abs(a), std::abs(n)});
      if (!(e <= c.max_error)) {  // also catches NaN
        c.max_error = std::isnan(e) ? INFINITY : e;
        c.worst_row = i;
        c.worst_col = j;
        c.analytic = a;
        c.numeric = n;
      }
    }
  return c;
}

inline DerivativeCheck check_jacobian(
    const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x,
    const Eigen::MatrixXd& analytic, double step = 1e-6) {
  return compare_jacobians(analytic, central_difference(f, x, step));
}

// For functions whose variables have very different natural scales (a gain
// multiplying a position of 4e3 m next to a thrust level of order 1), no single
// relative step suits every column: each column is differenced with steps
// 1e-3 ... 1e-9 (times max(1, |x_j|)) and the one closest to the analytic
// column is kept. A wrong derivative disagrees at every step, so the check
// stays decisive without a step-size lottery.
inline DerivativeCheck check_jacobian_best_step(
    const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x,
    const Eigen::MatrixXd& analytic) {
  Eigen::MatrixXd best = Eigen::MatrixXd::Constant(analytic.rows(), analytic.cols(), NAN);
  for (int j = 0; j < x.size(); ++j) {
    double best_error = INFINITY;
    for (double step = 1e-3; step >= 1e-9; step /= 10) {
      const double h = step * std::max(1.0, std::abs(x(j)));
      Eigen::VectorXd xp = x, xm = x;
      xp(j) += h;
      xm(j) -= h;
      const Eigen::VectorXd col = (f(xp) - f(xm)) / (2 * h);
      const double e = compare_jacobians(analytic.col(j), col).max_error;
      if (e < best_error) {
        best_error = e;
        best.col(j) = col;
      }
    }
  }
  return compare_jacobians(analytic, best);
}

}  // namespace statlin
