#pragma once
// The double-valued description of a problem: everything about it that is not
// a function to differentiate. Models (problems/) fill it from their config.
//
// What a model provides besides data() (required members, optional hooks and
// their defaults, the layout of G and the cost convention): model/model_hooks.hpp.
#include <Eigen/Dense>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace statlin {

// m_index(tf) = value.
struct TargetComponent {
  int index = 0;
  double value = 0.0;
};

struct FinalTime {
  bool free = true;
  double value = 1.0;  // the fixed tf, or the initial guess when free
  double min = 0.0;
  double max = std::numeric_limits<double>::infinity();
};

// How the indirect method maximises H = lambda.F - l over u (docs/methods.md). The
// problem declares it; shooting/ implements it. Both kinds add a log barrier to
// H, so the shooting solves the penalised problem exactly and continuation
// takes the weight to 0.
struct ControlMaximisation {
  enum class Kind {
    smooth,       // Newton on dH/du = 0 with the AD Hessian, Legendre-Clebsch checked
    norm_bounded  // H affine in u but for -c |u|, norm_min <= |u| <= norm_max: closed form
  };
  Kind kind = Kind::smooth;
  double norm_min = 0.0;  // norm_bounded
  double norm_max = std::numeric_limits<double>::infinity();
  double eps_b = 0.0;    // norm_bounded: + eps_b (log(|u| - norm_min) + log(norm_max - |u|))
  double barrier = 0.0;  // smooth: + barrier sum_k log c_k(z, u) on the path constraints (0: none)
  // Smooth: the Newton ascent also starts from the warm start plus each of
  // these offsets, and the highest maximum found is taken. For an H~ with
  // several local maxima (the thrust angle of Problems 7 and 8) the ascent
  // from the warm start alone follows one maximum until it vanishes, while the
  // maximum condition asks for the global one.
  std::vector<Eigen::VectorXd> restart_offsets;
  // Smooth: and from each of these controls, a NaN component taking the warm
  // start's value. Problem 7's maximum with the mean command inside its box is
  // reached from the mid command with no gains, not by turning the angle.
  std::vector<Eigen::VectorXd> restart_points;
};

// A parametrisation of the control: its name, its parameters' names (without
// the prefix) and the law u(t, x) it stands for, in words.
struct ControlForm {
  std::string name;
  std::vector<std::string> control_names;
  std::string formula;
};

struct ProblemData {
  std::string name;
  std::vector<std::string> state_names;
  std::vector<std::string> control_names;  // without the `u_` / `nu_` prefix of trajectory.csv
  std::string control_prefix = "u_";       // "nu_" for feedback parameters
  std::vector<std::string> path_constraint_names;
  Eigen::VectorXd m0;
  Eigen::MatrixXd P0;
  Eigen::MatrixXd
      Q;  // running covariance weight: tr(Q P), added to the running cost by the library
  Eigen::MatrixXd Qf;  // terminal covariance weight: tr(Qf P(tf)), added to the terminal cost
  std::vector<TargetComponent> target;
  Eigen::VectorXd u_lower, u_upper;  // box bounds on the control (+-inf where none)
  Eigen::VectorXd u_guess;           // a constant control to start from
  FinalTime tf;
  // Controls a direct solve without a user guess first holds at u_guess (the
  // feedback gains of Problems 7, 8: the plan is solved open loop first).
  std::vector<int> warm_start_frozen_controls;
  ControlMaximisation control_maximisation;
  // Control bounds the NLP must not relax, even by IPOPT's default 1e-8: the
  // relaxed problem's weight alpha multiplies costs of ~1e9 (the gain penalty
  // of an unused control), and at alpha = -1e-8 its NLP bought 0.2% of
  // objective that the projection back onto the bounds gave back.
  bool strict_control_bounds = false;
  // The leading columns of G that Monte Carlo draws Brownian increments for
  // (the others must be zero); unset: nw_max for a stochastic model, 0 for a
  // deterministic one (Ocp::nw). The SL uses every column of G regardless.
  std::optional<int> nw;
  // The solver's parametrisation of the control where it is not the exported
  // one (the deviation form of Problems 7 and 8): solution.json's `law` block
  // carries the control in it, as the solver held it between samples, because
  // the exported values interpolated between samples are another law
  // (docs/file-formats.md). Unset: the solver's control is the exported one.
  std::optional<ControlForm> solver_control_form;
  // Per state, how far the final mean of the law re-integrated by CVODES may
  // lie from the target (target components) or from the solver's (the
  // others) for the plan to fly (solution.json `law.flies`). Empty:
  // 1e-4 max(1, max_t |m_i|).
  Eigen::VectorXd flight_tolerance;
  // Per control (the solver's form), its period where the problem depends on
  // it only modulo one (the thrust angle: 2 pi), else 0; empty: none. The
  // indirect method's maximiser may return any representative; its written
  // samples are moved onto one that is continuous where the control is.
  Eigen::VectorXd control_periods;
};

}  // namespace statlin
