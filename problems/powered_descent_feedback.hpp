#pragma once
// Paper Problems 7 and 8: the control is nu = (rho, theta, Kn, Kd) in R^10 of
// the partial feedback on xbar = (y, z, vy, vz) (eq. uFB)
//   u_FB = (rho + Kn.xbar) (cos(theta + Kd.xbar), sin(theta + Kd.xbar)),
// with cost -mu(tf) + tr(Qf P(tf)) + int tr(Q P) + gain_penalty (2|Kn|^2 + |Kd|^2) (eq. costCL).
//
//   Saturation::smooth  (Problem 7): the thrust norm goes through the smooth
//                       saturation with parameter eps (eq. sat2 with sqrt(s^2+eps^2)).
//   Saturation::none    (Problem 8): no saturation in the model; the actuator
//                       limits are chance constraints at level p on (m, P).
// In both, the true SDE applies the exact saturation (the paper's remark after
// Problem 8), so `sde_drift` clamps the norm to [umin, umax].
//
// Two parametrisations of the same law (config key `feedback_form`):
//   absolute   nu = (rho, theta, Kn, Kd) as printed;
//   deviation  nu = (s, a, Kn, Kd) with s = rho + Kn.mbar, a = theta + Kd.mbar the
//              commands at the mean, u_FB(x) = (s + Kn.(xbar - mbar)) (cos, sin)(a + Kd.(xbar -
//              mbar)).
// The solver works in the deviation form (the default): in the absolute form rho
// nearly cancels Kn.mbar (mbar_z = 4000 m, so a gain step of 1e-3 /m moves the
// thrust by 4 T), which left IPOPT with a badly conditioned Newton system. Files
// always carry the absolute form (docs/file-formats.md): `export_control` / `import_control`
// convert at the mean, and `sde_drift`, `control_norm` take the absolute form.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "core/normal_quantile.hpp"
#include "diagnostics/accessibility.hpp"
#include "model/config_matrices.hpp"
#include "problems/powered_descent.hpp"
#include "problems/registry.hpp"
#include "problems/smooth_saturation.hpp"

namespace statlin {

enum class Saturation { none, smooth };

template <Saturation saturation>
struct PoweredDescentFeedback {
  static constexpr int nx = powered_descent::nx;
  static constexpr int nu = 10;
  static constexpr int nw_max = powered_descent::nw_max;
  // Problem 8, per bound: the mean command inside the bound, and the squared
  // margin (umax - s)^2 >= k^2 Kn Pbar Kn^T. Squared because sqrt(Kn Pbar Kn^T)
  // has no derivative at Kn = 0, where every solve starts.
  static constexpr int nc = saturation == Saturation::none ? 4 : 0;
  static constexpr bool stochastic = true;

  explicit PoweredDescentFeedback(const Config& config) {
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
      if (!(p_level_ > 0.0 && p_level_ < 1.0))
        throw InputError("config key 'p' must lie in (0, 1)");
      // Below 1/2 the margin k sqrt(v) is negative and the squared form of the
      // constraint would no longer be equivalent to it.
      if (p_level_ < 0.5)
        throw InputError("config key 'p' must be at least 0.5 (p < 0.5 allows a negative margin)");
      quantile_ = normal_quantile(p_level_);
      barrier_ = positive_from_config(config, "barrier", true);
      // The indirect method's interior penalty on the chance constraints (docs/methods.md).
      data_.control_maximisation.barrier = barrier_;
      data_.path_constraint_names = {"mean_below_max", "mean_above_min", "chance_max",
                                     "chance_min"};
    }
    data_.control_names = {"rho",   "theta", "Kn_y", "Kn_z",  "Kn_vy",
                           "Kn_vz", "Kd_y",  "Kd_z", "Kd_vy", "Kd_vz"};
    data_.control_prefix = "nu_";
    if (deviation_) {
      // What the solver holds between samples: the commands at the mean and the
      // gains. Held, rho and theta are not (theta = a - Kd.mbar moves by
      // hundreds of radians with the mean), so files say it in this form too.
      const std::string norm = saturation == Saturation::smooth ? "sat_eps(s + Kn.(xbar - mbar))"
                                                                : "(s + Kn.(xbar - mbar))";
      data_.solver_control_form = ControlForm{
          "deviation",
          {"s", "a", "Kn_y", "Kn_z", "Kn_vy", "Kn_vz", "Kd_y", "Kd_z", "Kd_vy", "Kd_vz"},
          "u(t, x) = " + norm +
              " (cos, sin)(a + Kd.(xbar - mbar)), xbar = (y, z, vy, vz), mbar = mbar(t) the "
              "mean of the same flight (the SL's own state); rho = s - Kn.mbar, theta = a - "
              "Kd.mbar"};
    }
    data_.control_periods = Eigen::VectorXd::Zero(nu);
    data_.control_periods(1) = 2 * M_PI;  // theta or a: the thrust's direction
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
  const ProblemData& data() const { return data_; }

