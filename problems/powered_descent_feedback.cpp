#include "problems/powered_descent_feedback.hpp"

#include <algorithm>
#include <cmath>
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
  const std::string form = config.string("feedback_form");
  if (form != "deviation" && form != "absolute")
    throw InputError("config key 'feedback_form' must be \"deviation\" or \"absolute\", got \"" +
                     form + "\"");
  deviation_ = form == "deviation";
  if constexpr (saturation == Saturation::smooth) {
    eps_ = positive_from_config(config, "eps");
  } else {
    p_level_ = config.number("p");
    if (!(p_level_ > 0.0 && p_level_ < 1.0)) throw InputError("config key 'p' must lie in (0, 1)");
    // Below 1/2 the margin k sqrt(v) is negative and the squared form of the
    // constraint would no longer be equivalent to it.
    if (p_level_ < 0.5)
      throw InputError("config key 'p' must be at least 0.5 (p < 0.5 allows a negative margin)");
    quantile_ = normal_quantile(p_level_);
    barrier_ = positive_from_config(config, "barrier", true);
    // The indirect method's interior penalty on the chance constraints (docs/methods.md).
    data_.control_maximisation.barrier = barrier_;
    data_.path_constraint_names = {"mean_below_max", "mean_above_min", "chance_max", "chance_min"};
  }
  data_.control_names = {"rho",   "theta", "Kn_y", "Kn_z",  "Kn_vy",
                         "Kn_vz", "Kd_y",  "Kd_z", "Kd_vy", "Kd_vz"};
  data_.control_prefix = "nu_";
  const double inf = std::numeric_limits<double>::infinity();
  data_.u_lower = Eigen::VectorXd::Constant(nu, -inf);
  data_.u_upper = Eigen::VectorXd::Constant(nu, inf);
  if constexpr (saturation == Saturation::smooth) {
    // Beyond a margin outside [umin, umax] the smooth saturation is flat (slope
    // ~ eps^2 / margin^2), so a mean command there carries no information and
    // no gradient: IPOPT drifted into s ~ 1e3 and the norm gains froze at 0.
    const double margin = positive_from_config(config, "command_margin", true);
    if (deviation_) data_.u_lower(0) = p_.umin - margin, data_.u_upper(0) = p_.umax + margin;
  }
  const double gain_max = config.number("gain_max");
  if (!(gain_max >= 0.0)) throw InputError("config key 'gain_max' must be non-negative (or inf)");
  for (int i = 2; i < nu; ++i) data_.u_lower(i) = -gain_max, data_.u_upper(i) = gain_max;
  // H~ can have several local maxima in the thrust angle (two on parts of
  // Problem 7's horizon, README): the indirect method's maximisation also
  // ascends from the warm start's angle turned by 2 pi k / (n + 1), k = 1..n,
  // each taken in (-pi, pi], the smaller turns first (n = 3: +-pi/2, pi).
  const long restarts = config.integer("angle_restarts");
  if (restarts < 0 || restarts > 64)
    throw InputError("config key 'angle_restarts' must be in 0..64, got " +
                     std::to_string(restarts));
  std::vector<double> turns;
  for (long k = 1; k <= restarts; ++k)
    turns.push_back(std::remainder(2 * M_PI * k / (restarts + 1), 2 * M_PI));
  std::stable_sort(turns.begin(), turns.end(), [](double a, double b) {
    return std::abs(a) < std::abs(b) - 1e-12 ||
           (std::abs(std::abs(a) - std::abs(b)) <= 1e-12 && a > b);
  });
  for (const double turn : turns) {
    Eigen::VectorXd offset = Eigen::VectorXd::Zero(nu);
    offset(1) = turn;
    data_.control_maximisation.restart_offsets.push_back(offset);
  }
  data_.u_guess = Eigen::VectorXd::Zero(nu);
  data_.u_guess(0) = 0.5 * (p_.umin + p_.umax);
  data_.u_guess(1) = M_PI / 2;  // thrust pointing up
  // And from the mid command without gains at the warm start's angle: on
  // Problem 7's direct solution the command sits at the top of its box at
  // every node, while a maximum with the command inside it (about 0.78, gains
  // ~1e-3) is higher by 2e2 to 9e2 and is not reached by turning the angle.
  Eigen::VectorXd mid = Eigen::VectorXd::Zero(nu);
  mid(0) = data_.u_guess(0);
  mid(1) = std::nan("");
  data_.control_maximisation.restart_points.push_back(mid);
  // From the constant guess with free gains IPOPT wandered (tf -> 1 s, restoration
  // failures); with the gains first held at 0 the plan converges like Problem 5.
  for (int i = 2; i < nu; ++i) data_.warm_start_frozen_controls.push_back(i);
}

template struct PoweredDescentFeedback<Saturation::smooth>;
template struct PoweredDescentFeedback<Saturation::none>;

}  // namespace statlin
