#pragma once
// The Hamiltonian of an OCP in maximum form (docs/methods.md), derived from the
// problem's F and l by AD, and the state-costate flow of the indirect method.
//
//   H~(z, lambda, u) = lambda . F(z, u) - l(z, u) + B(z, u),
//
// where B is the log barrier of the problem's ControlMaximisation (0 when its
// weight is 0). The shooting solves the barrier-penalised problem exactly, so
// B belongs to the Hamiltonian: it enters the maximum condition, the costate
// equation (when it depends on z) and the free-tf condition H~(tf) = 0.
//
// With Y = (z, lambda) and u*(Y) = argmax_u H~, the flow is
//   z' = F(z, u*),  lambda' = -dH~/dz (z, lambda, u*)   (per unit of physical time),
// and, for a nondegenerate maximum (H~_uu negative definite), u* is smooth with
//   H~_uu du* = -H~_uz dz - F_u^T dlambda             (implicit function theorem),
// which gives the flow's Jacobian dY'/dY used by CVODES' Newton iteration and
// its forward sensitivities.
//
// The Hamiltonian is the model (immutable, shared); HamiltonianData is the
// scratch memory of one thread (the Crocoddyl split).
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "model/problem_data.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

// No maximiser of H~ over u: the Newton ascent did not converge, H~ is not
// bounded above near the warm start, or the stationary point found is not a
// strict maximum (Legendre-Clebsch: H~_uu negative definite). The message says
// which and where (the caller adds the time).
struct ControlMaximisationError : SolverError {
  using SolverError::SolverError;
};

// Scratch memory and the results of the last evaluation. One per thread.
struct HamiltonianData {
  explicit HamiltonianData(const Ocp& ocp);

  // At the last gradient() / hessian() call:
  double H = 0.0;
  Eigen::VectorXd F, Hz, Hu;  // F (nz), dH~/dz (nz), dH~/du (nu)
  Eigen::MatrixXd Fz, Fu;     // dF/dz (nz x nz), dF/du (nz x nu)
  Eigen::MatrixXd W;          // the Hessian of H~ over w = (z, u), (nz+nu) x (nz+nu)
  int newton_iterations = 0;  // of the last smooth maximisation (0: chord steps only)
  int chord_iterations = 0;

  // -H~_uu factorised at the last strict maximum found (smooth maximisation):
  // along a flow u* moves little between calls, and chord steps with this
  // factorisation cost a gradient each instead of a Hessian (which is the
  // dominant cost: ~1 ms for Problem 7 against ~50 us for a gradient).
  Eigen::LLT<Eigen::MatrixXd> chord_llt;
  bool chord_valid = false;
  std::vector<char> chord_active;

  // Controls held at a box bound at the last maximum (smooth maximisation):
  // there dH~/du points out of the box, and du*/dY = 0 for them.
  std::vector<char> active;

  // Scratch.
  Eigen::VectorXd lz, lu, c, rho, u_trial, step, Fvalue, Mu;
  Eigen::MatrixXd cz, cu, Huu, Uz, Ul;
  Eigen::LLT<Eigen::MatrixXd> llt;
};

class Hamiltonian {
 public:
  // With the control maximisation the problem declares (ProblemData::control_maximisation)...
  explicit Hamiltonian(std::shared_ptr<const Ocp> ocp);
  // ...or another one. Throws InputError when it does not fit the problem (a
  // barrier weight of 0 for norm_bounded, box bounds inside the thrust ball
  // other than sign constraints u_i >= 0 or <= 0).
  // The smooth maximisation honours the problem's box bounds on u
  // (ProblemData::u_lower, u_upper) by an active set: a control at its bound
  // with dH~/du pointing outwards stays there, Newton acts on the others.
  Hamiltonian(std::shared_ptr<const Ocp> ocp, ControlMaximisation maximisation);

  const Ocp& ocp() const { return *ocp_; }
  const std::shared_ptr<const Ocp>& ocp_ptr() const { return ocp_; }
  const ControlMaximisation& maximisation() const { return max_; }
  int nz() const { return nz_; }
  int nu() const { return nu_; }
  int ny() const { return 2 * nz_; }  // Y = (z, lambda)

