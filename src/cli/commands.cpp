#include "cli/commands.hpp"
#include "cli/solution_files.hpp"

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "core/errors.hpp"
#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "direct/relaxation.hpp"
#include "direct/solution_output.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/outputs.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "ocp/relaxed_ocp.hpp"
#include "registry.hpp"
#include "shooting/indirect_solver.hpp"
#include "shooting/maximum_condition.hpp"

namespace statlin::cli {

namespace {

// A control file: header t,<control columns>, strictly increasing t from 0.
// Returns the piecewise-linear law on normalised time and tf.
std::pair<ControlLaw, double> read_control_file(const std::string& path, const Ocp& ocp) {
  const CsvTable table = read_csv(path);
  const auto expected = ocp.control_column_names();
  std::string want = "t";
  for (const auto& c : expected) want += "," + c;
  bool ok = table.header.size() == expected.size() + 1 && table.header[0] == "t";
  for (std::size_t i = 0; ok && i < expected.size(); ++i) ok = table.header[i + 1] == expected[i];
  if (!ok) throw InputError(path + ": header must be '" + want + "'");
  if (table.rows.size() < 2) throw InputError(path + ": needs at least two rows");
  const std::size_t K = table.rows.size();
  if (std::abs(table.rows[0][0]) > 0.0) throw InputError(path + ": the first time must be 0");
  for (std::size_t k = 1; k < K; ++k)
    if (!(table.rows[k][0] > table.rows[k - 1][0]))
      throw InputError(path + ":" + std::to_string(k + 2) + ": time grid is not increasing");
  const double tf = table.rows.back()[0];
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_linear;
  law.values.resize(ocp.nu(), static_cast<Eigen::Index>(K));
  for (std::size_t k = 0; k < K; ++k) {
    law.knots.push_back(table.rows[k][0] / tf);
    for (int i = 0; i < ocp.nu(); ++i)
      law.values(i, static_cast<Eigen::Index>(k)) = table.rows[k][i + 1];
  }
  law.knots.back() = 1.0;
  return {law, tf};
}

// The Monte Carlo options shared by `simulate` and `mc`.
struct MonteCarloArgs {
  long samples = 0;
  long long seed = 1;  // signed, so that a negative seed is an error rather than a wrap-around
  int threads = 1, steps = 10000, outputs = 201;
  long paths = 0;  // `mc --paths`: samples whose paths go to samples.csv
};

void add_monte_carlo_options(CLI::App* cmd, MonteCarloArgs& a, bool samples_required) {
  auto* samples =
      cmd->add_option("--samples", a.samples,
                      samples_required ? "Monte Carlo samples" : "Monte Carlo samples (0: none)");
  if (samples_required) samples->required();
  cmd->add_option("--seed", a.seed, "Monte Carlo seed (same seed, same numbers, any --threads)");
  cmd->add_option("--threads", a.threads, "Monte Carlo threads");
  cmd->add_option("--steps", a.steps, "Euler-Maruyama steps on [0, tf]");
  cmd->add_option("--outputs", a.outputs, "output times / moment snapshots (uniform in t)");
}

// Validated before anything is computed or written; `samples` = 0 means no Monte Carlo.
MonteCarloOptions monte_carlo_options(const MonteCarloArgs& a) {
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
  return options;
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

Action add_simulate_command(CLI::App& app) {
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
  return [a] {
    // Everything is validated before the output directory is touched.
    const MonteCarloOptions options = monte_carlo_options(a->mc);
    // The control file carries the exported (absolute) parametrisation.
    ProblemInstance problem = in_exported_form(load_problem(a->config, a->overrides));
    const Ocp& ocp = *problem.ocp;
    auto [law, tf] = read_control_file(a->control, ocp);

    CvodesIntegrator integrator(problem.ocp, IntegratorOptions{});
    const Trajectory sl =
        integrator.integrate(ocp.initial_state(), tf, law, uniform_grid(options.outputs));
    std::string mc_json_text, mc_errors_text;
    if (options.samples > 0) {
      const MonteCarloResult mc = run_monte_carlo(ocp, tf, law, options);
      const MomentErrors errors = compare_moments(ocp, mc, sl);
      nlohmann::json j = mc_json(ocp, mc, errors, sl);
      j["config"] = problem.config.to_json();
      mc_json_text = j.dump(2) + "\n";
      mc_errors_text = mc_errors_csv(ocp, mc, errors);
      std::cout << "state     SL std        MC std (95% CI)\n";
      const Eigen::VectorXd sl_std =
          ocp.covariance(sl.z.col(sl.z.cols() - 1).data()).diagonal().cwiseMax(0.0).cwiseSqrt();
      for (int i = 0; i < ocp.nx(); ++i)
        std::printf("%-8s %12.5g  %12.5g +- %.2g\n", ocp.data().state_names[i].c_str(), sl_std(i),
                    mc.final_std(i), mc.final_std_ci(i));
      std::printf("max relative error of the SL mean %.3g, covariance %.3g (%ld samples, %.2f s)\n",
                  errors.max_rel_err_mean, errors.max_rel_err_cov, options.samples, mc.wall_s);
    }
    ensure_directory(a->out);
    const std::filesystem::path dir(a->out);
    write_file_atomically((dir / "trajectory.csv").string(), trajectory_csv(ocp, sl));
    if (options.samples > 0) {
      write_file_atomically((dir / "mc.json").string(), mc_json_text);
      write_file_atomically((dir / "mc_errors.csv").string(), mc_errors_text);
    }
    return 0;
  };
}

Action add_solve_command(CLI::App& app) {
  struct Args {
    std::string config, method = "direct", scheme, init, out;
    int nodes = 0, max_iter = 3000, print_level = 0, arcs = 1, threads = 1;
    double max_wall = 600.0, tol = 1e-8;
    bool lbfgs = false, no_scaling = false, relaxed = false, fd_hessian = false;
    int chattering_pieces = 8, lbfgs_history = 6;
    std::vector<std::string> overrides, ipopt_options;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("solve", "solve the SL optimal control problem");
  cmd->add_option("config", a->config, "built-in problem name or TOML file")->required();
  cmd->add_option(
      "--method", a->method,
      "direct (collocation) | indirect (Pontryagin shooting, KINSOL) | multiple-shooting "
      "(CVODES + IPOPT) | single-shooting (CVODES + NLopt SLSQP)");
  cmd->add_option("--nodes", a->nodes,
                  "grid nodes (default: the config's `nodes`; 41 for shooting)");
  cmd->add_option(
      "--scheme", a->scheme,
      std::string(kSchemeNames) + " (default: the config's `scheme`, else trapezoidal)");
  cmd->add_option("--arcs", a->arcs, "indirect: shooting arcs K (1: single shooting)");
  cmd->add_option("--init", a->init, "start from a solution.json");
  cmd->add_option("--max-iter", a->max_iter, "NLP iteration limit");
  cmd->add_option("--max-wall", a->max_wall, "NLP time limit in seconds");
  cmd->add_option("--threads", a->threads,
                  "collocation: threads evaluating the NLP; multiple shooting: threads "
                  "integrating the intervals; indirect: threads integrating the arcs (the "
                  "same numbers for any count)");
  cmd->add_option("--tol", a->tol, "NLP tolerance");
  cmd->add_flag("--lbfgs", a->lbfgs,
                "L-BFGS Hessian approximation instead of the exact AD Hessian");
  cmd->add_flag("--fd-hessian", a->fd_hessian,
                "multiple shooting: the Lagrangian Hessian by forward differences of the exact "
                "sensitivity gradient instead of L-BFGS (one sensitivity integration per "
                "variable of an interval per iteration)");
  cmd->add_option("--lbfgs-history", a->lbfgs_history,
                  "L-BFGS (--lbfgs, and always for multiple shooting): correction pairs kept");
  cmd->add_flag("--no-scaling", a->no_scaling, "IPOPT's gradient-based scaling instead of ours");
  cmd->add_option("--print-level", a->print_level, "IPOPT print level (0-12)");
  cmd->add_option("--ipopt-option", a->ipopt_options,
                  "a further IPOPT option, name=value (repeatable; applied last)");
  cmd->add_flag("--relaxed", a->relaxed,
                "direct: the relaxed problem, controls (u_a, u_b, alpha) with the weighted "
                "dynamics of chattering between them (a diagnostic: --init takes an original "
                "solution)");
  cmd->add_option("--chattering-pieces", a->chattering_pieces,
                  "--relaxed: blocks per interval of the chattering control that checks the "
                  "relaxed solution on the original problem");
  cmd->add_option("--set", a->overrides, "override a config key: key=value");
  cmd->add_option("--out", a->out, "output directory")->required();
  return [a] {
    ProblemInstance problem = load_problem(a->config, a->overrides);
    // solution.json's config records the grid actually used.
    if (a->nodes > 0) problem.config.apply_override("nodes=" + std::to_string(a->nodes));
    const bool shooting = a->method == "multiple-shooting" || a->method == "single-shooting";
    const bool indirect = a->method == "indirect";
    if (a->method != "direct" && !shooting && !indirect)
      throw InputError(
          "--method '" + a->method +
          "' is not available (available: direct, indirect, multiple-shooting, single-shooting)");
    if (a->arcs < 1) throw InputError("--arcs must be at least 1");
    DirectOptions options;
    // Shooting integrates every interval with sensitivities: 40 intervals unless asked.
    // The indirect method without --init starts from a collocation on 41 nodes.
    options.nodes = a->nodes > 0             ? a->nodes
                    : (shooting || indirect) ? 41
                                             : static_cast<int>(problem.config.integer("nodes"));
    if (options.nodes < 3) throw InputError("--nodes must be at least 3");
    options.scheme = collocation_scheme(problem.config, a->scheme);
    if (a->threads < 1) throw InputError("--threads must be at least 1");
    options.threads = a->threads;
    if (a->max_iter < 0 || !(a->max_wall > 0) || !(a->tol > 0))
      throw InputError("--max-iter, --max-wall and --tol must be positive");
    options.ipopt.max_iter = a->max_iter;
    options.ipopt.max_wall_s = a->max_wall;
    options.ipopt.tol = a->tol;
    options.ipopt.exact_hessian = !a->lbfgs;
    if (a->lbfgs_history < 1) throw InputError("--lbfgs-history must be at least 1");
    if (a->fd_hessian && a->method != "multiple-shooting")
      throw InputError("--fd-hessian needs --method multiple-shooting");
    if (a->fd_hessian && a->lbfgs) throw InputError("--fd-hessian and --lbfgs exclude each other");
    options.ipopt.lbfgs_history = a->lbfgs_history;
    options.ipopt.user_scaling = !a->no_scaling;
    options.ipopt.print_level = a->print_level;
    options.ipopt.extra = a->ipopt_options;
    std::optional<InitialGuess> guess;
    std::optional<StoredSolution> stored_init;
    if (!a->init.empty()) {
      stored_init = read_solution(a->init);
      guess = start_guess(*stored_init, problem.entry.name, *problem.ocp, a->init);
    }
    std::shared_ptr<const RelaxedOcp> relaxed_ocp;
    if (a->relaxed) {
      if (a->method != "direct") throw InputError("--relaxed needs --method direct");
      if (a->chattering_pieces < 1) throw InputError("--chattering-pieces must be at least 1");
      // The relaxed law must be a held control to be realised by chattering.
      if (!a->scheme.empty() && options.scheme != Scheme::trapezoidal_hold)
        throw InputError("--relaxed needs --scheme trapezoidal-hold (its default)");
      options.scheme = Scheme::trapezoidal_hold;
      const auto relaxed = std::make_shared<const RelaxedOcp>(problem.ocp);
      if (guess) guess = relaxed_guess(*relaxed, *guess, options.nodes);
      problem.ocp = relaxed;
      relaxed_ocp = relaxed;
    }
    const InitialGuess* start = guess ? &*guess : nullptr;
    DirectSolution sol;
    nlohmann::json indirect_json;
    if (indirect) {
      IndirectGuess ig;
      std::string origin;
      if (stored_init && stored_init->costate0.size() == problem.ocp->nz()) {
        ig = indirect_guess(*stored_init, guess->u, a->init, a->arcs);
        origin = a->init;
      } else {
        if (stored_init)
          throw InputError(a->init + ": no costate0 to start the indirect method from");
        const DirectSolution direct = solve_collocation(problem.ocp, options, nullptr);
        if (!direct.summary.converged)
          throw SolverError(
              "the collocation that initialises the indirect method did not converge (" +
              direct.summary.termination + ")");
        ig = guess_from_direct(direct);
        origin = "collocation, " + std::to_string(options.nodes) + " nodes";
      }
      IndirectOptions io;
      io.shooting.arcs = a->arcs;
      io.shooting.threads = a->threads;
      io.newton.max_wall_s = a->max_wall;
      const IndirectSolution is = solve_indirect(problem.ocp, ig, io);
      sol = as_direct_solution(is);
      indirect_json = indirect_block(problem.ocp, is, origin, a->arcs);
    } else if (a->method == "direct") {
      sol = solve_collocation(problem.ocp, options, start);
    } else if (a->method == "multiple-shooting") {
      MultipleShootingOptions ms;
      ms.intervals = options.nodes - 1;
      ms.ipopt = options.ipopt;
      ms.difference_hessian = a->fd_hessian;
      ms.threads = a->threads;
      sol = solve_multiple_shooting(problem.ocp, ms, start);
    } else {
      sol = solve_single_shooting_nlopt(problem.ocp, options.nodes - 1, 1e-10, a->max_iter, start);
    }
    const std::filesystem::path dir(a->out);
    nlohmann::json extra;
    if (relaxed_ocp && sol.summary.converged) {
      // The relaxed optimum as a control of the original problem, integrated.
      // A check that fails is recorded; the solution is still written.
      try {
        const ChatteringCheck c = check_chattering(*relaxed_ocp, sol, a->chattering_pieces);
        extra["chattering"] = {{"pieces", c.pieces},
                               {"switches", c.switches},
                               {"mixed_intervals", c.mixed_intervals},
                               {"cost", cost_json(c.cost)},
                               {"final_mean", to_json_array(c.final_mean)},
                               {"target_miss", c.target_miss}};
        std::printf(
            "chattering check (%d pieces per interval, %d switches, %d intervals mixing "
            "two controls): cost %.10g, target missed by %.3g\n",
            c.pieces, c.switches, c.mixed_intervals, c.cost.total, c.target_miss);
      } catch (const std::exception& e) {
        extra["chattering"] = {{"error", e.what()}};
        std::cerr << "statlin: the chattering check failed: " << e.what() << "\n";
      }
    }
    write_solution_files(dir, problem, sol, indirect_json, extra);
    std::cout << sol.summary.report() << "\n";
    std::printf(
        "tf %.6g s, cost %.10g (fuel %.6g, terminal cov %.6g, running cov %.6g, regularization "
        "%.6g)\n",
        sol.tf, sol.cost.total, sol.cost.fuel, sol.cost.terminal_cov, sol.cost.running_cov,
        sol.cost.regularization);
    if (!sol.summary.converged) {
      std::cerr << "statlin: " << (indirect ? "the shooting" : "the NLP") << " did not converge ("
                << sol.summary.termination << "); diagnostics in "
                << (dir / "solution.json").string() << "\n";
      return 1;
    }
    return 0;
  };
}

Action add_mc_command(CLI::App& app) {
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
  return [a] {
    const MonteCarloOptions options = monte_carlo_options(a->mc);
    if (options.samples == 0) throw InputError("--samples must be at least 2");
    const MonteCarloFiles f = write_monte_carlo_files(a->solution, options, a->out);
    const Ocp& ocp = *f.problem.ocp;
    const MonteCarloResult& mc = f.result;
    const Trajectory& sl = f.sl;
    const Eigen::VectorXd sl_std =
        ocp.covariance(sl.z.col(sl.z.cols() - 1).data()).diagonal().cwiseMax(0.0).cwiseSqrt();
    std::cout << "state     SL std        MC std (95% CI)\n";
    for (int i = 0; i < ocp.nx(); ++i)
      std::printf("%-8s %12.5g  %12.5g +- %.2g\n", ocp.data().state_names[i].c_str(), sl_std(i),
                  mc.final_std(i), mc.final_std_ci(i));
    return 0;
  };
}

}  // namespace statlin::cli
