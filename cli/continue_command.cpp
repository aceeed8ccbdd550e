// `statlin continue`: follow a solution along one continuable config key
// (continuation/continuation.hpp), writing DIR/path.csv, DIR/path.log and each
// accepted step's solution as DIR/step-<k>/ (DESIGN.md §4).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "cli/commands.hpp"
#include "continuation/continuation.hpp"
#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/outputs.hpp"
#include "io/solution_file.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "problems/registry.hpp"
#include "studies/simulate.hpp"
#include "studies/solution_files.hpp"

namespace statlin::cli {

namespace {

struct ContinueArgs {
  std::string config, param, method = "indirect", init, out, resume;
  std::string predictor = "auto", steps = "auto", scheme;
  double from = std::nan(""), to = std::nan("");
  int max_steps = 200, nodes = 0, arcs = 1;
  double first_step = 0, min_step = 0, max_step = 0, max_wall = 3600;
  bool arclength = false;
  long mc_samples = 0;
  long long mc_seed = 1;
  int mc_threads = 1;
  std::vector<std::string> overrides;
  int threads = 1;  // indirect: shooting arcs at once (not in the macro below: see arguments_json)
};

// continuation.json's "arguments", read back by --resume (not `out`, `resume`: the
// resumed run keeps its own).
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ContinueArgs, config, param, method, init, predictor, steps,
                                   scheme, from, to, max_steps, nodes, arcs, first_step, min_step,
                                   max_step, max_wall, arclength, mc_samples, mc_seed, mc_threads,
                                   overrides)

// "threads" came after the first continuation.json files: written here, and
// read back only where present (the other keys stay required).
nlohmann::json arguments_json(const ContinueArgs& args) {
  nlohmann::json j = args;
  j["threads"] = args.threads;
  return j;
}

std::string assignment(const std::string& key, double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", value);
  return key + "=" + buf;
}

// path.csv: the DESIGN.md §4 columns, then the cost split, the predictor
// error, the determinant sign, the error indicator and the Monte Carlo errors.
std::vector<std::string> path_header(const Ocp& ocp) {
  std::vector<std::string> h{"step", "value", "accepted", "converged", "tf", "cost"};
  for (const auto& s : ocp.data().state_names) h.push_back("std_" + s);
  for (const char* c : {"iterations", "residual", "step_size", "wall_s", "fuel", "terminal_cov",
                        "running_cov", "regularization", "predictor_error", "det_sign",
                        "error_indicator", "mc_max_rel_err_mean", "mc_max_rel_err_cov"})
    h.push_back(c);
  return h;
}

int column(const CsvTable& t, const std::string& name, const std::string& file) {
  for (std::size_t i = 0; i < t.header.size(); ++i)
    if (t.header[i] == name) return static_cast<int>(i);
  throw InputError(file + ": no column '" + name + "'");
}

}  // namespace