  // H~ at (z, lambda, u); NaN outside the barrier's domain.
  double value(const double* z, const double* lambda, const double* u, HamiltonianData& d) const;
  // H~ and its first derivatives into d (H, F, Fz, Fu, Hz, Hu).
  double gradient(const double* z, const double* lambda, const double* u, HamiltonianData& d) const;
  // gradient() and the Hessian d.W over (z, u).
  void hessian(const double* z, const double* lambda, const double* u, HamiltonianData& d) const;
  // gradient() and the u-u block of d.W alone (the rest of d.W is left as it
  // was): what the Newton ascent over u needs, at about a third of the cost.
  void control_hessian(const double* z, const double* lambda, const double* u,
                       HamiltonianData& d) const;

  // u <- argmax_u H~(z, lambda, u) over the box of u. `u` is the warm start
  // (smooth; with the problem's restarts, the highest of the maxima reached
  // from it, from it plus each offset and from each restart point) and is unchanged on
  // failure. Throws ControlMaximisationError.
  void maximise(const double* z, const double* lambda, double* u, HamiltonianData& d) const;
  // The maximum reached from the warm start alone, without the restarts: the
  // branch of maxima that u follows along a flow (the shooting's switching
  // events compare it with the others; ShootingOptions::branch_switching).
  void maximise_local(const double* z, const double* lambda, double* u, HamiltonianData& d) const;
  // Whether maximise() restarts (a smooth maximisation with restart offsets).
  bool has_restarts() const {
    return max_.kind == ControlMaximisation::Kind::smooth &&
           (!max_.restart_offsets.empty() || !max_.restart_points.empty());
  }
  // The restarts from warm start u: u + offset j for j < offsets, then the
  // restart points with u's values for their NaN components.
  int restart_count() const {
    return static_cast<int>(max_.restart_offsets.size() + max_.restart_points.size());
  }
  void restart_start(int j, const Eigen::VectorXd& u, Eigen::VectorXd& start) const;

  // The flow Y' = (F, -dH~/dz) at the given control (normally u*(Y)).
  void flow(const double* Y, const double* u, double* dY, HamiltonianData& d) const;
  // The flow and its Jacobian J = dY'/dY (ny x ny, column-major) at u = u*(Y),
  // including the implicit term du*/dY (0 for controls at a box bound); du*/dY
  // (nu x ny) too when non-null. Throws ControlMaximisationError when H~_uu is
  // not negative definite on the controls inside the box.
  void flow_jacobian(const double* Y, const double* u, double* dY, double* J, double* du_dY,
                     HamiltonianData& d) const;

  // lambda . F - l, without the barrier term B(z, u); and B alone (0 without barrier).
  double value_without_barrier(const double* z, const double* lambda, const double* u,
                               HamiltonianData& d) const;
  double barrier(const double* z, const double* u, HamiltonianData& d) const;

  // d.active: the controls of v held at a box bound by the gradient d.Hu
  // (pointing out of the box), which the maximisation leaves out.
  void active_set(const Eigen::VectorXd& v, HamiltonianData& d) const;

 private:
  void check_fits_problem() const;
  double barrier_value(const double* z, const double* u, HamiltonianData& d) const;
  bool chord_steps(const double* z, const double* lambda, Eigen::VectorXd& v,
                   HamiltonianData& d) const;
  // -H~_uu from d.W reduced to the free controls of d.active (identity rows
  // and columns for the active ones) in d.Huu.
  void reduced_hessian(HamiltonianData& d) const;
  void project(Eigen::VectorXd& v) const;
  void maximise_smooth(const double* z, const double* lambda, double* u, HamiltonianData& d) const;
  // The Newton ascent from u alone (maximise_smooth adds the restarts).
  void ascend_smooth(const double* z, const double* lambda, double* u, HamiltonianData& d) const;
  // -H~_uu at u (controls at a bound held) has a Cholesky factor: the exact
  // Legendre-Clebsch test, the one flow_jacobian applies. Leaves the
  // derivatives at u in d, the active set in d.active and the factor in d.llt.
  bool strict_maximum(const double* z, const double* lambda, const double* u,
                      HamiltonianData& d) const;
  void maximise_norm_bounded(const double* z, const double* lambda, double* u,
                             HamiltonianData& d) const;
  // lambda . F - l without barrier, with F into d.Fvalue.
  double plain_value(const double* z, const double* lambda, const double* u,
                     HamiltonianData& d) const;

  std::shared_ptr<const Ocp> ocp_;
  ControlMaximisation max_;
  int nz_ = 0, nu_ = 0, nc_ = 0;
  bool constraint_barrier_ = false;
};

// The eigenvalues of H_uu, for messages.
std::string describe_control_hessian(const Eigen::MatrixXd& Huu);

}  // namespace statlin
