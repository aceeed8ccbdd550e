// `statlin continue`: follow a solution along one continuable config key
// (studies/continue_path.hpp), writing DIR/path.csv, DIR/path.log,
// DIR/continuation.json and each accepted step's solution as DIR/step-<k>/.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "cli/commands.hpp"
#include "cli/interrupt.hpp"
#include "core/errors.hpp"
#include "direct/collocation.hpp"
#include "studies/continue_path.hpp"

namespace statlin::cli {

namespace {

// --resume DIR: the stored arguments, in DIR; the budget is this run's (the
// defaults, or what this command line says), not the interrupted run's.
ContinuePathOptions resumed(const ContinuePathOptions& given, const CLI::App& cmd) {
  namespace fs = std::filesystem;
  ContinuePathOptions args = stored_arguments(given.resume, given);
  if (!given.out.empty() && fs::absolute(given.out) != fs::absolute(given.resume))
    throw InputError("--resume continues in its own directory; drop --out or give the same");
  args.out = given.resume;
  const ContinuePathOptions defaults;
  args.max_steps = cmd.count("--max-steps") > 0 ? given.max_steps : defaults.max_steps;
  args.max_wall = cmd.count("--max-wall") > 0 ? given.max_wall : defaults.max_wall;
  if (cmd.count("--threads") > 0) args.threads = given.threads;
  return args;
}

// On a terminal: one line that the next step overwrites.
PathProgress terminal_progress(const std::string& param) {
  if (isatty(fileno(stderr)) == 0) return {};
  const auto t0 = std::chrono::steady_clock::now();
  return [param, t0](const PathStep& s, double done) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double left = done > 1e-3 ? elapsed * (1 - done) / done : std::nan("");
    std::fprintf(stderr, "\rstep %d  %s = %-12.6g residual %-10.3g %s  ~%.0f s left   ", s.step,
                 param.c_str(), s.value, s.residual, s.accepted ? "accepted" : "rejected", left);
    std::fflush(stderr);
  };
}

}  // namespace

Action add_continue_command(CLI::App& app) {
  auto a = std::make_shared<ContinuePathOptions>();
  auto* cmd = app.add_subcommand("continue", "follow a solution along a continuable config key");
  cmd->add_option("config", a->config, "built-in problem name or TOML file");
  cmd->add_option("--param", a->param, "the config key to continue (see `statlin problems`)");
  cmd->add_option("--from", a->from, "start value");
  cmd->add_option("--to", a->to, "end value");
  cmd->add_option("--method", a->method, "indirect (shooting Newton) | direct (collocation)");
  cmd->add_option("--init", a->init, "start from a solution.json (indirect: its costate0)");
  cmd->add_option("--max-steps", a->max_steps, "attempted steps, accepted or not");
  cmd->add_option("--predictor", a->predictor,
                  "auto | constant | secant | tangent (indirect: -S_Y^-1 S_theta)");
  cmd->add_option("--steps", a->steps,
                  "auto | linear | geometric (steps in log theta; auto: geometric when from and "
                  "to are > 0 and differ by 10x or more)");
  cmd->add_flag("--arclength", a->arclength,
                "pseudo-arclength with a turning-point monitor (indirect)");
  cmd->add_option("--first-step", a->first_step, "first step (in theta, or log theta)");
  cmd->add_option("--min-step", a->min_step, "smallest step before the path gives up");
  cmd->add_option("--max-step", a->max_step, "largest step");
  cmd->add_option("--nodes", a->nodes,
                  "direct: grid nodes (default: the config's; 41 to start "
                  "the indirect method)");
  cmd->add_option("--scheme", a->scheme, std::string("direct: ") + kSchemeNames);
  cmd->add_option("--arcs", a->arcs, "indirect: shooting arcs");
  cmd->add_option("--threads", a->threads,
                  "indirect: threads integrating the arcs (the same numbers for any count)");
  cmd->add_option("--mc-samples", a->mc_samples,
                  "Monte Carlo samples on every accepted step (0: none)");
  cmd->add_option("--mc-seed", a->mc_seed, "Monte Carlo seed");
  cmd->add_option("--mc-threads", a->mc_threads, "Monte Carlo threads");
  cmd->add_option("--max-wall", a->max_wall, "wall-time limit of the whole path, s");
  cmd->add_option("--set", a->overrides, "override a config key: key=value");
  cmd->add_option("--resume", a->resume,
                  "continue the interrupted path in DIR from its last accepted step");
  cmd->add_option("--out", a->out, "output directory (with --resume: the same DIR by default)");
  return [a, cmd] {
    ContinuePathOptions args = a->resume.empty() ? *a : resumed(*a, *cmd);
    args.stop = interrupt_flag();
    const PathProgress progress = terminal_progress(args.param);
    std::optional<ContinuePathSummary> path;
    try {
      path = continue_path(args, progress);
    } catch (const Interrupted& e) {
      if (progress) std::fprintf(stderr, "\n");
      if (!std::filesystem::exists(std::filesystem::path(args.out) / "path.csv"))
        rethrow_interrupted(e, "no step was accepted; run the command again");
      rethrow_interrupted(e, "the accepted steps are in " + args.out +
                                 "; resume with: statlin continue --resume " + args.out);
    }
    const ContinuePathSummary& summary = *path;
    if (progress) std::fprintf(stderr, "\n");
    const ContinuationResult& r = summary.result;
    std::printf("%s from %g to %g: %d steps accepted, %d rejected, %.3g s; %s\n",
                args.param.c_str(), args.from, args.to, r.accepted, r.rejected, r.wall_s,
                r.reason.c_str());
    for (const auto& e : r.events) std::printf("event: %s\n", e.c_str());
    if (!r.completed) {
      std::cerr << "statlin: the path stopped: " << r.reason << "; path.csv and the last good "
                << "solution are in " << args.out << "\n";
      return 1;
    }
    return 0;
  };
}

}  // namespace statlin::cli
