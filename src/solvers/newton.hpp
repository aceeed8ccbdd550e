#pragma once
// Solving the shooting equations S(x) = 0: KINSOL's Newton method with a line
// search (or full steps), one exact Jacobian per iteration, scaled unknowns
// and equations; NLopt minimising |D S|^2 as the fallback when KINSOL stalls,
// followed by KINSOL again to polish. A residual that cannot be evaluated (an
// integration failure, no maximiser of H, a non-finite value) is a
// recoverable error: KINSOL halves the step; when it cannot recover, the
// driver restarts from the best iterate with a smaller maximum step.
//
// The driver works on any square NonlinearSystem, so the continuation driver
// and tests can use it on other systems than a ShootingFunction.
#include <Eigen/Dense>

#include <string>
#include <vector>
#include "core/errors.hpp"

namespace statlin {

class NonlinearSystem {
 public:
  virtual ~NonlinearSystem() = default;
  virtual int size() const = 0;
  // F(x); J = dF/dx (size x size). Throw SolverError where F cannot be
  // evaluated (the solver then shortens its step).
  virtual void residual(const Eigen::VectorXd& x, Eigen::VectorXd& F) = 0;
  virtual void residual_and_jacobian(const Eigen::VectorXd& x, Eigen::VectorXd& F,
                                     Eigen::MatrixXd& J) = 0;
  virtual std::string equation_name(int i) const { return "equation " + std::to_string(i); }
};

struct NewtonOptions {
  bool line_search = true;  // KIN_LINESEARCH; false: full Newton steps (KIN_NONE)
  int max_iterations = 50;  // Newton iterations per KINSOL run
  // Convergence: max_i |equation_scale_i F_i| <= tolerance.
  double tolerance = 1e-10;
  double step_tolerance = 1e-15;  // KINSOL's scaled step tolerance
  // Typical magnitudes of the unknowns (KINSOL's u_scale is their inverse);
  // empty: max(1, |x0_i|).
  Eigen::VectorXd unknown_scale;
  // Weights of the equations (KINSOL's f_scale); empty: the inverse row norms
  // of J(x0) diag(unknown_scale), so that each scaled row has norm 1 at x0.
  Eigen::VectorXd equation_scale;
  // KINSOL's mxnewtstep in scaled units; 0: 1000 max(|x0|_scaled, sqrt(n)).
  double max_step = 0.0;
  int restarts = 3;  // KINSOL restarts from the best iterate, each with max_step / 10
  // The fallback: NLopt on 1/2 |D S|^2 in the scaled unknowns, then KINSOL again
  // (not when KINSOL stalled within 1000 x the tolerance: that is a noise floor).
  bool nlopt_fallback = true;
  std::string nlopt_algorithm = "LD_LBFGS";  // any NLopt name, e.g. LD_SLSQP, LN_BOBYQA
  int nlopt_max_evaluations = 500;
  double max_wall_s = 600.0;
  // Evaluate the Jacobian with every residual, so that the one KINSOL asks for
  // at an accepted point is already there: worth it where the Jacobian costs
  // little more than the residual (the shooting of Problem 7, whose search
  // for maxima of H dominates both: 1.2x), not where it costs 10x (Problem 5).
  bool jacobian_with_every_residual = false;
  // Checked at every residual evaluation: once set, the solve throws Interrupted.
  StopFlag stop = nullptr;
};

// Ceres-style record of a solve.
struct NewtonSummary {
  std::string solver = "KINSOL";  // "KINSOL" or "KINSOL + NLopt <algorithm>"
  bool converged = false;
  std::string termination;  // why it stopped
  int iterations = 0;       // Newton iterations over all KINSOL runs
  int kinsol_runs = 0;
  int residual_evaluations = 0;  // including those inside Jacobian evaluations
  int jacobian_evaluations = 0;
  int recoverable_failures = 0;  // evaluations that failed and shortened a step
  int nlopt_evaluations = 0;
  std::vector<double> residual_history;  // scaled max-norm at each Newton iterate
  double residual = 0.0;                 // max_i |F_i| at the returned point (unscaled)
  double scaled_residual = 0.0;          // max_i |equation_scale_i F_i|
  int worst_equation = -1;               // argmax of the scaled residual
  std::string worst_equation_name;
  std::string last_failure;  // the last recoverable failure's message
  double wall_s = 0.0;
  double evaluation_s = 0.0;  // time inside residual and Jacobian evaluations
  std::string report() const;
};

struct NewtonResult {
  Eigen::VectorXd x, residual;
  Eigen::VectorXd unknown_scale, equation_scale;  // the scalings used
  NewtonSummary summary;
};

NewtonResult solve_nonlinear_system(NonlinearSystem& system, const Eigen::VectorXd& x0,
                                    const NewtonOptions& options = {});

}  // namespace statlin
