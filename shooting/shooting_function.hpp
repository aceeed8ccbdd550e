#pragma once
// The shooting function of the indirect method (docs/methods.md) for single and
// K-arc multiple shooting, in normalised time s = t / tf with arcs
// [s_k, s_{k+1}], s_k = k / K.
//
// Unknowns  x = [lambda(0) (nz), Y_1, ..., Y_{K-1} (2 nz each, Y = (z, lambda)), tf (if free)].
// Equations S(x) = [ continuity Y_k^- - Y_k            at each interior node k,
//                    z_i(tf) - target_i                for each target component i,
//                    lambda_j(tf) + dPhi/dz_j(z(tf))   for every other component j,
//                    H~(tf)                            if tf is free ],
// in this order (as many equations as unknowns). Y_k^- is the end of arc
// k-1, integrated by CVODES from (z0, lambda(0)) or Y_{k-1} under Y' = tf
// (F, -dH~/dz) at u*(Y). The Jacobian comes from CVODES forward sensitivities
// of the flow with respect to each arc's initial values and tf (whose
// sensitivity equation gains the term (F, -dH~/dz) itself, tf being a factor of
// the normalised flow), chained with the derivatives of the terminal
// conditions (the Hessian of Phi for the transversality rows; (dH~/dz, F) for
// H~(tf), dH~/du vanishing at u*).
//
// A ShootingFunction is the "data" of the Crocoddyl split: it owns its CVODES
// workspace and the control warm starts, one per thread; the Ocp is shared.
#include <Eigen/Dense>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "model/problem_data.hpp"
#include "ocp/ocp.hpp"
#include "shooting/hamiltonian.hpp"

namespace statlin {

struct ShootingOptions {
  int arcs = 1;  // K: 1 for single shooting
  // Adams by default: at rtol ~ 1e-10 its high orders take about half the steps
  // of BDF on Problem 5 (687 against 1152 over 20 s). Flows with large feedback
  // gains (Problem 7) can be stiff: use BDF there. Either way CVODES' Newton
  // iteration uses the exact flow Jacobian.
  bool bdf = false;
  double rtol = 1e-10;
  // Absolute tolerance per component of Y: atol times its typical magnitude
  // (set_typical_magnitudes; by default max(1, |z0_i|) and 1 for the costates).
  double atol = 1e-10;
  long max_steps = 100000;  // per arc
  // The sensitivities take part in CVODES' error test with their own, looser
  // relative tolerance (Newton needs far less accuracy from its Jacobian than
  // from S). Without any error control on them they are wrong wherever the
  // state alone allows long steps (a state at rest while its sensitivities grow).
  double sensitivity_rtol = 1e-8;
  // The control maximisation; by default the one the problem declares.
  std::optional<ControlMaximisation> maximisation;
  // Past this time an integration stops with SolverError: one evaluation of
  // S on Problem 7 has taken minutes (a Newton maximisation with the AD
  // Hessian at every right-hand side), so a wall-time limit checked between
  // evaluations alone is not one.
  std::optional<std::chrono::steady_clock::time_point> deadline;
  // Where the control maximisation has restarts (several local maxima of H~,
  // Problems 7 and 8), follow one maximum along the flow and switch to another
  // at the event where it overtakes, with the sensitivities' jump there
  // (shooting_function.cpp). Off: the restarts at every right-hand side, so
  // the RHS jumps inside CVODES' steps and the Jacobian misses the jumps.
  bool branch_switching = true;
  // With branch switching: the restarts that found no other maximum than the
  // current one are tried again only after this much normalised time (s in
  // [0, 1]; 0: at every evaluation of the event function). Faster (Problem 7:
  // 3x fewer ascents at 0.002), but a maximum of H~ that the restarts reach
  // only once it is already higher than the current one is then found late,
  // at its next search, and the switch is placed there: at iterates away from
  // a solution S changes (Problem 7 from its 40-node collocation: a switch
  // 0.05 s later, a pair missed, at 0.002). At its extremals it did not.
  double branch_search_interval = 0.0;
  // With branch switching: more switches than this on one arc end its
  // integration with a SolverError (a recoverable failure for the Newton
  // solver, which shortens its step). Problem 7's extremals switch 3-4 times
  // on the whole horizon; a Newton trial point at eps = 0.5 chattered between
  // two maxima, 400 switches on one arc, and its evaluation took minutes.
  int max_switches_per_arc = 50;
  // Arcs integrated at once (each thread with its own CVODES memory and
  // scratch); the result does not depend on it. At most `arcs` are used.
  int threads = 1;
};

// An extremal sampled on a grid (for output, diagnostics and tests). Arcs are
// sampled separately, so an interior node appears twice (end of one arc, start
// of the next); at a solution the two agree.
struct Extremal {
  double tf = 0.0;
  std::vector<double> s;         // normalised times
  std::vector<int> arc;          // the arc of each sample
  Eigen::MatrixXd z;             // nz x M
  Eigen::MatrixXd costate;       // nz x M
  Eigen::MatrixXd u;             // nu x M, u*(z, lambda)
  Eigen::VectorXd hamiltonian;   // H~ at each sample
  std::vector<double> switch_t;  // times where u* switched to another maximum of H~
  // 1 for the samples added where the uniform ones do not resolve u*
  // (extremal(x, P, control_tol > 0)); empty or all 0 otherwise.
  std::vector<char> added;
  std::vector<double> t() const;
};

class ShootingFunction {
 public:
  explicit ShootingFunction(std::shared_ptr<const Ocp> ocp, ShootingOptions options = {});
  ~ShootingFunction();
  ShootingFunction(const ShootingFunction&) = delete;
  ShootingFunction& operator=(const ShootingFunction&) = delete;

