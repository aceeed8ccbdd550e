#include "studies/solve.hpp"

#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "core/errors.hpp"
#include "ocp/relaxed_ocp.hpp"

namespace statlin {

namespace {

constexpr std::array<std::pair<Method, const char*>, 4> kMethods = {{
    {Method::direct, "direct"},
    {Method::indirect, "indirect"},
    {Method::multiple_shooting, "multiple-shooting"},
    {Method::single_shooting, "single-shooting"},
}};

Solution solve_indirectly(std::shared_ptr<const Ocp> ocp, const SolveOptions& options,
                          const SolveStart& start) {
  Solution out;
  IndirectGuess guess;
  if (start.indirect) {
    guess = *start.indirect;
    out.initialisation = start.origin;
  } else {
    const DirectSolution direct =
        solve_collocation(ocp, options.direct, start.guess ? &*start.guess : nullptr);
    if (!direct.summary.converged)
      throw SolverError("the collocation that initialises the indirect method did not converge (" +
                        direct.summary.termination + ")" +
                        (direct.summary.nonfinite.empty()
                             ? std::string()
                             : "; last non-finite evaluation: " + direct.summary.nonfinite));
    guess = guess_from_direct(direct);
    out.initialisation = "collocation, " + std::to_string(options.direct.nodes) + " nodes";
  }
  out.indirect = solve_indirect(ocp, guess, options.indirect);
  out.solution = as_direct_solution(*out.indirect);
  out.arcs = options.indirect.shooting.arcs;
  return out;
}

// The relaxed optimum as a control of the original problem, integrated. A
// check that fails is recorded; the solution stands.
void check_relaxed(const RelaxedOcp& relaxed, int pieces, Solution& out) {
  try {
    out.chattering = check_chattering(relaxed, out.solution, pieces);
  } catch (const std::exception& e) {
    out.chattering_error = e.what();
  }
}

}  // namespace

std::optional<Method> method_from_name(const std::string& name) {
  for (const auto& [method, text] : kMethods)
    if (name == text) return method;
  return std::nullopt;
}

std::string method_name(Method method) {
  for (const auto& [m, text] : kMethods)
    if (m == method) return text;
  throw std::logic_error("method_name: unknown method");
}

void validate(const SolveOptions& options) {
  if (options.direct.nodes < 3) throw InputError("--nodes must be at least 3");
  if (options.difference_hessian && options.method != Method::multiple_shooting)
    throw InputError("--fd-hessian needs --method multiple-shooting");
  if (options.difference_hessian && !options.direct.ipopt.exact_hessian)
    throw InputError("--fd-hessian and --lbfgs exclude each other");
  if (options.indirect.shooting.arcs < 1) throw InputError("--arcs must be at least 1");
  if (options.relaxed && options.method != Method::direct)
    throw InputError("--relaxed needs --method direct");
  if (options.relaxed && options.chattering_pieces < 1)
    throw InputError("--chattering-pieces must be at least 1");
  // The relaxed law must be a held control to be realised by chattering.
  if (options.relaxed && options.direct.scheme != Scheme::trapezoidal_hold)
    throw InputError("--relaxed needs --scheme trapezoidal-hold (its default)");
  if (const auto& r = options.refinement) {
    if (!(r->tolerance > 0) || !std::isfinite(r->tolerance))
      throw InputError("--mesh-tol must be a positive number");
    if (options.method != Method::direct || options.relaxed)
      throw InputError("--mesh-tol needs --method direct (without --relaxed)");
    if (options.direct.scheme == Scheme::hermite_simpson)
      throw InputError("--mesh-tol needs a trapezoidal --scheme (trapezoidal or trapezoidal-hold)");
    if (r->max_nodes < options.direct.nodes)
      throw InputError("--max-nodes (" + std::to_string(r->max_nodes) +
                       ") is below the coarse mesh's " + std::to_string(options.direct.nodes) +
                       " nodes");
  }
}

Solution solve(std::shared_ptr<const Ocp> ocp, const SolveOptions& options,
               const SolveStart& start) {
  validate(options);
  const InitialGuess* guess = start.guess ? &*start.guess : nullptr;
  Solution out;
  switch (options.method) {
    case Method::indirect:
      out = solve_indirectly(ocp, options, start);
      break;
    case Method::direct:
      if (options.relaxed) {
        const auto relaxed = std::make_shared<const RelaxedOcp>(ocp);
        std::optional<InitialGuess> relaxed_start;
        if (guess) relaxed_start = relaxed_guess(*relaxed, *guess, options.direct.nodes);
        ocp = relaxed;
        out.solution =
            solve_collocation(ocp, options.direct, relaxed_start ? &*relaxed_start : nullptr);
        if (out.solution.summary.converged) check_relaxed(*relaxed, options.chattering_pieces, out);
      } else if (options.refinement) {
        RefinedSolution refined =
            solve_collocation_refined(ocp, options.direct, *options.refinement, guess);
        out.solution = std::move(refined.solution);
        out.mesh = std::move(refined.mesh);
        if (!out.mesh->converged) {
          // The best solution is written, and the run says why it is not the answer.
          out.solution.summary.converged = false;
          out.solution.summary.termination += "; mesh refinement: " + out.mesh->reason;
        }
      } else {
        out.solution = solve_collocation(ocp, options.direct, guess);
      }
      break;
    case Method::multiple_shooting: {
      // Without a start, the held collocation on the same nodes: the control
      // multiple shooting holds on each interval, at the price of one NLP
      // without sensitivities (cold from the problem's guess, Problem 5's
      // multiple shooting stopped at Solved_To_Acceptable_Level, dual
      // infeasibility 48, after 69 iterations; from the held collocation it
      // converges in 40).
      std::optional<InitialGuess> from_collocation;
      if (guess == nullptr) {
        DirectOptions held = options.direct;
        held.scheme = Scheme::trapezoidal_hold;
        held.mesh.clear();
        const DirectSolution start_solution = solve_collocation(ocp, held);
        if (!start_solution.summary.converged)
          throw SolverError(
              "the held collocation that initialises multiple shooting did not converge (" +
              start_solution.summary.termination + ")" +
              (start_solution.summary.nonfinite.empty()
                   ? std::string()
                   : "; last non-finite evaluation: " + start_solution.summary.nonfinite));
        from_collocation = initial_guess_from(start_solution);
        guess = &*from_collocation;
        out.initialisation = "held collocation, " + std::to_string(options.direct.nodes) + " nodes";
      }
      MultipleShootingOptions ms;
      ms.intervals = options.direct.nodes - 1;
      ms.ipopt = options.direct.ipopt;
      ms.difference_hessian = options.difference_hessian;
      ms.threads = options.direct.threads;
      out.solution = solve_multiple_shooting(ocp, ms, guess);
      break;
    }
    case Method::single_shooting:
      out.solution =
          solve_single_shooting_nlopt(ocp, options.direct.nodes - 1, options.single_shooting_tol,
                                      options.direct.ipopt.max_iter, guess);
      break;
  }
  out.ocp = std::move(ocp);
  out.method = options.method;
  return out;
}

}  // namespace statlin