  // rho + Kn.xbar, the thrust norm before saturation.
  template <class T>
  static T norm_command(const T* x, const T* nu) {
    return nu[0] + nu[2] * x[0] + nu[3] * x[1] + nu[4] * x[2] + nu[5] * x[3];
  }
  template <class T>
  static T angle_command(const T* x, const T* nu) {
    return nu[1] + nu[6] * x[0] + nu[7] * x[1] + nu[8] * x[2] + nu[9] * x[3];
  }
  template <class T>
  T thrust_norm(const T* x, const T* nu) const {
    const T s = norm_command(x, nu);
    if constexpr (saturation == Saturation::smooth)
      return smooth_saturation(s, p_.umin, p_.umax, eps_);
    else
      return s;
  }

  template <class T>
  void f(const T* x, const T* nu, T* dx) const {
    using std::cos;
    using std::sin;
    const T n = thrust_norm(x, nu);
    const T a = angle_command(x, nu);
    powered_descent::dynamics(p_, x, n * cos(a), n * sin(a), n, dx);
  }
  // f with the feedback taken about xref (the mean, held constant when A = D_x f
  // is formed): the law the moment system linearises.
  template <class T>
  void f_about(const T* x, const T* xref, const T* nu, T* dx) const {
    if (!deviation_) return f(x, nu, dx);
    using std::cos;
    using std::sin;
    T dev[4];
    for (int i = 0; i < 4; ++i) dev[i] = x[i] - xref[i];
    const T s = norm_command(dev, nu);
    const T n = saturation == Saturation::smooth ? smooth_saturation(s, p_.umin, p_.umax, eps_) : s;
    const T a = angle_command(dev, nu);
    powered_descent::dynamics(p_, x, n * cos(a), n * sin(a), n, dx);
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
  T regularization(const T* nu) const {
    T kn2 = nu[2] * nu[2];
    T kd2 = nu[6] * nu[6];
    for (int i = 1; i < 4; ++i) {
      kn2 += nu[2 + i] * nu[2 + i];
      kd2 += nu[6 + i] * nu[6 + i];
    }
    return gain_penalty_ * (2.0 * kn2 + kd2);
  }
  template <class T>
  T terminal_cost(const T* x) const {
    return powered_descent::terminal_cost(x);
  }
  // Problem 8: umax - s >= k sqrt(Kn Pbar Kn^T) and s - umin >= k sqrt(Kn Pbar Kn^T),
  // s = rho + Kn.mbar the mean command, k = Psi^{-1}(p) >= 0, Pbar the (r, v)
  // block of P; as c = (umax - s, s - umin, (umax - s)^2 - k^2 v, (s - umin)^2 - k^2 v).
  template <class T>
  void path_constraints(const T* m, const T* P, const T* nu, T* c) const {
    if constexpr (nc > 0) {
      const T s = deviation_ ? nu[0] : norm_command(m, nu);
      T var = T(0.0);
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) var += nu[2 + i] * P[i * nx + j] * nu[2 + j];
      const T k2var = (quantile_ * quantile_) * var;
      c[0] = p_.umax - s;
      c[1] = s - p_.umin;
      c[2] = c[0] * c[0] - k2var;
      c[3] = c[1] * c[1] - k2var;
    } else {
      (void)m, (void)P, (void)nu, (void)c;
    }
  }
  template <class T>
  void sde_drift(const T* x, const T* nu, T* dx) const {
    using std::cos;
    using std::sin;
    const T n = exact_saturation(norm_command(x, nu), p_.umin, p_.umax);
    const T a = angle_command(x, nu);
    powered_descent::dynamics(p_, x, n * cos(a), n * sin(a), n, dx);
  }
  static constexpr bool sde_lanes = true;
  double control_norm(const double* m, const double* nu) const { return thrust_norm(m, nu); }
  // What sde_drift applies: the exact saturation of the command at x.
  double applied_control_norm(const double* x, const double* nu) const {
    return exact_saturation(norm_command(x, nu), p_.umin, p_.umax);
  }

