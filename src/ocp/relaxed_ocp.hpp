#pragma once
// The relaxation (convexification) of an OCP, a diagnostic for problems whose
// discretised optimal controls switch between separate branches.
//
// The relaxed control is a pair of controls and a weight, v = (u_a, u_b, alpha),
// with 0 <= alpha <= 1 and
//   F_R(z, v) = alpha F(z, u_a) + (1 - alpha) F(z, u_b),   l_R likewise,
//   c_R(z, v) = (c(z, u_a), c(z, u_b)) >= 0.
// A control alternating ever faster between u_a and u_b, a fraction alpha of
// the time on u_a, has these dynamics in the limit (chattering): for a moment
// system too, since F is affine in (f, A, G G^T), the averaged moment equations
// are the moment equations of the averaged law. So the relaxed minimum is the
// infimum of the original problem over chattering controls, at most its
// minimum; where the relaxed optimum has 0 < alpha < 1 on an arc, the original
// problem has no optimal control there, only minimising sequences that chatter
// (the grid-dependent switches of Problem 7: README).
#include <memory>

#include "ocp/ocp.hpp"

namespace statlin {

class RelaxedOcp final : public Ocp {
 public:
  explicit RelaxedOcp(std::shared_ptr<const Ocp> original);

  const Ocp& original() const { return *ocp_; }
  const std::shared_ptr<const Ocp>& original_ptr() const { return ocp_; }
  int alpha_index() const { return 2 * n_; }
  // (u, u, 1/2): a relaxed control with the original's dynamics. A start made
  // of these alone never mixes: the swap (u_a, u_b, alpha) -> (u_b, u_a,
  // 1 - alpha) leaves the problem unchanged, so the iterates keep u_a = u_b;
  // relaxed_guess (direct/relaxation.hpp) splits a finer solution instead.
  Eigen::VectorXd lift(const double* u) const;

  const ProblemData& data() const override { return data_; }
  int nx() const override { return ocp_->nx(); }
  int nz() const override { return ocp_->nz(); }
  int nu() const override { return 2 * n_ + 1; }
  int nc() const override { return 2 * ocp_->nc(); }
  int nw_max() const override { return ocp_->nw_max(); }
  bool has_moments() const override { return ocp_->has_moments(); }

  void rhs(const double* z, const double* u, double* dz) const override;
  void rhs_derivatives(const double* z, const double* u, double* dz, double* Fz,
                       double* Fu) const override;
  void rhs_derivatives_reference(const double* z, const double* u, double* dz, double* Fz,
                                 double* Fu) const override;
  double running_cost(const double* z, const double* u) const override;
  double terminal_cost(const double* z) const override { return ocp_->terminal_cost(z); }
  void running_cost_gradient(const double* z, const double* u, double* lz,
                             double* lu) const override;
  void terminal_cost_gradient(const double* z, double* phi_z) const override {
    ocp_->terminal_cost_gradient(z, phi_z);
  }
  void path_constraints(const double* z, const double* u, double* c) const override;
  void path_constraint_derivatives(const double* z, const double* u, double* c, double* cz,
                                   double* cu) const override;
  void node_hessian(const double* z, const double* u, double a, const double* mu, const double* rho,
                    double* H) const override;
  void node_hessian_reference(const double* z, const double* u, double a, const double* mu,
                              const double* rho, double* H) const override;
  void terminal_cost_hessian(const double* z, double* H) const override {
    ocp_->terminal_cost_hessian(z, H);
  }
  RunningTerms running_terms(const double* z, const double* u) const override;
  TerminalTerms terminal_terms(const double* z) const override { return ocp_->terminal_terms(z); }
  void export_control(const double* z, const double* u, double* out) const override;
  void import_control(const double* z, const double* u, double* out) const override;
  // The drift of the limit of fast switching; the dispersion only where both
  // controls give the same one (otherwise the averaged G G^T has no square
  // root with nw_max columns: SolverError). The norms are the averages.
  void sde_drift(const double* x, const double* u, double* dx) const override;
  void dispersion(const double* x, const double* u, double* G) const override;
  double control_norm(const double* m, const double* u) const override;
  double applied_control_norm(const double* x, const double* u) const override;

 private:
  // F and its Jacobians from the original's at (z, u_a) and (z, u_b), by
  // `derivatives` (rhs_derivatives or its reference).
  template <class Derivatives>
  void combine_rhs_derivatives(const double* z, const double* u, double* dz, double* Fz, double* Fu,
                               const Derivatives& derivatives) const;
  // The original's Lagrangian Hessian at (z, u_a) and (z, u_b), with the
  // weight's cross terms, into H (either node_hessian or its reference).
  template <class NodeHessian>
  void relaxed_hessian(const double* z, const double* u, double a, const double* mu,
                       const double* rho, double* H, const NodeHessian& node_hessian) const;

  std::shared_ptr<const Ocp> ocp_;
  ProblemData data_;
  int n_ = 0;  // the original control dimension
};

}  // namespace statlin
