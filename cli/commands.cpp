#include "cli/commands.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>

#include "cli/interrupt.hpp"
#include "core/errors.hpp"
#include "io/control_file.hpp"
#include "io/solution_file.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "problems/registry.hpp"
#include "studies/simulate.hpp"
#include "studies/solution_files.hpp"
#include "studies/solve.hpp"
#include "studies/solve_arguments.hpp"

namespace statlin::cli {

namespace {

using MonteCarloArgs = MonteCarloArguments;

void add_monte_carlo_options(CLI::App* cmd, MonteCarloArgs& a, bool samples_required) {
  auto* samples =
      cmd->add_option("--samples", a.samples,
                      samples_required ? "Monte Carlo samples" : "Monte Carlo samples (0: none)");
  if (samples_required) samples->required();
  cmd->add_option("--seed", a.seed, "Monte Carlo seed (same seed, same numbers, any --threads)");
  cmd->add_option("--threads", a.threads,
                  "Monte Carlo threads (per process under mpirun; the same numbers for any count "
                  "of either)");
  cmd->add_option("--steps", a.steps, "Euler-Maruyama steps on [0, tf]");
  cmd->add_option("--outputs", a.outputs, "output times / moment snapshots (uniform in t)");
}

struct SolveArgs {
  std::string config, out;
  SolveArguments solve;
  std::vector<std::string> overrides;
};

// What `solve` prints: the solver's report, the cost split and, when it did
// not converge, where the diagnostics are.
void report_solve(const Solution& solution, const std::filesystem::path& dir) {
  const DirectSolution& sol = solution.solution;
  if (const auto& c = solution.chattering)
    std::printf(
        "chattering check (%d pieces per interval, %d switches, %d intervals mixing "
        "two controls): cost %.10g, target missed by %.3g\n",
        c->pieces, c->switches, c->mixed_intervals, c->cost.total, c->target_miss);
  if (!solution.chattering_error.empty())
    std::cerr << "statlin: the chattering check failed: " << solution.chattering_error << "\n";
  std::cout << sol.summary.report() << "\n";
  std::printf(
      "tf %.6g s, cost %.10g (fuel %.6g, terminal cov %.6g, running cov %.6g, regularization "
      "%.6g)\n",
      sol.tf, sol.cost.total, sol.cost.fuel, sol.cost.terminal_cov, sol.cost.running_cov,
      sol.cost.regularization);
  if (!sol.summary.converged)
    std::cerr << "statlin: " << (solution.indirect ? "the shooting" : "the NLP")
              << " did not converge (" << sol.summary.termination << ")"
              << (sol.summary.nonfinite.empty()
                      ? ""
                      : "; last non-finite evaluation: " + sol.summary.nonfinite)
              << "; diagnostics in " << (dir / "solution.json").string() << "\n";
}

// The final standard deviations, SL beside Monte Carlo with its 95% interval.
void print_final_std(const Ocp& ocp, const Trajectory& sl, const MonteCarloResult& mc) {
  const Eigen::VectorXd sl_std =
      ocp.covariance(sl.z.col(sl.z.cols() - 1).data()).diagonal().cwiseMax(0.0).cwiseSqrt();
  std::cout << "state     SL std        MC std (95% CI)\n";
  for (int i = 0; i < ocp.nx(); ++i)
    std::printf("%-8s %12.5g  %12.5g +- %.2g\n", ocp.data().state_names[i].c_str(), sl_std(i),
                mc.final_std(i), mc.final_std_ci(i));
}

}  // namespace

Action add_problems_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("problems",
                                 "list the built-in problems, their configs and continuable keys");
  auto name = std::make_shared<std::string>();
  cmd->add_option("name", *name, "print this problem's default config (TOML)");
  return [name] {
    if (!name->empty()) {
      std::cout << find_problem(*name).default_config;
      return 0;
    }
    for (const auto& e : problem_registry()) {
      std::cout << e.name << "\n  " << e.summary << "\n  continuable:";
      for (const auto& k : e.continuable) std::cout << " " << k;
      const Config c = Config::from_toml(e.default_config, e.name);
      std::cout << "\n  config keys:";
      for (const auto& k : c.keys()) std::cout << " " << k;
      std::cout << "\n  default config: statlin problems " << e.name << "\n";
    }
    return 0;
  };
}