Action add_continue_command(CLI::App& app) {
  auto a = std::make_shared<ContinueArgs>();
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
    namespace fs = std::filesystem;
    ContinueArgs args = *a;
    std::optional<CsvTable> old_path;
    std::string old_log;
    if (!args.resume.empty()) {
      const fs::path rdir(args.resume);
      const std::string settings = (rdir / "continuation.json").string();
      std::ifstream in(settings);
      if (!in) throw InputError(settings + ": cannot read (is " + args.resume + " a path?)");
      try {
        const nlohmann::json stored = nlohmann::json::parse(in).at("arguments");
        stored.get_to(args);
        if (stored.contains("threads")) stored.at("threads").get_to(args.threads);
      } catch (const nlohmann::json::exception& e) {
        throw InputError(settings + ": " + e.what());
      }
      if (!a->out.empty() && fs::absolute(a->out) != fs::absolute(args.resume))
        throw InputError("--resume continues in its own directory; drop --out or give the same");
      args.out = args.resume;
      // The budget of the interrupted run is not this run's: the defaults, or
      // what this command line says.
      args.max_steps = cmd->count("--max-steps") > 0 ? a->max_steps : ContinueArgs{}.max_steps;
      args.max_wall = cmd->count("--max-wall") > 0 ? a->max_wall : ContinueArgs{}.max_wall;
      if (cmd->count("--threads") > 0) args.threads = a->threads;
      old_path = read_csv((rdir / "path.csv").string(), /*allow_nan=*/true);
      std::ifstream log((rdir / "path.log").string());
      std::stringstream ss;
      ss << log.rdbuf();
      old_log = ss.str();
    }
    if (args.config.empty()) throw InputError("continue: CONFIG is required (or --resume DIR)");
    if (args.param.empty()) throw InputError("continue: --param is required");
    if (!std::isfinite(args.from) || !std::isfinite(args.to))
      throw InputError("continue: --from and --to are required and finite");
    if (args.out.empty()) throw InputError("continue: --out is required");
    auto instance_at = [base_args = args](double theta) {
      std::vector<std::string> ov = base_args.overrides;
      ov.push_back(assignment(base_args.param, theta));
      return load_problem(base_args.config, ov);
    };
    // The problem at `from` (the parameter's own value may be invalid elsewhere).
    const ProblemInstance base = [&] {
      const ProblemInstance raw = load_problem(args.config, {});
      const auto& c = raw.entry.continuable;
      if (std::find(c.begin(), c.end(), args.param) == c.end()) {
        std::string list;
        for (const auto& k : c) list += (list.empty() ? "" : ", ") + k;
        throw InputError("--param '" + args.param + "' is not continuable for " + raw.entry.name +
                         " (continuable: " + list + ")");
      }
      instance_at(args.to);  // a bad end value is an input error now, not a failure later
      return instance_at(args.from);
    }();
    ContinuationOptions o;
    o.from = args.from;
    o.to = args.to;
    if (args.method == "indirect")
      o.method = ContinuationMethod::indirect;
    else if (args.method == "direct")
      o.method = ContinuationMethod::direct;
    else
      throw InputError("--method must be indirect or direct");
    const bool indirect = o.method == ContinuationMethod::indirect;
    if (args.predictor == "auto")
      o.predictor = indirect ? Predictor::tangent : Predictor::secant;
    else if (args.predictor == "constant")
      o.predictor = Predictor::constant;
    else if (args.predictor == "secant")
      o.predictor = Predictor::secant;
    else if (args.predictor == "tangent")
      o.predictor = Predictor::tangent;
    else
      throw InputError("--predictor must be auto, constant, secant or tangent");
    const bool positive = args.from > 0 && args.to > 0;
    if (args.steps == "auto")
      o.geometric = positive && std::max(args.from, args.to) >= 10 * std::min(args.from, args.to);
    else if (args.steps == "geometric") {
      if (!positive) throw InputError("--steps geometric needs --from and --to > 0");
      o.geometric = true;
    } else if (args.steps != "linear")
      throw InputError("--steps must be auto, linear or geometric");
    o.arclength = args.arclength;
    if (o.arclength && !indirect) throw InputError("--arclength needs --method indirect");
    if (o.predictor == Predictor::tangent && !indirect)
      throw InputError("--predictor tangent needs --method indirect");
    if (args.max_steps < 1) throw InputError("--max-steps must be at least 1");
    if (args.first_step < 0 || args.min_step < 0 || args.max_step < 0)
      throw InputError("--first-step, --min-step and --max-step must not be negative");
    if (args.arcs < 1) throw InputError("--arcs must be at least 1");
    o.max_steps = args.max_steps;
    o.first_step = args.first_step;
    o.min_step = args.min_step;
    o.max_step = args.max_step;
    o.max_wall_s = args.max_wall;
    o.indirect.shooting.arcs = args.arcs;
    if (args.threads < 1) throw InputError("--threads must be at least 1");
    o.indirect.shooting.threads = args.threads;
    o.direct.nodes = args.nodes > 0 ? args.nodes : static_cast<int>(base.config.integer("nodes"));
    if (o.direct.nodes < 3) throw InputError("--nodes must be at least 3");
    o.direct.scheme = collocation_scheme(base.config, args.scheme);
    MonteCarloOptions mco;
    if (args.mc_samples < 0 || args.mc_seed < 0)
      throw InputError("--mc-samples and --mc-seed must not be negative");
    if (args.mc_samples > 0) {
      mco.samples = args.mc_samples;
      mco.seed = static_cast<std::uint64_t>(args.mc_seed);
      mco.threads = args.mc_threads;
      validate(mco);
    }

    const OcpAt ocp_at = [&](double theta) { return instance_at(theta).ocp; };

    // ---- the starting solution ----
    const fs::path dir(args.out);
    std::optional<PathPoint> start, before_start;
    int first_index = 0;
    double resume_step = 0.0;
    auto start_from_file = [&](const std::string& file, double theta) {
      const StoredSolution stored = read_solution(file);
      const auto ocp = ocp_at(theta);
      const InitialGuess guess = start_guess(stored, base.entry.name, *ocp, file);
      if (!indirect) {
        DirectOptions d = o.direct;
        return direct_start(ocp_at, theta, &guess, d);
      }
      if (stored.costate0.size() != ocp->nz())
        throw InputError(file + ": no costate0 to start the indirect method from");
      const IndirectGuess ig = indirect_guess(stored, guess.u, file, args.arcs);
      return indirect_start(ocp_at, theta, ig, o.indirect);
    };

    std::vector<std::vector<double>> rows;
    std::string log = old_log;
    if (old_path) {
      const CsvTable& t = *old_path;
      const std::string file = (dir / "path.csv").string();
      const int c_step = column(t, "step", file), c_acc = column(t, "accepted", file),
                c_val = column(t, "value", file), c_h = column(t, "step_size", file);
      std::vector<std::size_t> accepted;
      for (std::size_t r = 0; r < t.rows.size(); ++r)
        if (t.rows[r][c_acc] == 1.0) accepted.push_back(r);
      if (accepted.empty()) throw InputError(file + ": no accepted step to resume from");
      const auto& last = t.rows[accepted.back()];
      rows = t.rows;
      first_index = static_cast<int>(t.rows.back()[c_step]);
      resume_step = last[c_h];
      const auto step_file = [&](const std::vector<double>& row) {
        return (dir / ("step-" + std::to_string(static_cast<int>(row[c_step]))) / "solution.json")
            .string();
      };
      start = start_from_file(step_file(last), last[c_val]);
      if (accepted.size() >= 2) {
        const auto& prev = t.rows[accepted[accepted.size() - 2]];
        try {
          before_start = start_from_file(step_file(prev), prev[c_val]);
        } catch (const SolverError&) {
          before_start.reset();  // the secant starts over
        }
      }
      if (resume_step <= 0) resume_step = 0;
      log += "resumed at step " + std::to_string(first_index) + "\n";
    } else {
      ensure_directory(args.out);
      if (!args.init.empty()) {
        start = start_from_file(args.init, args.from);
      } else if (indirect) {
        DirectOptions d = o.direct;
        d.nodes = args.nodes > 0 ? args.nodes : 41;
        const DirectSolution direct = solve_collocation(ocp_at(args.from), d, nullptr);
        if (!direct.summary.converged)
          throw SolverError("the collocation that initialises the path did not converge (" +
                            direct.summary.termination + ")");
        start = indirect_start(ocp_at, args.from, guess_from_direct(direct), o.indirect);
      } else {
        start = direct_start(ocp_at, args.from, nullptr, o.direct);
      }
    }
    write_file_atomically(
        (dir / "continuation.json").string(),
        nlohmann::json{{"arguments", arguments_json(args)}, {"status", "running"}}.dump(2) + "\n");

    // ---- the path ----
    const auto header = path_header(*base.ocp);
    const int nx = base.ocp->nx();
    const bool tty = isatty(fileno(stderr)) != 0;
    const double tau_span = std::abs(o.geometric ? std::log(o.to / o.from) : o.to - o.from);
    const auto t0 = std::chrono::steady_clock::now();
    const StepCallback on_step = [&](const PathStep& s) {
      if (!old_path || s.message != "start") {
        std::string mc_failure;
        std::vector<double> row(header.size(), std::nan(""));
        row[0] = s.step;
        row[1] = s.value;
        row[2] = s.accepted;
        row[3] = s.converged;
        const int k = 6 + nx;
        row[k] = s.iterations;
        row[k + 1] = s.residual;
        row[k + 2] = s.step_size;
        row[k + 3] = s.wall_s;
        row[k + 8] = s.predictor_error;
        if (s.point != nullptr) {
          const PathPoint& p = *s.point;
          const fs::path step_dir = dir / ("step-" + std::to_string(s.step));
          const ProblemInstance inst = instance_at(p.value);
          nlohmann::json ind = nullptr;
          if (p.indirect)
            ind = indirect_block(inst.ocp, *p.indirect,
                                 s.step == 0 ? "path start" : "continuation step", args.arcs);
          const nlohmann::json j = write_solution_files(step_dir, inst, p.solution, ind);
          const CostSplit& c = p.solution.cost;
          row[4] = p.solution.tf;
          row[5] = c.total;
          const auto std_f = j.at("final_std").get<std::vector<double>>();
          for (int i = 0; i < nx && i < static_cast<int>(std_f.size()); ++i) row[6 + i] = std_f[i];
          row[k + 4] = c.fuel;
          row[k + 5] = c.terminal_cov;
          row[k + 6] = c.running_cov;
          row[k + 7] = c.regularization;
          row[k + 9] = p.det_sign;
          row[k + 10] = j.at("error_indicator").get<double>();
          if (args.mc_samples > 0) {
            // A failed check is recorded (nan, and the reason in path.log), not
            // a reason to stop the path.
            try {
              const MonteCarloStudy study = monte_carlo((step_dir / "solution.json").string(), mco);
              write_monte_carlo_files(step_dir, study);
              const nlohmann::json& m = study.json;
              row[k + 11] = m.at("max_rel_err_mean").get<double>();
              row[k + 12] = m.at("max_rel_err_cov").get<double>();
            } catch (const SolverError& e) {
              mc_failure = std::string("Monte Carlo check failed: ") + e.what();
            }
          }
        }
        rows.push_back(row);
        write_file_atomically((dir / "path.csv").string(), format_csv(header, rows));
        std::ostringstream line;
        line << "step " << s.step << " " << args.param << " = " << s.value << ": "
             << (s.accepted ? "accepted" : "rejected") << ", " << s.iterations
             << " iterations, residual " << s.residual
             << (s.message.empty() ? "" : " (" + s.message + ")")
             << (mc_failure.empty() ? "" : "; " + mc_failure) << "\n";
        log += line.str();
        write_file_atomically((dir / "path.log").string(), log);
      }
      if (tty) {
        const double done =
            tau_span > 0
                ? std::abs(o.geometric ? std::log(s.value / o.from) : s.value - o.from) / tau_span
                : 1.0;
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double left = done > 1e-3 ? elapsed * (1 - done) / done : std::nan("");
        std::fprintf(stderr, "\rstep %d  %s = %-12.6g residual %-10.3g %s  ~%.0f s left   ", s.step,
                     args.param.c_str(), s.value, s.residual, s.accepted ? "accepted" : "rejected",
                     left);
        std::fflush(stderr);
      }
    };
    const ContinuationResult r =
        continue_solution(ocp_at, *start, o, on_step, before_start ? &*before_start : nullptr,
                          first_index, resume_step);
    if (tty) std::fprintf(stderr, "\n");
    write_file_atomically((dir / "continuation.json").string(),
                          nlohmann::json{{"arguments", arguments_json(args)},
                                         {"status", r.completed ? "completed" : "stopped"},
                                         {"reason", r.reason},
                                         {"events", r.events},
                                         {"accepted", r.accepted},
                                         {"rejected", r.rejected},
                                         {"wall_s", r.wall_s}}
                                  .dump(2) +
                              "\n");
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
