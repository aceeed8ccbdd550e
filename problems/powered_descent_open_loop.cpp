#include "problems/powered_descent_open_loop.hpp"

#include "model/config_matrices.hpp"

namespace statlin {

PoweredDescentOpenLoop::PoweredDescentOpenLoop(const Config& config) {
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

}  // namespace statlin
