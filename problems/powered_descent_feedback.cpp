#include "powered_descent_feedback.hpp"

#include <limits>

#include "core/errors.hpp"
#include "core/normal_quantile.hpp"
#include "model/config_matrices.hpp"

namespace statlin {

template <Saturation saturation>
PoweredDescentFeedback<saturation>::PoweredDescentFeedback(const Config& config) {
  data_.name = config.string("problem");
  p_ = powered_descent::read_parameters(config, data_);
  gain_penalty_ = positive_from_config(config, "gain_penalty", true);
  if constexpr (saturation == Saturation::smooth) {
    eps_ = positive_from_config(config, "eps");
  } else {
    p_level_ = config.number("p");
    if (!(p_level_ > 0.0 && p_level_ < 1.0)) throw InputError("config key 'p' must lie in (0, 1)");
    quantile_ = normal_quantile(p_level_);
    barrier_ = positive_from_config(config, "barrier", true);
    data_.path_constraint_names = {"chance_max", "chance_min"};
  }
  data_.control_names = {"rho",   "theta", "Kn_y", "Kn_z",  "Kn_vy",
                         "Kn_vz", "Kd_y",  "Kd_z", "Kd_vy", "Kd_vz"};
  data_.control_prefix = "nu_";
  const double inf = std::numeric_limits<double>::infinity();
  data_.u_lower = Eigen::VectorXd::Constant(nu, -inf);
  data_.u_upper = Eigen::VectorXd::Constant(nu, inf);
  data_.u_guess = Eigen::VectorXd::Zero(nu);
  data_.u_guess(0) = 0.5 * (p_.umin + p_.umax);
  data_.u_guess(1) = M_PI / 2;  // thrust pointing up
}

template struct PoweredDescentFeedback<Saturation::smooth>;
template struct PoweredDescentFeedback<Saturation::none>;

}  // namespace statlin
