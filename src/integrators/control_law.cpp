#include "integrators/control_law.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/errors.hpp"

namespace statlin {

void ControlLaw::validate() const {
  const int K = num_intervals();
  if (K < 1) throw InputError("control law: needs at least two knots");
  if (std::abs(knots.front()) > 1e-14 || std::abs(knots.back() - 1.0) > 1e-14)
    throw InputError("control law: normalised knots must run from 0 to 1");
  for (int k = 0; k < K; ++k)
    if (!(knots[k + 1] > knots[k]))
      throw InputError("control law: time grid is not increasing at knot " + std::to_string(k + 1));
  const int cols = interpolation == Interpolation::piecewise_constant ? K : K + 1;
  if (values.cols() != cols)
    throw InputError("control law: expected " + std::to_string(cols) + " value columns, got " +
                     std::to_string(values.cols()));
  if (!values.allFinite()) throw InputError("control law: values are not finite");
}

int interval_of(const std::vector<double>& knots, double s) {
  const auto it = std::upper_bound(knots.begin(), knots.end(), s);
  const int k = static_cast<int>(it - knots.begin()) - 1;
  return std::clamp(k, 0, static_cast<int>(knots.size()) - 2);
}

int ControlLaw::interval_of(double s) const {
  return statlin::interval_of(knots, s);
}

void ControlLaw::weights(double s, int k, double& w_k, double& w_next) const {
  if (interpolation == Interpolation::piecewise_constant) {
    w_k = 1.0;
    w_next = 0.0;
    return;
  }
  const double theta = (s - knots[k]) / (knots[k + 1] - knots[k]);
  w_k = 1.0 - theta;
  w_next = theta;
}

void ControlLaw::evaluate(double s, int k, const double* params, double* u) const {
  const int n = nu();
  double wk, wn;
  weights(s, k, wk, wn);
  const double* a = params + k * n;
  if (interpolation == Interpolation::piecewise_constant) {
    for (int i = 0; i < n; ++i) u[i] = a[i];
  } else {
    const double* b = a + n;
    for (int i = 0; i < n; ++i) u[i] = wk * a[i] + wn * b[i];
  }
}

ControlLaw ControlLaw::constant(const Eigen::VectorXd& u) {
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_constant;
  law.knots = {0.0, 1.0};
  law.values = u;
  return law;
}

}  // namespace statlin