  const Hamiltonian& hamiltonian() const { return hamiltonian_; }
  const ShootingOptions& options() const { return options_; }
  int size() const { return n_; }  // unknowns = equations
  int arcs() const { return K_; }
  bool free_tf() const { return free_tf_; }
  int tf_index() const { return free_tf_ ? n_ - 1 : -1; }
  // First unknown of interior node k = 1..K-1: (z_k, lambda_k).
  int node_index(int k) const { return nz_ + 2 * nz_ * (k - 1); }
  double node_s(int k) const { return static_cast<double>(k) / K_; }
  const std::vector<std::string>& unknown_names() const { return unknown_names_; }
  const std::vector<std::string>& equation_names() const { return equation_names_; }

  double tf(const Eigen::VectorXd& x) const;
  Eigen::VectorXd costate0(const Eigen::VectorXd& x) const { return x.head(nz_); }

  // Unknowns from lambda(0) and tf: the interior nodes are taken from the
  // extremal integrated from them (throws SolverError when that fails).
  Eigen::VectorXd unknowns(const Eigen::VectorXd& costate0, double tf);
  // Unknowns from lambda(0), tf, and a trajectory (z, lambda on normalised
  // times s, linearly interpolated) for the interior nodes, e.g. a direct solution.
  Eigen::VectorXd unknowns(const Eigen::VectorXd& costate0, double tf, const std::vector<double>& s,
                           const Eigen::MatrixXd& z, const Eigen::MatrixXd& costate) const;

  // Control warm starts at the arc starts (smooth maximisation), from a control
  // trajectory on normalised times s; by default the problem's u_guess. A
  // successful evaluation replaces them with the controls it found there.
  void set_control_guess(const std::vector<double>& s, const Eigen::MatrixXd& u);
  void set_control_guess(const Eigen::VectorXd& u);

  // The integration tolerances (e.g. tightened for a final Newton polish).
  void set_tolerances(double rtol, double atol);
  void set_deadline(std::optional<std::chrono::steady_clock::time_point> deadline) {
    options_.deadline = deadline;
  }

  // The natural magnitudes of the unknowns, from which the integration's
  // absolute tolerances and the sensitivities' error weights are set.
  void set_typical_magnitudes(const Eigen::VectorXd& x);

  // S(x), and S with its Jacobian (n x n). Throw SolverError when the flow
  // cannot be integrated or u* does not exist along it; the message says where.
  void evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& S);
  void evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& S, Eigen::MatrixXd& J);

  // The extremal of x sampled at `points_per_arc` uniform points per arc (>= 2).
  // With control_tol > 0, also where its linear interpolation between samples
  // is not the control u*: at each switch of the maximiser, a sample on either
  // side (at the switch and 1e-7 of the arc after it), and intervals whose
  // midpoint control differs from the mean of their ends by more than
  // control_tol (per control, relative to its largest magnitude on the arc)
  // halved, down to 1e-7 of the arc. A plan written from these samples then
  // flies as u* does: Problem 5's thrust turns through 1.2 rad within 0.5 s,
  // and 101 uniform samples flown landed 15 m off.
  Extremal extremal(const Eigen::VectorXd& x, int points_per_arc = 51, double control_tol = 0.0);

  // Steps CVODES took in the last evaluation, over all arcs.
  long last_steps() const { return last_steps_; }
  // Times where u* switched between maxima of H~ in the last evaluation of S.
  const std::vector<double>& last_switch_times() const { return last_switch_t_; }

 private:
  struct Workspace;
  std::unique_ptr<Workspace> make_workspace() const;
  void for_each_arc(const std::function<void(int, Workspace&)>& body);
  void evaluate_impl(const Eigen::VectorXd& x, Eigen::VectorXd& S, Eigen::MatrixXd* J);
  void check_size(const Eigen::VectorXd& x) const;

  std::shared_ptr<const Ocp> ocp_;
  ShootingOptions options_;
  Hamiltonian hamiltonian_;
  int nz_ = 0, nu_ = 0, K_ = 1, n_ = 0;
  bool free_tf_ = false;
  double tf_fixed_ = 1.0;
  Eigen::VectorXd z0_;
  std::vector<bool> target_fixed_;
  Eigen::VectorXd target_value_;
  Eigen::MatrixXd u_start_;    // nu x K: control warm start at each arc start
  Eigen::VectorXd typical_y_;  // 2 nz: atol weights
  Eigen::VectorXd typical_x_;  // n: sensitivity error weights (pbar)
  std::vector<std::string> unknown_names_, equation_names_;
  long last_steps_ = 0;
  std::vector<double> last_switch_t_;
  std::vector<std::unique_ptr<Workspace>> work_;  // one per thread
};

}  // namespace statlin