Action add_simulate_command(CLI::App& app, const ProcessGroup& group) {
  struct Args {
    std::string config, control, out;
    MonteCarloArgs mc;
    std::vector<std::string> overrides;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "simulate", "integrate the SL moments under a control file, optionally with Monte Carlo");
  cmd->add_option("config", a->config, "built-in problem name or TOML file")->required();
  cmd->add_option("--control", a->control, "CSV with header t,<control names>")->required();
  add_monte_carlo_options(cmd, a->mc, /*samples_required=*/false);
  cmd->add_option("--set", a->overrides, "override a config key: key=value");
  cmd->add_option("--out", a->out, "output directory")->required();
  return [a, &group] {
    // Everything is validated before the output directory is touched.
    MonteCarloOptions options = monte_carlo_options(a->mc, interrupt_flag());
    options.group = group;
    // The control file carries the exported (absolute) parametrisation.
    const ProblemInstance problem = in_exported_form(load_problem(a->config, a->overrides));
    const ControlFile control = read_control_file(a->control, *problem.ocp);
    std::optional<Simulation> simulation;
    try {
      simulation = simulate(problem.ocp, control.law, control.tf, options);
      throw_if_interrupted();
    } catch (const Interrupted& e) {
      rethrow_interrupted(e, "nothing was written to " + a->out);
    }
    const Simulation& s = *simulation;
    if (group.rank != 0) return 0;
    if (s.mc) {
      print_final_std(*problem.ocp, s.sl, *s.mc);
      std::printf("max relative error of the SL mean %.3g, covariance %.3g (%ld samples, %.2f s)\n",
                  s.errors->max_rel_err_mean, s.errors->max_rel_err_cov, options.samples,
                  s.mc->wall_s);
    }
    write_simulation_files(a->out, problem, s);
    return 0;
  };
}

