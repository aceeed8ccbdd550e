#pragma once
// Direct multiple shooting of a generic OCP: K intervals uniform in s = t/tf,
// a constant control u_k on each, and the states z_k at the interval starts as
// unknowns, x = [z_0, u_0, z_1, u_1, ..., z_{K-1}, u_{K-1}, z_K, tf (if free)].
// Continuity z_{k+1} - Phi_k(z_k, u_k, tf) = 0 couples the intervals, where
// Phi_k is the CVODES flow over interval k; its Jacobian blocks are CVODES
// forward sensitivities. An exact Hessian would need second-order
// sensitivities; the Lagrangian Hessian is the forward difference of the exact
// gradient of each interval's Lagrangian in (z_k, u_k, tf) instead (one
// perturbed sensitivity integration per variable of an interval, all intervals
// at once), or L-BFGS.
//
// The same discretisation (piecewise-constant controls, exact flow, Simpson
// running cost per interval) is also solved by single shooting with NLopt's
// SLSQP, a dense back end for small NLPs: with the controls and tf as the only
// unknowns the two solve one and the same finite-dimensional problem.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "direct/collocation.hpp"
#include "direct/nlp.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

struct MultipleShootingOptions {
  int intervals = 20;
  IpoptOptions ipopt;  // exact_hessian is ignored: see difference_hessian
  // The Lagrangian Hessian by forward differences of its exact (sensitivity)
  // gradient, interval by interval (MultipleShootingNlp::hessian_values),
  // instead of L-BFGS. Measured (make paper, 40 intervals from the collocation):
  // Problem 7 converges in 6 iterations where L-BFGS had not after 400; Problem
  // 5 in 15 iterations and 12x the time of L-BFGS's 42.
  bool difference_hessian = false;
  // Its step, relative to each variable's magnitude. Measured on Problem 8 (3
  // intervals, a gain-gain entry): the error falls with the step, 2.8e-5, 2.6e-6,
  // 2.5e-7 at 1e-5, 1e-6, 1e-7 (truncation: the integration at rtol 1e-10 shows
  // no noise at these steps; central differences at 1e-7 and 1e-8 agree to 2e-9).
  double hessian_step = 1e-6;
  // Tight, so that the NLP's derivatives (sensitivities) are those of the NLP's
  // functions to far below IPOPT's tolerances.
  double rtol = 1e-10;
  // Scale each control by its magnitude in the starting point (IPOPT user scaling).
  bool scale_controls = true;
  // Threads integrating the intervals (each with its own CVODES integrator);
  // every interval is integrated alone from its own start, so the numbers are
  // the same bits for any count.
  int threads = 1;
};

// Costates come from the continuity multipliers, in the convention of
// docs/methods.md (H = lambda.F - l): nu_k estimates lambda(t_{k+1}).
DirectSolution solve_multiple_shooting(std::shared_ptr<const Ocp> ocp,
                                       const MultipleShootingOptions& options,
                                       const InitialGuess* guess = nullptr);

// Single shooting with NLopt SLSQP on the same discretisation: unknowns the K
// constant controls and tf. `tol` is SLSQP's relative tolerance on x and f.
// NLopt yields no multipliers, so the costate is left NaN.
DirectSolution solve_single_shooting_nlopt(std::shared_ptr<const Ocp> ocp, int intervals,
                                           double tol = 1e-10, int max_eval = 2000,
                                           const InitialGuess* guess = nullptr);

// The multiple-shooting NLP itself (exposed for derivative tests).
class MultipleShootingNlp final : public NlpProblem {
 public:
  MultipleShootingNlp(std::shared_ptr<const Ocp> ocp, const MultipleShootingOptions& options,
                      const InitialGuess& guess);

  int num_variables() const override { return n_; }
  int num_constraints() const override { return m_; }
  void bounds(double* x_l, double* x_u, double* g_l, double* g_u) const override;
  void initial_point(double* x) const override;
  double objective(const double* x) override;
  void objective_gradient(const double* x, double* grad) override;
  void constraints(const double* x, double* g) override;
  const std::vector<int>& jacobian_rows() const override { return jac_rows_; }
  const std::vector<int>& jacobian_cols() const override { return jac_cols_; }
  void jacobian_values(const double* x, double* values) override;
  const std::vector<int>& hessian_rows() const override { return hess_rows_; }
  const std::vector<int>& hessian_cols() const override { return hess_cols_; }
  // By forward differences of the exact interval gradients (see the top).
  void hessian_values(const double* x, double sigma, const double* lambda, double* values) override;
  void typical_magnitudes(double& objective, std::vector<double>& x,
                          std::vector<double>& g) const override;

  int intervals() const { return K_; }
  int num_continuity_rows() const { return K_ * nz_; }
  int z_index(int k) const { return k * nw_; }        // k = 0..K
  int u_index(int k) const { return k * nw_ + nz_; }  // k = 0..K-1
  int tf_index() const { return free_tf_ ? n_ - 1 : -1; }
  double tf(const double* x) const { return free_tf_ ? x[n_ - 1] : tf_fixed_; }
  // The Jacobian as a dense m x n matrix (for tests and the costate estimate).
  Eigen::MatrixXd dense_jacobian(const double* x);
  // The state at the middle of interval k (Simpson's middle point), at x.
  Eigen::VectorXd midpoint_state(const double* x, int k);
  // The last integration that failed (a non-finite right-hand side, with its
  // time and quantity), whatever x; empty when none did.
  std::string describe_nonfinite(const double*) const override { return last_failure_; }

 private:
  // Per interval, z and its sensitivities (columns: z_k, u_k, then T_k = tf ds)
  // at the middle and the end.
  struct IntervalFlows {
    std::vector<Eigen::VectorXd> z_mid, z_end;
    std::vector<Eigen::MatrixXd> S_mid, S_end;
  };
  // Every interval's flow at x into f; false if an integration failed.
  bool integrate_intervals(const double* x, IntervalFlows& f);
  // The same at x into the cache, unless it holds x already.
  void integrate(const double* x);
  // d/d(z_k, u_k, T_k) of interval k's Simpson running cost, from its flows.
  Eigen::VectorXd interval_cost_gradient(const double* x, int k, const IntervalFlows& f) const;
  // G_k = d/d(z_k, u_k, T_k) of sigma J_k - lambda_k . z_end,k (T_k last, when
  // tf is free), from the flows at x.
  void interval_gradients(const double* x, const IntervalFlows& f, double sigma,
                          const double* lambda, std::vector<Eigen::VectorXd>& G) const;
  int hessian_slot(int r, int c) const;
  // Visits the Jacobian's entries in storage order; x = nullptr: structure only.
  template <class Emit>
  void jacobian_entries(const double* x, Emit&& emit);

  std::shared_ptr<const Ocp> ocp_;
  MultipleShootingOptions opt_;
  int nz_ = 0, nu_ = 0, nc_ = 0, nw_ = 0, K_ = 0, n_ = 0, m_ = 0;
  bool free_tf_ = true;
  double tf_fixed_ = 1.0, ds_ = 1.0;
  Eigen::VectorXd x0_, typ_;
  std::vector<int> jac_rows_, jac_cols_, hess_rows_, hess_cols_;
  std::map<std::pair<int, int>, int> hess_slot_;                // (row >= col) -> entry
  std::vector<std::unique_ptr<CvodesIntegrator>> integrators_;  // one per thread
  // The integration at `cached_x_`.
  Eigen::VectorXd cached_x_;
  bool cache_valid_ = false, cache_failed_ = false;
  IntervalFlows flows_;
  std::string last_failure_;  // the last failed integration, which interval and why
};

}  // namespace statlin
