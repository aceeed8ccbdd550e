#pragma once
// Continuation of an OCP's solution in one scalar parameter theta (a config
// key: eps, eps_b, sigma_scale, p, Q_scale, a barrier weight...): from a
// solution at theta = from, follow the family of solutions to theta = to.
//
// The driver works on a step variable tau: theta itself, or log(theta) for
// geometric steps (parameters that go to 0 by decades). Each step
//   predicts the unknowns Y at the new tau (constant, secant through the last
//   two accepted points, or the tangent dY/dtau = -S_Y^-1 S_tau of the
//   shooting function, S_tau by central differences in tau),
//   corrects them (the shooting Newton, or IPOPT warm-started primal-dual),
//   and accepts the step when the corrector converges and lands within
//   `max_predictor_error` of the prediction (otherwise a jump to another
//   branch is suspected).
// Step control: after a fast correction (see fast_iterations) the step grows by
// `growth`; after a failure it shrinks by `shrink`, down to `min_step`, where
// the path ends cleanly with the reason. With `arclength`, the indirect
// method's unknowns and tau are corrected together on the hyperplane normal
// to the path's tangent (pseudo-arclength), which passes folds; the sign of
// the augmented Jacobian's determinant and the sign of dtau/ds are monitored
// and their changes reported as bifurcation / turning-point events.
//
// Dependency direction: the driver knows Ocps, not problems; the caller says
// how to build the Ocp at a given theta.
#include <Eigen/Dense>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "direct/collocation.hpp"
#include "ocp/ocp.hpp"
#include "shooting/indirect_solver.hpp"

namespace statlin {

enum class ContinuationMethod { indirect, direct };
enum class Predictor { constant, secant, tangent };

struct ContinuationOptions {
  double from = 0.0, to = 1.0;
  ContinuationMethod method = ContinuationMethod::indirect;
  Predictor predictor = Predictor::secant;
  bool geometric = false;  // tau = log(theta); from and to must be > 0
  bool arclength = false;  // pseudo-arclength (indirect method only)
  int max_steps = 200;     // attempted steps, accepted or not
  // Steps in tau (arclength: in the scaled arclength). 0 picks the default:
  // first |tau_to - tau_from| / 10, min 1e-6 of it, max all of it.
  double first_step = 0.0, min_step = 0.0, max_step = 0.0;
  // A correction in this many iterations or fewer grows the next step; 0: 4
  // Newton iterations (indirect), 15 IPOPT iterations (direct, warm-started).
  int fast_iterations = 0;
  double growth = 2.0, shrink = 0.5;
  // Reject a converged correction farther than this from its prediction, in
  // the max-norm relative to the last accepted point's magnitudes.
  double max_predictor_error = 3.0;
  // Tau increment of the central difference S_tau (relative to max(1, |tau|)).
  double tangent_difference = 1e-6;
  IndirectOptions indirect;
  DirectOptions direct;
  double max_wall_s = 3600.0;
  // Checked before every step (and handed to the correctors by the caller,
  // in indirect.newton and direct.ipopt): once set, Interrupted.
  StopFlag stop = nullptr;
};

// One accepted solution of the path.
struct PathPoint {
  double value = 0.0;  // theta
  double tau = 0.0;
  Eigen::VectorXd unknowns;  // indirect: shooting unknowns; direct: the NLP's x
  DirectSolution solution;   // the output form (an indirect solution converted)
  std::optional<IndirectSolution> indirect;
  std::shared_ptr<const Ocp> ocp;
  double det_sign = 0.0;    // sign of det of S_Y (natural) or of the augmented Jacobian; 0 unknown
  double dtau_ds = 0.0;     // arclength: tau component of the unit tangent
  Eigen::VectorXd dy_dtau;  // natural indirect mode: the tangent -S_Y^-1 S_tau (empty: unknown)
  // Arclength: the unit tangent at the point and the path's coordinate scale
  // (fixed at the path's start). A start that has both (a resumed path's) keeps
  // them, so that the path goes on exactly as if it had not stopped; likewise
  // a start with dy_dtau keeps it and its det_sign.
  Eigen::VectorXd tangent, arclength_scale;
};

// One attempted step (the first row is the starting solution).
struct PathStep {
  int step = 0;
  double value = 0.0;
  bool accepted = false, converged = false;
  int iterations = 0;
  double residual = 0.0;             // the corrector's final residual (unscaled max-norm)
  double step_size = 0.0;            // in tau (arclength: in s)
  double next_step_size = 0.0;       // the step the path goes on with (0: it ends here)
  double predictor_error = 0.0;      // as in max_predictor_error
  double wall_s = 0.0;               // this step
  std::string message;               // why a step was rejected, or an event
  const PathPoint* point = nullptr;  // accepted steps: the solution (valid during the callback)
};

struct ContinuationResult {
  bool completed = false;           // reached `to`
  std::string reason;               // why it stopped
  std::vector<PathStep> steps;      // without `point`
  std::vector<std::string> events;  // folds and bifurcations detected
  int accepted = 0, rejected = 0;
  double wall_s = 0.0;
};

using OcpAt = std::function<std::shared_ptr<const Ocp>(double theta)>;
// Called after every attempted step, e.g. to write path.csv and the step's solution.
using StepCallback = std::function<void(const PathStep&)>;

// A solution at `from` to start from: a converged PathPoint (see
// start_point_*), and optionally the point before it (for a secant predictor
// on resume). A resumed path passes its last accepted point, the one before,
// the index of its last attempted step and that step's next_step_size: with
// the points restored exactly it then attempts the same steps, to the bit, as
// the path that was not stopped.
ContinuationResult continue_solution(const OcpAt& ocp_at, const PathPoint& start,
                                     const ContinuationOptions& options,
                                     const StepCallback& on_step = {},
                                     const PathPoint* previous = nullptr, int first_step_index = 0,
                                     double initial_step = 0.0);

// The starting solution: from a guess (indirect: an IndirectGuess; direct: an
// optional InitialGuess). Throws SolverError when it does not converge.
PathPoint indirect_start(const OcpAt& ocp_at, double theta, const IndirectGuess& guess,
                         const IndirectOptions& options);
PathPoint direct_start(const OcpAt& ocp_at, double theta, const InitialGuess* guess,
                       const DirectOptions& options);

// dY/dtheta = -S_Y^-1 S_theta at a converged indirect point (S_theta by a
// central difference of width h in theta), for the tangent predictor and tests.
Eigen::VectorXd indirect_tangent(const OcpAt& ocp_at, const PathPoint& point,
                                 const IndirectOptions& options, double h,
                                 double* det_sign = nullptr);

}  // namespace statlin
