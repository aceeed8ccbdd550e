#pragma once
// A parameter sweep: every point of a grid of config values solved (and,
// optionally, continued along one key and checked by Monte Carlo), each
// point's files kept on disk as it completes, so that an interrupted sweep
// resumes where it stopped:
//   DIR/sweep.json        the arguments (read back by resume)
//   DIR/point-<k>/        point k's usual files (solution.json, trajectory.csv,
//                         path/ with --along, mc.json and mc_errors.csv with
//                         --mc-samples) and point.json, its record, written
//                         last and atomically: the point's completion marker
//   DIR/sweep.csv         one row per point, written at the end from the records
// (docs/file-formats.md). Point k is the k-th of the Cartesian product with
// the last axis varying fastest: for axes a (values a0, a1) and b (b0, b1, b2),
// point 0 is (a0, b0), point 1 (a0, b1), point 3 (a1, b0).
//
// The points are shared by the processes of options.group (the ranks of an MPI
// job): each process takes the next point not taken by any (a shared counter,
// ProcessGroup::next_ticket) until none is left, so that points of different
// cost balance; each writes its points' files; process 0 writes sweep.csv.
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "montecarlo/process_group.hpp"
#include "studies/solve_arguments.hpp"

namespace statlin {

// One axis of the grid: a config key and its values, each applied as
// `--set key=value` (TOML text; a bare word is a string).
struct SweepAxis {
  std::string key;
  std::vector<std::string> values;
};

// "key=v1,v2,..." (the command line's --grid); InputError naming --grid when
// the key or a value is empty.
SweepAxis parse_grid_axis(const std::string& text);

struct SweepOptions {
  std::string config;                  // built-in problem name or TOML file
  std::vector<std::string> overrides;  // `--set`, applied before each point's grid values
  std::vector<SweepAxis> grid;
  SolveArguments solve;  // how each point is solved (`statlin solve`'s flags)
  // --along key:from:to: from each point's solution at key = from (the key is
  // set to `from` for the solve), a continuation path to key = to, by the
  // continuation's defaults with solve.method (direct or indirect), nodes,
  // scheme, arcs and threads; the row reports the path's last accepted step.
  std::string along_key;
  double along_from = std::nan(""), along_to = std::nan("");
  // Monte Carlo of each converged point's final solution (0: none).
  long mc_samples = 0;
  long long mc_seed = 1;
  int mc_threads = 1;
  std::string out;  // DIR
  std::string
      resume;  // DIR of an interrupted sweep: its stored arguments, its complete points kept
  ProcessGroup group;  // the processes sharing the points (default: this one alone)
  // Checked inside every solve: once set, run_sweep throws Interrupted (the
  // complete points stay, and the sweep resumes from them).
  StopFlag stop = nullptr;
};

// "key:from:to" (the command line's --along) into `options`; InputError naming --along.
void parse_along(const std::string& text, SweepOptions& options);

// sweep.json's "arguments" (all but out, resume, group and stop) and back;
// stored_sweep_arguments reads DIR/sweep.json into `options` (InputError naming
// the file).
nlohmann::json sweep_arguments_json(const SweepOptions& options);
SweepOptions stored_sweep_arguments(const std::string& dir, SweepOptions options);

// One point's record (point.json) and row of sweep.csv. NaN where a value does
// not exist (a point that failed before it had a solution).
struct SweepRow {
  long index = 0;
  std::vector<std::string> values;  // the grid values, by axis
  // converged: the solve converged (and, with --along, the path reached `to`,
  // and, with --mc-samples, the Monte Carlo ran); not_converged: the solver
  // or the path stopped short (its files are kept); failed: a solver or
  // integrator error; refused: the config or the solve options refused this
  // point's values (e.g. a combination of two axes).
  std::string status, reason;
  double converged = 0, tf = std::nan(""), cost = std::nan(""), fuel = std::nan(""),
         terminal_cov = std::nan(""), running_cov = std::nan(""), regularization = std::nan("");
  std::vector<double> std;  // final standard deviation of each state
  double iterations = std::nan(""), wall_s = 0;
  double mc_max_rel_err_mean = std::nan(""), mc_max_rel_err_cov = std::nan("");
  int rank = 0;  // the process that ran it (point.json only: sweep.csv is the same for any)
};

nlohmann::json to_json(const SweepRow& row);
SweepRow sweep_row_from_json(const nlohmann::json& j);

struct SweepSummary {
  std::vector<std::string> keys;         // the grid's keys
  std::vector<std::string> state_names;  // for the std_<state> columns
  std::vector<SweepRow> rows;            // every point, in order
  long computed = 0;                     // points this process ran in this call
  long resumed = 0;                      // points this process found complete
  std::filesystem::path dir;
};

// Every argument is validated (InputError naming the flag or the key; on
// every process alike, before anything is written): the config, each grid key
// (a config key) and value (the config takes it), the solve options, the
// --along key (continuable) and range, the Monte Carlo options. Then the
// points; a point that fails or is refused is recorded with its reason and the
// sweep goes on. Collective over options.group (GroupFailed when another
// process failed); process 0 writes sweep.json first and sweep.csv last.
SweepSummary run_sweep(const SweepOptions& options);

// sweep.csv's text for the rows (the header names the grid keys and states).
std::string format_sweep_csv(const SweepSummary& summary);

}  // namespace statlin
