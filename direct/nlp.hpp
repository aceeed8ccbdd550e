#pragma once
// A sparse NLP   min f(x)  s.t.  g_l <= g(x) <= g_u,  x_l <= x <= x_u,
// the shape every direct transcription hands to an NLP solver (IPOPT here).
// Sparse matrices are given as (row, col) triplet structures fixed at
// construction; the Hessian of the Lagrangian sigma f + lambda . g is the lower triangle.
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "solution/solution.hpp"

namespace statlin {

class NlpProblem {
 public:
  virtual ~NlpProblem() = default;
  virtual int num_variables() const = 0;
  virtual int num_constraints() const = 0;
  virtual void bounds(double* x_l, double* x_u, double* g_l, double* g_u) const = 0;
  virtual void initial_point(double* x) const = 0;
  virtual double objective(const double* x) = 0;
  virtual void objective_gradient(const double* x, double* grad) = 0;
  virtual void constraints(const double* x, double* g) = 0;
  virtual const std::vector<int>& jacobian_rows() const = 0;
  virtual const std::vector<int>& jacobian_cols() const = 0;
  virtual void jacobian_values(const double* x, double* values) = 0;
  virtual const std::vector<int>& hessian_rows() const = 0;
  virtual const std::vector<int>& hessian_cols() const = 0;
  virtual void hessian_values(const double* x, double sigma, const double* lambda,
                              double* values) = 0;
  // Typical magnitudes (IPOPT's user scaling divides by them); empty for none.
  virtual void typical_magnitudes(double& objective, std::vector<double>& x,
                                  std::vector<double>& g) const = 0;
  // Where the model is not finite at x, for the message of a failed solve:
  // e.g. "the right-hand side is not finite at t = 0.52 s: the derivative of
  // v"; empty when it is finite (or the problem cannot say).
  virtual std::string describe_nonfinite(const double* /*x*/) const { return {}; }
};

struct IpoptOptions {
  double tol = 1e-8;
  double constr_viol_tol = 1e-9;
  int max_iter = 3000;
  double max_wall_s = 600.0;
  bool exact_hessian = true;  // false: L-BFGS (an option only; see issue notes)
  int lbfgs_history = 6;      // L-BFGS pairs kept (IPOPT's limited_memory_max_history)
  bool user_scaling = true;   // false: IPOPT's own gradient-based scaling
  int print_level = 0;
  // MUMPS fill-reducing ordering (ICNTL(7)). Not MUMPS' automatic choice (7):
  // on the larger feedback NLPs (Problem 8 at 150 nodes) it picks METIS, and
  // METIS orderings (5) differ from run to run, so two identical solves took
  // 127, 136, 155 or 173 iterations. AMF (2) is repeatable bit for bit and was
  // the fastest of the repeatable ones there (134 iterations, against 151 for
  // AMD and 369 for QAMD). SCOTCH (3) is repeatable too since statlin runs it
  // on one thread (ipopt_solver.cpp), and its orderings factorize faster (IPOPT's
  // time per iteration 15-30% lower at 150 nodes, bench_direct), but it is not
  // the default: the other rounding led Problem 7 from its 40-node start to a
  // poor local minimum (cost 101729, tf 41.2 s, against 83143 and 28.7 s).
  int mumps_pivot_order = 2;
  // MUMPS' workspace over its own estimate, in percent. IPOPT's default (1000)
  // makes MUMPS allocate and clear eleven times the estimate at every
  // factorization: on Problem 7 at 150 nodes that was 1.9 s of a 6.8 s solve
  // (page faults and memset), for the same iterates bit for bit. IPOPT raises
  // it by itself and refactorises if MUMPS ever runs short.
  int mumps_mem_percent = 100;
  // IPOPT relaxes every bound by this factor (its default 1e-8) and projects
  // the result back; the collocation sets 0 for problems that declare
  // ProblemData::strict_control_bounds.
  double bound_relax_factor = 1e-8;
  // Start from this primal-dual point (IPOPT's warm_start_init_point, with
  // small bound pushes and barrier parameter) when its sizes match the NLP:
  // a neighbouring solution, e.g. the previous step of a continuation.
  std::optional<NlpPoint> warm_start;
  // Further IPOPT options as name=value, applied after the ones above (so they
  // win): for measurements and for options statlin has no key for. The type
  // (integer, number, string) is IPOPT's registered one; an unknown name or a
  // value of the wrong type is an InputError naming it.
  std::vector<std::string> extra;
  // Checked at every iteration: once set, the solve throws Interrupted.
  StopFlag stop = nullptr;
};

struct NlpResult {
  Eigen::VectorXd x, lambda, z_lower, z_upper, g;
  NlpPoint point() const { return {x, lambda, z_lower, z_upper}; }
  NlpSummary summary;
};

// Thread-safe: concurrent calls run one after the other (MUMPS is not
// thread-safe); summary.wall_s counts the solve, not the wait.
NlpResult solve_with_ipopt(NlpProblem& problem, const IpoptOptions& options);

}  // namespace statlin
