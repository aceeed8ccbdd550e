#pragma once
// A continuation study: follow a solution along one continuable config key
// (continuation/continuation.hpp) and keep every step on disk as it is
// accepted, so that an interrupted path resumes where it stopped:
//   DIR/path.csv          one PathRow per attempted step
//   DIR/path.log          one line per step (why a step was rejected, events)
//   DIR/step-<k>/         each accepted step's solution files (and Monte Carlo)
//                         and point.json, the path point exactly (resume)
//   DIR/continuation.json the arguments (read back by resume) and the status
// (docs/file-formats.md).
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "continuation/continuation.hpp"
#include "core/errors.hpp"
#include "io/csv.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

// The arguments of a path, as continuation.json stores them ("arguments"):
// the problem (CONFIG and overrides), the key and its range, and how to follow it.
struct ContinuePathOptions {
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
  int threads = 1;  // indirect: shooting arcs at once
  // Checked before every step, inside every corrector and Monte Carlo: once
  // set, continue_path throws Interrupted (the files of the accepted steps
  // stay, each complete, and the path resumes from them).
  StopFlag stop = nullptr;
};

// continuation.json's "arguments" (without `out` and `resume`: a resumed run
// keeps its own) and back. `threads` is optional on reading: it came after
// the first files.
nlohmann::json arguments_json(const ContinuePathOptions& options);
// `options` with the arguments stored in DIR/continuation.json (all but `out`,
// `resume` and the budget, which the caller decides); InputError naming the
// file when it cannot be read.
ContinuePathOptions stored_arguments(const std::string& dir, ContinuePathOptions options);

// One row of path.csv: the columns of the file format, in order. NaN where a
// value does not exist (the cost of a rejected step).
struct PathRow {
  double step = 0, value = 0, accepted = 0, converged = 0;
  double tf = std::nan(""), cost = std::nan("");
  std::vector<double> std;  // final standard deviation of each state
  double iterations = 0, residual = 0, step_size = 0, wall_s = 0;
  double fuel = std::nan(""), terminal_cov = std::nan(""), running_cov = std::nan(""),
         regularization = std::nan("");
  double predictor_error = 0, det_sign = std::nan(""), error_indicator = std::nan("");
  double mc_max_rel_err_mean = std::nan(""), mc_max_rel_err_cov = std::nan("");
  // The step the path goes on with after this row (0: it ended here); what
  // --resume continues with. NaN when read from a path.csv without the column.
  double next_step_size = std::nan("");

  static std::vector<std::string> header(const Ocp& ocp);
  std::vector<double> values() const;
  // A row of a path.csv written with header(ocp) (or with it but the last
  // column, as before next_step_size); InputError naming `file` when a column
  // is missing.
  static PathRow parse(const CsvTable& table, std::size_t row, const Ocp& ocp,
                       const std::string& file);
};

struct ContinuePathSummary {
  ContinuationResult result;
  std::filesystem::path dir;
};

// Called after every attempted step with the fraction of the range covered
// (in the step variable: theta, or log theta), for progress reports.
using PathProgress = std::function<void(const PathStep& step, double fraction_done)>;

// Runs (or, with options.resume, resumes) the path. InputError for a bad
// argument (before anything is written), SolverError when the starting
// solution does not converge; a path that stops early returns with
// result.completed false, its steps kept.
ContinuePathSummary continue_path(const ContinuePathOptions& options,
                                  const PathProgress& progress = {});

}  // namespace statlin