  // nu (the solver's form) -> the absolute form, at the mean m; and back.
  void export_control(const double* m, const double* nu, double* out) const {
    convert(m, nu, out, deviation_ ? -1.0 : 0.0);
  }
  void import_control(const double* m, const double* nu, double* out) const {
    convert(m, nu, out, deviation_ ? 1.0 : 0.0);
  }

  // Files carry the absolute form (docs/file-formats.md).
  static constexpr const char* exported_form_setting = "feedback_form=absolute";

  // nu = (rho, theta, Kn, Kd) is unbounded. A gain multiplies a state of scale
  // S_i (1e3 m, 1e2 m/s): the default window |K_i| <= 1 would make the thrust
  // command ~1e3 and its angle wind ~1e3 rad across the sampling box, so the
  // jets' coefficients would grow like 1e3^r. Sized instead by the effect over
  // one state scale: |Kn_i S_i| <= 0.1 (of thrust fraction), |Kd_i S_i| <= 0.5
  // (rad), rho in [umin, umax], theta within 1 rad of thrust-up. The rank of an
  // analytic family is the same for any open set of its parameters, so the
  // window changes the conditioning, not the answer. No admissibility filter:
  // the paper's claim is over every nu (f_FB has no saturation in Problem 8), and
  // the chance constraints bound (m, P), in the solver's parametrisation of nu,
  // not this family's absolute one.
  AccessibilitySampling accessibility_sampling() const {
    AccessibilitySampling s = default_sampling(data_);
    Eigen::VectorXd half(10);
    half(0) = 0.5 * (p_.umax - p_.umin);
    half(1) = 1.0;
    for (int i = 0; i < 4; ++i) {
      half(2 + i) = 0.1 / s.state_scale(i);
      half(6 + i) = 0.5 / s.state_scale(i);
    }
    Eigen::VectorXd center = Eigen::VectorXd::Zero(10);
    center(0) = 0.5 * (p_.umin + p_.umax);
    center(1) = M_PI / 2;
    // Within the problem's own bounds (e.g. a finite gain_max) where it has them.
    for (int i = 0; i < 10; ++i) {
      s.u_lower(i) = std::max(center(i) - half(i), data_.u_lower(i));
      s.u_upper(i) = std::min(center(i) + half(i), data_.u_upper(i));
    }
    return s;
  }

  const powered_descent::Parameters& parameters() const { return p_; }
  double eps() const { return eps_; }
  double chance_level() const { return p_level_; }
  bool deviation_form() const { return deviation_; }

 private:
  // rho = s + sign Kn.m, theta = a + sign Kd.m.
  static void convert(const double* m, const double* in, double* out, double sign) {
    for (int i = 0; i < nu; ++i) out[i] = in[i];
    out[0] += sign * (in[2] * m[0] + in[3] * m[1] + in[4] * m[2] + in[5] * m[3]);
    out[1] += sign * (in[6] * m[0] + in[7] * m[1] + in[8] * m[2] + in[9] * m[3]);
  }

  powered_descent::Parameters p_;
  ProblemData data_;
  double gain_penalty_ = 1.0;
  double eps_ = 0.02;      // smooth saturation (Problem 7)
  double p_level_ = 0.99;  // chance level (Problem 8)
  double quantile_ = 0.0;  // Psi^{-1}(p)
  double barrier_ = 0.0;   // chance-barrier weight of the indirect method
  bool deviation_ = true;  // feedback_form = "deviation"
};

using PoweredDescentSaturated = PoweredDescentFeedback<Saturation::smooth>;
using PoweredDescentChance = PoweredDescentFeedback<Saturation::none>;

STATLIN_REGISTER_PROBLEM(
    PoweredDescentSaturated, "powered_descent_saturated",
    "paper Problem 7: partial feedback nu in R^10 through a smooth saturation (eps)");
STATLIN_REGISTER_PROBLEM(
    PoweredDescentChance, "powered_descent_chance",
    "paper Problem 8: partial feedback nu in R^10 with chance constraints at level p");

}  // namespace statlin
