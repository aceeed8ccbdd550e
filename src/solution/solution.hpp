#pragma once
// What every method returns and starts from, in the base layer so that the
// methods, the solution file format and the studies share it without depending
// on one another: a solution on its nodes (z, u, costate, cost split, summary),
// an initial guess, a stored solution, and the control laws they stand for.
#include <Eigen/Dense>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "integrators/control_law.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

// A primal-dual point of the NLP: x, the constraint multipliers and the bound
// multipliers, in IPOPT's sign convention.
struct NlpPoint {
  Eigen::VectorXd x, lambda, z_lower, z_upper;
};

// Ceres-style summary of what the NLP solver did.
struct NlpSummary {
  std::string solver = "IPOPT";
  bool converged = false;
  std::string termination;  // IPOPT's status
  int iterations = 0;
  double wall_s = 0.0;
  double function_eval_s = 0.0;  // time in our callbacks (the rest is IPOPT's linear algebra)
  double objective = 0.0;
  double constraint_violation = 0.0;  // unscaled, max norm
  double dual_infeasibility = 0.0;    // unscaled, max norm
  // Where the last evaluation that was not finite was (NlpProblem::
  // describe_nonfinite); empty when every evaluation was finite.
  std::string nonfinite;
  std::string report() const;
};

// A trajectory to start from: z and u on normalised times s. z is interpolated
// linearly; u as the solution it came from meant it (a held control stays
// constant on its interval: averaging two neighbouring held controls of
// Problem 7, on different branches of the saturation, gives a start that is
// neither, 1.6e3 from feasible for multiple shooting).
struct InitialGuess {
  std::vector<double> s;
  Eigen::MatrixXd z, u;
  double tf = 0.0;
  Interpolation control_interpolation = Interpolation::piecewise_linear;
};

// The guess at s in [0, 1] (clamped to its range).
Eigen::VectorXd guess_state(const InitialGuess& guess, double s);
Eigen::VectorXd guess_control(const InitialGuess& guess, double s);

struct CostSplit {
  double total = 0, fuel = 0, terminal_cov = 0, running_cov = 0, regularization = 0;
};

struct DirectSolution {
  std::string method, scheme;
  double tf = 0.0;
  std::vector<double> s;  // nodes (normalised)
  Eigen::MatrixXd z, u;   // nz x N, nu x N
  // How u between nodes is meant: linear for collocation, constant on each
  // interval (u_N repeats u_{N-1}) for the shooting methods.
  Interpolation control_interpolation = Interpolation::piecewise_linear;
  Eigen::MatrixXd costate;  // nz x N, in the convention of docs/methods.md
  Eigen::VectorXd costate0;
  Eigen::MatrixXd path_constraints;  // nc x N at the solution
  CostSplit cost;
  NlpSummary summary;
  NlpPoint nlp;  // the NLP's primal-dual solution (collocation only), for warm starts
};

// A solution's trajectory as a start (for another grid or a neighbouring problem).
InitialGuess initial_guess_from(const DirectSolution& solution);

// The default start: the problem's constant control guess, states integrated
// under it (or held at z0 where that integration fails), tf = the guess.
InitialGuess default_initial_guess(std::shared_ptr<const Ocp> ocp, int points);

// Simpson's weights on (start, middle, end) of an interval of unit length, the
// quadrature of the cost along exact flows (multiple shooting, the chattering check).
inline constexpr std::array<double, 3> kSimpsonWeights = {1.0 / 6, 4.0 / 6, 1.0 / 6};

// The cost split of a trajectory sampled on `s` with quadrature weights w (sum w = 1).
CostSplit cost_split(const Ocp& ocp, double tf, const Eigen::MatrixXd& z, const Eigen::MatrixXd& u,
                     const std::vector<double>& weights);

// The control law through node values u (nu x N) on normalised times s, as
// `interpolation` means them (piecewise constant: u's last column repeats the one before).
ControlLaw law_through_nodes(const std::vector<double>& s, const Eigen::MatrixXd& u,
                             Interpolation interpolation);

// The solution's control law, as its method meant it between nodes.
ControlLaw control_law_of(const DirectSolution& solution);

// A solution as read back from its file (io/solution_file.hpp): the control
// law, tf and the config.
struct StoredSolution {
  std::string problem, config_toml;
  // A relaxed solution (solve --relaxed): `law` and `guess` carry its dominant
  // control, u_a where alpha >= 1/2 and u_b elsewhere, a start for the
  // original problem (the relaxed optima of Problem 7 have u_a = u_b wherever
  // 0 < alpha < 1), but not the law that was optimised.
  bool relaxed = false;
  double tf = 0.0;
  ControlLaw law;
  InitialGuess guess;  // states and controls on the nodes, for --init
  // The costate on the nodes and at t = 0 (docs/methods.md), when the file has them.
  Eigen::MatrixXd costate;
  Eigen::VectorXd costate0;
};
// The law a Monte Carlo (or any integration of the exported, absolute form)
// must apply to reproduce what the solver optimised. Where the solver's
// control form differs from the exported one (the deviation form of the
// feedback problems: commands at the mean), interpolating the exported values
// between nodes is wrong: theta = a - Kd.m reaches ~200 rad, so linear
// interpolation of theta is not the interpolation of a. The stored values are
// imported to the solver's form at the nodes, interpolated there (with the
// mean beside them) on a grid `refinement` times finer, and exported at each
// fine point. Where the two forms agree, the stored law is returned as it is.
ControlLaw exported_law(const Ocp& solver_form, const StoredSolution& stored, int refinement = 32);

}  // namespace statlin
