#include "problems/double_integrator.hpp"

#include <limits>

#include "core/errors.hpp"
#include "model/config_matrices.hpp"

namespace statlin {

DoubleIntegrator::DoubleIntegrator(const Config& config) {
  data_.name = config.string("problem");
  time_weight_ = positive_from_config(config, "time_weight", true);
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
  data_.nw = 0;
}

Eigen::Vector2d DoubleIntegrator::Solution::state(double t) const {
  return {x0(0) + x0(1) * t + alpha * t * t / 2 + beta * t * t * t / 6,
          x0(1) + alpha * t + beta * t * t / 2};
}

DoubleIntegrator::Solution DoubleIntegrator::analytic_solution(double tf) const {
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

}  // namespace statlin
