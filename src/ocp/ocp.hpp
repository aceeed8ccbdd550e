#pragma once
// The generic OCP that every method works on: a flat state z with dynamics
// z' = F(z, u), running cost l(z, u), terminal cost Phi(z), path constraints
// c(z, u) >= 0, and the true SDE it approximates (for Monte Carlo).
//
// A problem (problems/) is a templated model; `make_ocp` wraps its
// MomentSystem (or DeterministicSystem) behind this run-time interface, which
// exists because the CLI picks the problem by name. All methods are const and
// allocation-free, so one Ocp is shared by every thread.
//
// Matrices are column-major (Eigen's default) unless stated otherwise.
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "model/problem_data.hpp"

namespace statlin {

class Ocp {
 public:
  virtual ~Ocp() = default;

  virtual const ProblemData& data() const = 0;
  virtual int nx() const = 0;      // dimension of the model state (the mean)
  virtual int nz() const = 0;      // dimension of the flat OCP state
  virtual int nu() const = 0;      // control dimension
  virtual int nc() const = 0;      // number of path constraints
  virtual int nw_max() const = 0;  // columns of the dispersion G
  virtual bool has_moments() const = 0;

  virtual void rhs(const double* z, const double* u, double* dz) const = 0;
  // F, and its Jacobians Fz (nz x nz) and Fu (nz x nu) by AD. For moment
  // systems only D_(m,u) of f, A and G is differentiated (F is affine in P);
  // `rhs_derivatives_reference` differentiates F in all of (z, u), for tests.
  virtual void rhs_derivatives(const double* z, const double* u, double* dz, double* Fz,
                               double* Fu) const = 0;
  virtual void rhs_derivatives_reference(const double* z, const double* u, double* dz, double* Fz,
                                         double* Fu) const = 0;

  virtual double running_cost(const double* z, const double* u) const = 0;
  virtual double terminal_cost(const double* z) const = 0;
  // Gradients by AD: lz (nz), lu (nu); Phi_z (nz).
  virtual void running_cost_gradient(const double* z, const double* u, double* lz,
                                     double* lu) const = 0;
  virtual void terminal_cost_gradient(const double* z, double* phi_z) const = 0;
  virtual void path_constraints(const double* z, const double* u, double* c) const = 0;
  // Path-constraint Jacobians: cz (nc x nz), cu (nc x nu).
  virtual void path_constraint_derivatives(const double* z, const double* u, double* c, double* cz,
                                           double* cu) const = 0;

  // The Hessian over w = (z, u), (nz+nu) x (nz+nu), of the node Lagrangian
  //   a l(z, u) + mu . F(z, u) + rho . c(z, u)
  // (the shape every transcription needs). For moment systems F and l are
  // linear in P, so their P-P block is zero and only the rows of the nonlinear
  // variables (m, u) are differentiated twice; `node_hessian_reference`
  // differentiates everything twice, for tests.
  virtual void node_hessian(const double* z, const double* u, double a, const double* mu,
                            const double* rho, double* H) const = 0;
  virtual void node_hessian_reference(const double* z, const double* u, double a, const double* mu,
                                      const double* rho, double* H) const = 0;
  // Its u-u block alone (nu x nu, column-major), what a maximisation of the
  // Hamiltonian over u needs at each Newton step: by default from node_hessian.
  virtual void control_hessian(const double* z, const double* u, double a, const double* mu,
                               const double* rho, double* Huu) const;
  // The Hessian of Phi (nz x nz).
  virtual void terminal_cost_hessian(const double* z, double* H) const = 0;

  // The cost split of docs/file-formats.md: l = L(m,u) + tr(Q P) + R(u), Phi = psi(m) + tr(Qf P).
  struct RunningTerms {
    double L = 0, trQP = 0, R = 0;
  };
  struct TerminalTerms {
    double psi = 0, trQfP = 0;
  };
  virtual RunningTerms running_terms(const double* z, const double* u) const = 0;
  virtual TerminalTerms terminal_terms(const double* z) const = 0;

  // The solver's control u and the exported one (trajectory.csv, solution.json,
  // control files: docs/file-formats.md) may be different parametrisations of the same
  // law, converted at the state z; for most problems they are the same.
  virtual void export_control(const double* z, const double* u, double* out) const = 0;
  virtual void import_control(const double* z, const double* u, double* out) const = 0;
  Eigen::MatrixXd export_controls(const Eigen::MatrixXd& z, const Eigen::MatrixXd& u) const;
  Eigen::MatrixXd import_controls(const Eigen::MatrixXd& z, const Eigen::MatrixXd& u) const;

  // The true SDE dx = b(x, u) dt + G(x, u) dW on the model state (G row-major nx x nw_max),
  // and the thrust norm of the mean, both for the exported control.
  virtual void sde_drift(const double* x, const double* u, double* dx) const = 0;
  virtual void dispersion(const double* x, const double* u, double* G) const = 0;
  virtual double control_norm(const double* m, const double* u) const = 0;
  // The control norm the true SDE applies at state x under the exported
  // control u (feedback laws: with the exact saturation of sde_drift), for
  // the Monte Carlo's realised-norm band; control_norm where they agree.
  virtual double applied_control_norm(const double* x, const double* u) const = 0;

  // ---- layout helpers -------------------------------------------------------
  // The Brownian columns Monte Carlo draws: data().nw, or by default all of
  // G's for a stochastic model and none for a deterministic one.
  int nw() const { return data().nw ? *data().nw : (has_moments() ? nw_max() : 0); }
  // z0 = (m0, packed P0) or x0.
  Eigen::VectorXd initial_state() const;
  Eigen::VectorXd mean(const double* z) const;
  Eigen::MatrixXd covariance(const double* z) const;  // zero for a deterministic OCP
  // Column names of z in trajectory.csv: m_<state>..., P_<a>_<b>...
  std::vector<std::string> state_column_names() const;
  std::vector<std::string> control_column_names() const;
};

// Throws InputError, naming the problem and the field, when data() does not
// fit the OCP's dimensions (m0, P0, Q, Qf, bounds, names, target), when
// data().nw lies outside 0..nw_max, or when G has a nonzero entry at (m0,
// u_guess) in a column beyond data().nw, which Monte Carlo would drop.
// make_ocp calls it on every OCP it builds.
void validate_problem_data(const Ocp& ocp);

}  // namespace statlin
