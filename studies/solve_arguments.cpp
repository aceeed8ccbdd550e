#include "studies/solve_arguments.hpp"

#include "core/errors.hpp"
#include "io/solution_file.hpp"
#include "studies/solution_files.hpp"

namespace statlin {

SolveOptions solve_options(const SolveArguments& a, const Config& config, StopFlag stop) {
  SolveOptions o;
  const auto method = method_from_name(a.method);
  if (!method)
    throw InputError("--method '" + a.method + "' is not available (available: " + kMethodNames +
                     ")");
  o.method = *method;
  const bool shooting = o.method != Method::direct;
  // Shooting integrates every interval with sensitivities: 40 intervals unless asked.
  // The indirect method without --init starts from a collocation on 41 nodes,
  // or from its config's strategy on the config's grid (solve_with_arguments).
  o.direct.nodes = a.nodes > 0 ? a.nodes
                   : shooting  ? 41
                               : static_cast<int>(config.integer("nodes"));
  o.direct.scheme = collocation_scheme(config, a.scheme);
  if (a.threads < 1) throw InputError("--threads must be at least 1");
  o.direct.threads = a.threads;
  if (a.max_iter < 0 || !(a.max_wall > 0) || !(a.tol > 0))
    throw InputError("--max-iter, --max-wall and --tol must be positive");
  IpoptOptions& ipopt = o.direct.ipopt;
  ipopt.max_iter = a.max_iter;
  ipopt.max_wall_s = a.max_wall;
  ipopt.tol = a.tol;
  ipopt.exact_hessian = !a.lbfgs;
  if (a.lbfgs_history < 1) throw InputError("--lbfgs-history must be at least 1");
  o.difference_hessian = a.fd_hessian;
  ipopt.lbfgs_history = a.lbfgs_history;
  ipopt.user_scaling = !a.no_scaling;
  ipopt.print_level = a.print_level;
  ipopt.extra = a.ipopt_options;
  ipopt.stop = stop;
  o.indirect.shooting.arcs = shooting_arcs(a, config);
  o.indirect.shooting.threads = a.threads;
  o.indirect.newton.max_wall_s = a.max_wall;
  o.indirect.newton.stop = stop;
  o.relaxed = a.relaxed;
  if (o.method == Method::direct && solve_strategy(a, config, o.method) == Strategy::refine) {
    MeshRefinementOptions r;
    if (a.mesh_tol) r.tolerance = *a.mesh_tol;
    r.max_nodes = a.max_nodes;
    o.refinement = r;
  }
  o.chattering_pieces = a.chattering_pieces;
  // The relaxed solve holds the control on each interval unless --scheme says otherwise
  // (which validate refuses).
  if (a.relaxed && a.scheme.empty()) o.direct.scheme = Scheme::trapezoidal_hold;
  validate(o);  // before --init is read or anything is written
  return o;
}

Strategy solve_strategy(const SolveArguments& a, const Config& config, Method method) {
  const Strategy configured = configured_strategy(config);  // a bad config value is an error
  if (a.coarse_nodes < 3) throw InputError("--coarse-nodes must be at least 3");
  if (!a.strategy.empty()) {
    const auto s = strategy_from_name(a.strategy);
    if (!s) throw InputError("--strategy '" + a.strategy + "' is not one of " + kStrategyNames);
    if (a.mesh_tol && *s != Strategy::refine)
      throw InputError("--mesh-tol needs --strategy refine (or no --strategy)");
    if (*s != Strategy::plain && method != Method::direct &&
        !(method == Method::indirect && a.init.empty()))
      throw InputError("--strategy " + a.strategy +
                       " needs --method direct (or indirect without --init: its start)");
    return *s;
  }
  if (a.mesh_tol && method != Method::direct)
    throw InputError("--mesh-tol needs --method direct (without --relaxed)");
  if (a.mesh_tol) return Strategy::refine;
  // The config's strategy is the default of a direct solve from the problem's
  // guess on its own grid: --nodes fixes the mesh and --init gives the start,
  // so either asks for one solve; the shooting methods and the relaxed problem
  // are solved as they are.
  if (method == Method::indirect && a.init.empty() && a.nodes <= 0) return configured;
  if (method != Method::direct || a.relaxed || a.nodes > 0 || !a.init.empty())
    return Strategy::plain;
  return configured;
}

int shooting_arcs(const SolveArguments& a, const Config& config) {
  if (a.arcs < 0) throw InputError("--arcs must be at least 1");
  if (a.arcs > 0) return a.arcs;
  if (!config.has("arcs")) return 1;
  const long arcs = config.integer("arcs");
  if (arcs < 1) throw InputError("arcs: the config's shooting arcs must be at least 1");
  return static_cast<int>(arcs);
}

namespace {

// `solve --method indirect` without --init on a problem whose strategy is not
// plain: the indirect method starts from what `solve` gives (the strategy's
// collocation on the config's grid), as a user's two commands would.
SolveStart indirect_start_by_strategy(const ProblemInstance& problem, Strategy strategy,
                                      const SolveArguments& arguments,
                                      const SolveOptions& options) {
  SolveOptions direct = options;
  direct.method = Method::direct;
  direct.direct.nodes = static_cast<int>(problem.config.integer("nodes"));
  if (strategy == Strategy::refine) {
    MeshRefinementOptions r;
    if (arguments.mesh_tol) r.tolerance = *arguments.mesh_tol;
    r.max_nodes = arguments.max_nodes;
    direct.refinement = r;
  }
  GlobalStrategyOptions global;
  global.coarse_nodes = arguments.coarse_nodes;
  const Solution start = solve_with_strategy(problem, strategy, direct, {}, global);
  if (!start.converged())
    throw SolverError("the collocation (--strategy " + strategy_name(strategy) +
                      ") that initialises the indirect method did not converge (" +
                      start.solution.summary.termination + ")");
  SolveStart s;
  s.indirect = guess_from_direct(start.solution);
  s.origin = "collocation by the " + strategy_name(strategy) + " strategy, " +
             std::to_string(start.solution.s.size()) + " nodes (stage " + start.strategy->kept +
             ", cost " + std::to_string(start.solution.cost.total) + ")";
  return s;
}

}  // namespace

SolveStart solve_start(const SolveArguments& a, const ProblemInstance& problem, Method method) {
  SolveStart start;
  if (a.init.empty()) return start;
  const StoredSolution stored = read_solution(a.init);
  start.guess = start_guess(stored, problem.entry.name, *problem.ocp, a.init);
  if (method == Method::indirect) {
    if (stored.costate0.size() != problem.ocp->nz())
      throw InputError(a.init + ": no costate0 to start the indirect method from");
    start.indirect =
        indirect_guess(stored, start.guess->u, a.init, shooting_arcs(a, problem.config));
    start.origin = a.init;
  }
  return start;
}

Solution solve_with_arguments(ProblemInstance& problem, const SolveArguments& arguments,
                              StopFlag stop) {
  // solution.json's config records the grid actually used.
  if (arguments.nodes > 0)
    problem.config.apply_override("nodes=" + std::to_string(arguments.nodes));
  const SolveOptions options = solve_options(arguments, problem.config, stop);
  const Strategy strategy = solve_strategy(arguments, problem.config, options.method);
  if (options.method == Method::indirect) {
    const SolveStart start = strategy != Strategy::plain
                                 ? indirect_start_by_strategy(problem, strategy, arguments, options)
                                 : solve_start(arguments, problem, options.method);
    return solve_with_strategy(problem, Strategy::plain, options, start);
  }
  GlobalStrategyOptions global;
  global.coarse_nodes = arguments.coarse_nodes;
  const SolveStart start = solve_start(arguments, problem, options.method);
  return solve_with_strategy(problem, strategy, options, start, global);
}

MonteCarloOptions monte_carlo_options(const MonteCarloArguments& a, StopFlag stop) {
  if (a.samples < 0) throw InputError("--samples must not be negative");
  if (a.seed < 0) throw InputError("--seed must not be negative");
  MonteCarloOptions options;
  options.samples = a.samples == 0 ? 2 : a.samples;  // validate the rest even without sampling
  options.seed = static_cast<std::uint64_t>(a.seed);
  options.threads = a.threads;
  options.steps = a.steps;
  options.outputs = a.outputs;
  if (a.paths < 0 || (a.samples > 0 && a.paths > a.samples))
    throw InputError("--paths must be between 0 and --samples (" + std::to_string(a.samples) + ")");
  options.paths = a.samples > 0 ? a.paths : 0;
  validate(options);
  options.samples = a.samples;
  options.stop = stop;
  return options;
}

}  // namespace statlin