Action add_solve_command(CLI::App& app) {
  auto a = std::make_shared<SolveArgs>();
  auto* cmd = app.add_subcommand("solve", "solve the SL optimal control problem");
  cmd->add_option("config", a->config, "built-in problem name or TOML file")->required();
  cmd->add_option(
      "--method", a->solve.method,
      "direct (collocation) | indirect (Pontryagin shooting, KINSOL) | multiple-shooting "
      "(CVODES + IPOPT) | single-shooting (CVODES + NLopt SLSQP)");
  cmd->add_option("--nodes", a->solve.nodes,
                  "grid nodes (default: the config's `nodes`; 41 for shooting)");
  cmd->add_option(
      "--scheme", a->solve.scheme,
      std::string(kSchemeNames) + " (default: the config's `scheme`, else trapezoidal)");
  cmd->add_option_function<double>(
      "--mesh-tol", [a](const double& tol) { a->solve.mesh_tol = tol; },
      "direct: refine the mesh from --nodes uniform nodes until every interval's "
      "local error (CVODES against the next node, relative) is below this");
  cmd->add_option("--max-nodes", a->solve.max_nodes, "--mesh-tol: the largest mesh (default 2000)");
  cmd->add_option("--coarse-nodes", a->solve.coarse_nodes,
                  "--strategy global: the coarse grid of its first solve and escape rounds "
                  "(default 40)");
  cmd->add_option("--strategy", a->solve.strategy,
                  "direct: plain (one solve on --nodes) | refine (mesh refinement, --mesh-tol) | "
                  "global (coarse grid, then relaxation escape and needle rounds; default: the "
                  "config's `strategy`, else plain)");
  cmd->add_option("--arcs", a->solve.arcs,
                  "indirect: shooting arcs K (1: single shooting; default: the config's `arcs`, "
                  "else 1)")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()));
  cmd->add_option("--init", a->solve.init, "start from a solution.json");
  cmd->add_option("--max-iter", a->solve.max_iter, "NLP iteration limit");
  cmd->add_option("--max-wall", a->solve.max_wall, "NLP time limit in seconds");
  cmd->add_option("--threads", a->solve.threads,
                  "collocation: threads evaluating the NLP; multiple shooting: threads "
                  "integrating the intervals; indirect: threads integrating the arcs (the "
                  "same numbers for any count)");
  cmd->add_option("--tol", a->solve.tol, "NLP tolerance");
  cmd->add_flag("--lbfgs", a->solve.lbfgs,
                "L-BFGS Hessian approximation instead of the exact AD Hessian");
  cmd->add_flag("--fd-hessian", a->solve.fd_hessian,
                "multiple shooting: the Lagrangian Hessian by forward differences of the exact "
                "sensitivity gradient instead of L-BFGS (one sensitivity integration per "
                "variable of an interval per iteration)");
  cmd->add_option("--lbfgs-history", a->solve.lbfgs_history,
                  "L-BFGS (--lbfgs, and always for multiple shooting): correction pairs kept");
  cmd->add_flag("--no-scaling", a->solve.no_scaling,
                "IPOPT's gradient-based scaling instead of ours");
  cmd->add_option("--print-level", a->solve.print_level, "IPOPT print level (0-12)");
  cmd->add_option("--ipopt-option", a->solve.ipopt_options,
                  "a further IPOPT option, name=value (repeatable; applied last)");
  cmd->add_flag("--relaxed", a->solve.relaxed,
                "direct: the relaxed problem, controls (u_a, u_b, alpha) with the weighted "
                "dynamics of chattering between them (a diagnostic: --init takes an original "
                "solution)");
  cmd->add_option("--chattering-pieces", a->solve.chattering_pieces,
                  "--relaxed: blocks per interval of the chattering control that checks the "
                  "relaxed solution on the original problem");
  cmd->add_option("--set", a->overrides, "override a config key: key=value");
  cmd->add_option("--out", a->out, "output directory")->required();
  return [a] {
    ProblemInstance problem = load_problem(a->config, a->overrides);
    std::optional<Solution> solved;
    try {
      solved = solve_with_arguments(problem, a->solve, interrupt_flag());
      throw_if_interrupted();
    } catch (const Interrupted& e) {
      rethrow_interrupted(e, "nothing was written to " + a->out);
    }
    const Solution& solution = *solved;
    const std::filesystem::path dir(a->out);
    write_solution_files(dir, problem, solution);
    report_solve(solution, dir);
    return solution.converged() ? 0 : 1;
  };
}

Action add_mc_command(CLI::App& app, const ProcessGroup& group) {
  struct Args {
    std::string solution, out;
    MonteCarloArgs mc;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("mc", "Monte Carlo of a solution's control law on the true SDE");
  cmd->add_option("solution", a->solution, "solution.json")->required();
  add_monte_carlo_options(cmd, a->mc, /*samples_required=*/true);
  cmd->add_option("--paths", a->mc.paths,
                  "record the first K samples' states and control norm at every output time "
                  "in samples.csv (0..samples)");
  cmd->add_option("--out", a->out, "output directory")->required();
  return [a, &group] {
    MonteCarloOptions options = monte_carlo_options(a->mc, interrupt_flag());
    options.group = group;
    if (options.samples == 0) throw InputError("--samples must be at least 2");
    std::optional<MonteCarloStudy> result;
    try {
      result = monte_carlo(a->solution, options);
      throw_if_interrupted();
    } catch (const Interrupted& e) {
      rethrow_interrupted(e, "nothing was written to " + a->out);
    }
    const MonteCarloStudy& study = *result;
    if (group.rank != 0) return 0;
    write_monte_carlo_files(a->out, study);
    print_final_std(*study.problem.ocp, study.sl, study.result);
    return 0;
  };
}

}  // namespace statlin::cli
