#include "model/config_matrices.hpp"

#include <cmath>

#include "core/errors.hpp"

namespace statlin {

Eigen::MatrixXd covariance_from_config(const Config& config, const std::string& key, int n) {
  const std::vector<double> v = config.vector(key);
  Eigen::MatrixXd P(n, n);
  if (static_cast<int>(v.size()) == n) {
    P.setZero();
    for (int i = 0; i < n; ++i) P(i, i) = v[i];
  } else if (static_cast<int>(v.size()) == n * n) {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) P(i, j) = v[i * n + j];
  } else {
    throw InputError("config key '" + key + "' must have " + std::to_string(n) +
                     " entries (diagonal) or " + std::to_string(n * n) +
                     " (row-major matrix), got " + std::to_string(v.size()));
  }
  if (!P.allFinite()) throw InputError("config key '" + key + "' is not finite");
  const double scale = std::max(1.0, P.cwiseAbs().maxCoeff());
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    throw InputError("config key '" + key + "' must be a symmetric matrix");
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(P);
  if (eig.eigenvalues().minCoeff() < -1e-12 * scale)
    throw InputError("config key '" + key +
                     "' must be positive semi-definite (smallest eigenvalue " +
                     std::to_string(eig.eigenvalues().minCoeff()) + ")");
  return P;
}

Eigen::MatrixXd diagonal_weight_from_config(const Config& config, const std::string& key, int n,
                                            double scale) {
  const std::vector<double> v = config.vector(key, n);
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    if (!(v[i] >= 0.0) || !std::isfinite(v[i]))
      throw InputError("config key '" + key + "' must have non-negative entries");
    W(i, i) = scale * v[i];
  }
  return W;
}

Eigen::VectorXd vector_from_config(const Config& config, const std::string& key, int n) {
  const std::vector<double> v = config.vector(key, n);
  Eigen::VectorXd out(n);
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) throw InputError("config key '" + key + "' is not finite");
    out(i) = v[i];
  }
  return out;
}

double positive_from_config(const Config& config, const std::string& key, bool allow_zero) {
  const double x = config.number(key);
  if (!std::isfinite(x) || x < 0.0 || (!allow_zero && x == 0.0))
    throw InputError("config key '" + key + "' must be " +
                     (allow_zero ? "non-negative" : "positive"));
  return x;
}

}  // namespace statlin
