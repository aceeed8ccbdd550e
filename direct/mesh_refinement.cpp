#include "direct/mesh_refinement.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"

namespace statlin {

namespace {

// The trapezoid's local error on a smooth interval is O(h^3); across a jump of
// the control it is O(h).
constexpr double kLocalErrorOrder = 3.0;

// CVODES well below any tolerance the refinement is asked for.
IntegratorOptions error_estimate_integrator() {
  IntegratorOptions o;
  o.rtol = 1e-11;
  o.atol = 1e-11;
  return o;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

std::vector<double> interval_errors(std::shared_ptr<const Ocp> ocp,
                                    const DirectSolution& solution) {
  const auto N = static_cast<int>(solution.s.size());
  const Eigen::VectorXd scale =
      solution.z.cwiseAbs().rowwise().maxCoeff().cwiseMax(Eigen::VectorXd::Ones(ocp->nz()));
  const bool held = solution.control_interpolation == Interpolation::piecewise_constant;
  CvodesIntegrator integrator(ocp, error_estimate_integrator());
  std::vector<double> errors(static_cast<std::size_t>(std::max(N - 1, 0)));
  for (int k = 0; k + 1 < N; ++k) {
    // Interval k on its own normalised time [0, 1]: the dynamics are
    // autonomous, so starting the clock at the interval's start changes nothing.
    ControlLaw law;
    law.knots = {0.0, 1.0};
    law.interpolation = held ? Interpolation::piecewise_constant : Interpolation::piecewise_linear;
    law.values =
        held ? Eigen::MatrixXd(solution.u.col(k)) : Eigen::MatrixXd(solution.u.middleCols(k, 2));
    const double length = solution.tf * (solution.s[k + 1] - solution.s[k]);
    const Trajectory end = integrator.integrate(solution.z.col(k), length, law, {1.0});
    errors[k] = ((end.z.col(0) - solution.z.col(k + 1)).cwiseAbs().cwiseQuotient(scale)).maxCoeff();
  }
  return errors;
}

std::vector<double> refined_mesh(const std::vector<double>& mesh, const std::vector<double>& errors,
                                 const std::vector<double>& orders, double tolerance,
                                 int max_pieces) {
  std::vector<double> out{mesh.front()};
  for (std::size_t k = 0; k + 1 < mesh.size(); ++k) {
    int pieces = 1;
    if (!(errors[k] <= tolerance)) {  // NaN cuts too
      const double ratio = std::pow(errors[k] / tolerance, 1.0 / orders[k]);
      pieces =
          std::isfinite(ratio)
              ? static_cast<int>(std::clamp(std::ceil(ratio), 2.0, static_cast<double>(max_pieces)))
              : max_pieces;
    }
    const double a = mesh[k], h = mesh[k + 1] - mesh[k];
    for (int j = 1; j < pieces; ++j) out.push_back(a + h * j / pieces);
    out.push_back(mesh[k + 1]);
  }
  return out;
}

RefinedSolution solve_collocation_refined(std::shared_ptr<const Ocp> ocp,
                                          const DirectOptions& options,
                                          const MeshRefinementOptions& refinement,
                                          const InitialGuess* guess) {
  if (!(refinement.tolerance > 0) || !std::isfinite(refinement.tolerance))
    throw InputError("--mesh-tol must be a positive number");
  if (options.scheme == Scheme::hermite_simpson)
    throw InputError("mesh refinement works with the trapezoidal schemes, not hermite-simpson");
  DirectOptions pass = options;
  if (pass.mesh.empty()) pass.mesh = uniform_grid(options.nodes);
  if (static_cast<int>(pass.mesh.size()) > refinement.max_nodes)
    throw InputError("--max-nodes (" + std::to_string(refinement.max_nodes) +
                     ") is below the coarse mesh's " + std::to_string(pass.mesh.size()) + " nodes");
  RefinedSolution r;
  r.mesh.tolerance = refinement.tolerance;
  InitialGuess start;
  const InitialGuess* from = guess;
  for (int n = 0;; ++n) {
    const auto t0 = std::chrono::steady_clock::now();
    DirectSolution sol = solve_collocation(ocp, pass, from);
    const std::vector<double> errors = interval_errors(ocp, sol);
    MeshPass p;
    p.nodes = static_cast<int>(sol.s.size());
    p.max_error = *std::max_element(errors.begin(), errors.end());
    p.cost = sol.cost.total;
    p.iterations = sol.summary.iterations;
    p.wall_s = seconds_since(t0);
    p.termination = sol.summary.termination;
    r.mesh.passes.push_back(p);
    r.solution = std::move(sol);
    if (!r.solution.summary.converged) {
      r.mesh.reason = "the NLP of pass " + std::to_string(n + 1) + " (" + std::to_string(p.nodes) +
                      " nodes) did not converge";
      break;
    }
    if (p.max_error <= refinement.tolerance) {
      r.mesh.converged = true;
      break;
    }
    // Every interval is cut as if smooth: across a switch the error is O(h)
    // and halves per cut, so a switch is bracketed over several passes while
    // the rest of the mesh keeps up; cutting switches much finer at once lets
    // the NLP move a switch onto the coarse part and into another minimum.
    const std::vector<double> orders(errors.size(), kLocalErrorOrder);
    std::vector<double> next =
        refined_mesh(pass.mesh, errors, orders, refinement.tolerance, refinement.max_pieces);
    std::ostringstream why;
    why << "the largest interval error is " << p.max_error << " on " << p.nodes
        << " nodes, above --mesh-tol " << refinement.tolerance;
    if (static_cast<int>(next.size()) > refinement.max_nodes) {
      r.mesh.reason = why.str() + ", and the next mesh (" + std::to_string(next.size()) +
                      " nodes) would exceed --max-nodes " + std::to_string(refinement.max_nodes);
      break;
    }
    if (n + 1 >= refinement.max_passes) {
      r.mesh.reason = why.str() + " after " + std::to_string(n + 1) + " passes";
      break;
    }
    pass.mesh = std::move(next);
    pass.warm_start.reset();  // the previous point has another size
    start = initial_guess_from(r.solution);
    from = &start;
  }
  return r;
}

}  // namespace statlin
