#include "problems/linear_oscillator.hpp"

#include <limits>

#include "model/config_matrices.hpp"

namespace statlin {

LinearOscillator::LinearOscillator(const Config& config) {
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
  data_.nw = 2;
}

Eigen::Matrix2d LinearOscillator::A() const {
  Eigen::Matrix2d A;
  A << 0.0, 1.0, -omega_ * omega_, -2.0 * zeta_ * omega_;
  return A;
}

Eigen::Matrix2d LinearOscillator::GGt() const {
  return Eigen::Vector2d(sigma_[0] * sigma_[0], sigma_[1] * sigma_[1]).asDiagonal();
}

}  // namespace statlin
