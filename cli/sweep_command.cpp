// `statlin sweep`: every point of a grid of config values solved (optionally
// continued along one key and checked by Monte Carlo), spread over the
// processes of an MPI job (studies/sweep.hpp), writing DIR/point-<k>/,
// DIR/sweep.json and DIR/sweep.csv.
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>

#include "cli/commands.hpp"
#include "cli/interrupt.hpp"
#include "core/errors.hpp"
#include "direct/collocation.hpp"
#include "studies/sweep.hpp"

namespace statlin::cli {

Action add_sweep_command(CLI::App& app, const ProcessGroup& group) {
  struct Args {
    SweepOptions options;
    std::vector<std::string> grid;
    std::string along;
  };
  auto a = std::make_shared<Args>();
  SweepOptions& o = a->options;
  auto* cmd = app.add_subcommand(
      "sweep", "solve every point of a grid of config values (over the ranks under mpirun)");
  cmd->add_option("config", o.config, "built-in problem name or TOML file");
  cmd->add_option("--grid", a->grid,
                  "key=v1,v2,... (repeatable: the Cartesian product, the last --grid varying "
                  "fastest); each value applied as --set key=value")
      ->allow_extra_args(false);  // one axis per --grid: CONFIG after it stays CONFIG
  cmd->add_option("--method", o.solve.method,
                  "direct | indirect | multiple-shooting | single-shooting (with --along: direct "
                  "or indirect)");
  cmd->add_option("--nodes", o.solve.nodes,
                  "grid nodes (default: the config's `nodes`; 41 for shooting)");
  cmd->add_option("--scheme", o.solve.scheme, std::string("collocation: ") + kSchemeNames);
  cmd->add_option("--arcs", o.solve.arcs,
                  "indirect: shooting arcs (default: the config's `arcs`, else 1)")
      ->check(CLI::Range(1, std::numeric_limits<int>::max()));
  cmd->add_option("--init", o.solve.init, "start every point from a solution.json");
  cmd->add_option("--max-iter", o.solve.max_iter, "NLP iteration limit of each solve");
  cmd->add_option("--max-wall", o.solve.max_wall, "time limit of each solve, s");
  cmd->add_option("--tol", o.solve.tol, "NLP tolerance");
  cmd->add_flag("--lbfgs", o.solve.lbfgs, "L-BFGS Hessian approximation");
  cmd->add_option("--threads", o.solve.threads,
                  "threads of each solve (per process under mpirun; the same numbers for any "
                  "count)");
  cmd->add_option("--along", a->along,
                  "key:from:to: from each point's solution at key = from, a continuation path "
                  "to key = to (a continuable key)");
  cmd->add_option("--mc-samples", o.mc_samples,
                  "Monte Carlo samples of each converged point's final solution (0: none)");
  cmd->add_option("--mc-seed", o.mc_seed, "Monte Carlo seed");
  cmd->add_option("--mc-threads", o.mc_threads, "Monte Carlo threads");
  cmd->add_option("--set", o.overrides, "override a config key for every point: key=value")
      ->allow_extra_args(false);
  cmd->add_option("--resume", o.resume,
                  "complete the interrupted sweep in DIR (its stored arguments; the complete "
                  "points are kept)");
  cmd->add_option("--out", o.out, "output directory (with --resume: the same DIR by default)");
  return [a, &group] {
    SweepOptions options = a->options;
    options.group = group;
    if (options.resume.empty()) {
      for (const auto& g : a->grid) options.grid.push_back(parse_grid_axis(g));
      if (!a->along.empty()) parse_along(a->along, options);
    }
    options.stop = interrupt_flag();
    const std::string dir = options.resume.empty() ? options.out : options.resume;
    std::optional<SweepSummary> swept;
    try {
      swept = run_sweep(options);
    } catch (const Interrupted& e) {
      rethrow_interrupted(
          e, "the complete points are in " + dir + "; resume with: statlin sweep --resume " + dir);
    }
    const SweepSummary& s = *swept;
    long converged = 0;
    for (const auto& r : s.rows) converged += r.status == "converged" ? 1 : 0;
    if (group.rank != 0) return converged == static_cast<long>(s.rows.size()) ? 0 : 1;
    std::printf("%zu points: %ld converged, %zu not (sweep.csv in %s)\n", s.rows.size(), converged,
                s.rows.size() - static_cast<std::size_t>(converged), s.dir.string().c_str());
    for (const auto& r : s.rows)
      if (r.status != "converged")
        std::printf("point %ld: %s: %s\n", r.index, r.status.c_str(), r.reason.c_str());
    return converged == static_cast<long>(s.rows.size()) ? 0 : 1;
  };
}

}  // namespace statlin::cli
