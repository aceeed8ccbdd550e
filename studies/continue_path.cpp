#include "studies/continue_path.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

#include "core/clock.hpp"
#include "core/errors.hpp"
#include "io/atomic_file.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "studies/simulate.hpp"
#include "studies/solution_files.hpp"

namespace statlin {

// "threads" is not in the macro: files written before it existed still resume.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(ContinuePathOptions, config, param, method, init, predictor,
                                   steps, scheme, from, to, max_steps, nodes, arcs, first_step,
                                   min_step, max_step, max_wall, arclength, mc_samples, mc_seed,
                                   mc_threads, overrides)

nlohmann::json arguments_json(const ContinuePathOptions& options) {
  nlohmann::json j = options;
  j["threads"] = options.threads;
  return j;
}

namespace {

// The kind and range of every stored argument, checked before any is
// converted: nlohmann converts a float to an int field by a cast, undefined
// behaviour out of the int's range, and an out-of-range integer wraps.
template <class Int>
void check_integer(const nlohmann::json& args, const char* key, const std::string& file) {
  if (!args.contains(key)) return;
  const nlohmann::json& v = args.at(key);
  const bool fits =
      (v.is_number_unsigned() &&
       v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<Int>::max())) ||
      (v.is_number_integer() && !v.is_number_unsigned() &&
       v.get<std::int64_t>() >= static_cast<std::int64_t>(std::numeric_limits<Int>::min()) &&
       v.get<std::int64_t>() <= static_cast<std::int64_t>(std::numeric_limits<Int>::max()));
  if (!fits)
    throw InputError(file + ": arguments." + key + " must be an integer from " +
                     std::to_string(std::numeric_limits<Int>::min()) + " to " +
                     std::to_string(std::numeric_limits<Int>::max()));
}

void check_stored_arguments(const nlohmann::json& args, const std::string& file) {
  if (!args.is_object()) throw InputError(file + ": 'arguments' must be an object");
  for (const char* key : {"max_steps", "nodes", "arcs", "mc_threads", "threads"})
    check_integer<int>(args, key, file);
  check_integer<long>(args, "mc_samples", file);
  check_integer<long long>(args, "mc_seed", file);
  for (const char* key : {"from", "to", "first_step", "min_step", "max_step", "max_wall"})
    if (args.contains(key) &&
        !(args.at(key).is_number() && std::isfinite(args.at(key).get<double>())))
      throw InputError(file + ": arguments." + key + " must be a finite number");
}

}  // namespace

ContinuePathOptions stored_arguments(const std::string& dir, ContinuePathOptions options) {
  const std::string settings = (std::filesystem::path(dir) / "continuation.json").string();
  std::ifstream in(settings);
  if (!in) throw InputError(settings + ": cannot read (is " + dir + " a path?)");
  try {
    const nlohmann::json stored = nlohmann::json::parse(in).at("arguments");
    check_stored_arguments(stored, settings);
    stored.get_to(options);
    if (stored.contains("threads")) stored.at("threads").get_to(options.threads);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(settings + ": " + e.what());
  }
  return options;
}

// ---- path.csv ------------------------------------------------------------------

std::vector<std::string> PathRow::header(const Ocp& ocp) {
  std::vector<std::string> h{"step", "value", "accepted", "converged", "tf", "cost"};
  for (const auto& s : ocp.data().state_names) h.push_back("std_" + s);
  for (const char* c :
       {"iterations", "residual", "step_size", "wall_s", "fuel", "terminal_cov", "running_cov",
        "regularization", "predictor_error", "det_sign", "error_indicator", "mc_max_rel_err_mean",
        "mc_max_rel_err_cov", "next_step_size"})
    h.push_back(c);
  return h;
}

std::vector<double> PathRow::values() const {
  std::vector<double> v{step, value, accepted, converged, tf, cost};
  v.insert(v.end(), std.begin(), std.end());
  v.insert(v.end(), {iterations, residual, step_size, wall_s, fuel, terminal_cov, running_cov,
                     regularization, predictor_error, det_sign, error_indicator,
                     mc_max_rel_err_mean, mc_max_rel_err_cov, next_step_size});
  return v;
}

PathRow PathRow::parse(const CsvTable& table, std::size_t r, const Ocp& ocp,
                       const std::string& file) {
  std::vector<std::string> names = header(ocp);
  const bool with_next_step = table.header == names;
  names.pop_back();
  if (!with_next_step && table.header != names)
    throw InputError(file + ": the columns are not those of path.csv for " + ocp.data().name);
  const std::vector<double>& v = table.rows.at(r);
  PathRow row;
  std::size_t i = 0;
  for (double* field : {&row.step, &row.value, &row.accepted, &row.converged, &row.tf, &row.cost})
    *field = v[i++];
  row.std.assign(v.begin() + static_cast<long>(i), v.begin() + static_cast<long>(i) + ocp.nx());
  i += static_cast<std::size_t>(ocp.nx());
  for (double* field :
       {&row.iterations, &row.residual, &row.step_size, &row.wall_s, &row.fuel, &row.terminal_cov,
        &row.running_cov, &row.regularization, &row.predictor_error, &row.det_sign,
        &row.error_indicator, &row.mc_max_rel_err_mean, &row.mc_max_rel_err_cov})
    *field = v[i++];
  if (with_next_step) row.next_step_size = v[i];
  return row;
}

namespace {

std::string assignment(const std::string& key, double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", value);
  return key + "=" + buf;
}

// The problem along the path: CONFIG with its overrides and `param = theta`.
struct ProblemAlongPath {
  const ContinuePathOptions& args;
  ProblemInstance at(double theta) const {
    std::vector<std::string> ov = args.overrides;
    ov.push_back(assignment(args.param, theta));
    return load_problem(args.config, ov);
  }
};

const ContinuePathOptions& checked(const ContinuePathOptions& a) {
  if (a.config.empty()) throw InputError("continue: CONFIG is required (or --resume DIR)");
  if (a.param.empty()) throw InputError("continue: --param is required");
  if (!std::isfinite(a.from) || !std::isfinite(a.to))
    throw InputError("continue: --from and --to are required and finite");
  if (a.out.empty()) throw InputError("continue: --out is required");
  return a;
}

// The problem at `from`, after checking that the key is continuable and that
// both ends are valid values (a bad end value is an input error now, not a
// failure later).
ProblemInstance base_problem(const ContinuePathOptions& a, const ProblemAlongPath& path) {
  const ProblemInstance raw = load_problem(a.config, {});
  const auto& c = raw.entry.continuable;
  if (std::find(c.begin(), c.end(), a.param) == c.end()) {
    std::string list;
    for (const auto& k : c) list += (list.empty() ? "" : ", ") + k;
    throw InputError("--param '" + a.param + "' is not continuable for " + raw.entry.name +
                     " (continuable: " + list + ")");
  }
  path.at(a.to);
  return path.at(a.from);
}

Predictor predictor_from(const std::string& name, bool indirect) {
  if (name == "auto") return indirect ? Predictor::tangent : Predictor::secant;
  if (name == "constant") return Predictor::constant;
  if (name == "secant") return Predictor::secant;
  if (name == "tangent") return Predictor::tangent;
  throw InputError("--predictor must be auto, constant, secant or tangent");
}

bool geometric_steps(const ContinuePathOptions& a) {
  const bool positive = a.from > 0 && a.to > 0;
  if (a.steps == "auto") return positive && std::max(a.from, a.to) >= 10 * std::min(a.from, a.to);
  if (a.steps == "geometric") {
    if (!positive) throw InputError("--steps geometric needs --from and --to > 0");
    return true;
  }
  if (a.steps != "linear") throw InputError("--steps must be auto, linear or geometric");
  return false;
}

ContinuationOptions continuation_options(const ContinuePathOptions& a, const Config& base) {
  ContinuationOptions o;
  o.from = a.from;
  o.to = a.to;
  if (a.method == "indirect")
    o.method = ContinuationMethod::indirect;
  else if (a.method == "direct")
    o.method = ContinuationMethod::direct;
  else
    throw InputError("--method must be indirect or direct");
  const bool indirect = o.method == ContinuationMethod::indirect;
  o.predictor = predictor_from(a.predictor, indirect);
  o.geometric = geometric_steps(a);
  o.arclength = a.arclength;
  if (o.arclength && !indirect) throw InputError("--arclength needs --method indirect");
  if (o.predictor == Predictor::tangent && !indirect)
    throw InputError("--predictor tangent needs --method indirect");
  if (a.max_steps < 1) throw InputError("--max-steps must be at least 1");
  // (0: automatic; NaN is refused, not taken as 0.)
  if (!(a.first_step >= 0) || !(a.min_step >= 0) || !(a.max_step >= 0))
    throw InputError("--first-step, --min-step and --max-step must not be negative");
  if (!(a.max_wall > 0)) throw InputError("--max-wall must be positive");
  if (a.arcs < 1) throw InputError("--arcs must be at least 1");
  o.max_steps = a.max_steps;
  o.first_step = a.first_step;
  o.min_step = a.min_step;
  o.max_step = a.max_step;
  o.max_wall_s = a.max_wall;
  o.indirect.shooting.arcs = a.arcs;
  if (a.threads < 1) throw InputError("--threads must be at least 1");
  o.indirect.shooting.threads = a.threads;
  o.direct.nodes = a.nodes > 0 ? a.nodes : static_cast<int>(base.integer("nodes"));
  if (o.direct.nodes < 3) throw InputError("--nodes must be at least 3");
  o.direct.scheme = collocation_scheme(base, a.scheme);
  o.stop = a.stop;
  o.indirect.newton.stop = a.stop;
  o.direct.ipopt.stop = a.stop;
  return o;
}

MonteCarloOptions monte_carlo_options(const ContinuePathOptions& a) {
  MonteCarloOptions mco;
  if (a.mc_samples < 0 || a.mc_seed < 0)
    throw InputError("--mc-samples and --mc-seed must not be negative");
  if (a.mc_samples > 0) {
    mco.samples = a.mc_samples;
    mco.seed = static_cast<std::uint64_t>(a.mc_seed);
    mco.threads = a.mc_threads;
    mco.stop = a.stop;
    validate(mco);
  }
  return mco;
}

// Everything a run needs, validated before anything is written.
struct PathSetup {
  explicit PathSetup(const ContinuePathOptions& given)
      : args(checked(given)),
        base(base_problem(args, path)),
        options(continuation_options(args, base.config)),
        monte_carlo(monte_carlo_options(args)),
        ocp_at([this](double theta) { return path.at(theta).ocp; }) {}
  PathSetup(const PathSetup&) = delete;  // `path` and `ocp_at` refer to this
  ContinuePathOptions args;
  ProblemAlongPath path{args};
  ProblemInstance base;
  ContinuationOptions options;
  MonteCarloOptions monte_carlo;
  OcpAt ocp_at;
};

// A stored solution at theta as a path point, solved again on the path's problem.
PathPoint point_from_file(const PathSetup& s, const std::string& file, double theta) {
  const StoredSolution stored = read_solution(file);
  const auto ocp = s.ocp_at(theta);
  const InitialGuess guess = start_guess(stored, s.base.entry.name, *ocp, file);
  if (s.options.method == ContinuationMethod::direct)
    return direct_start(s.ocp_at, theta, &guess, s.options.direct);
  if (stored.costate0.size() != ocp->nz())
    throw InputError(file + ": no costate0 to start the indirect method from");
  const IndirectGuess ig = indirect_guess(stored, guess.u, file, s.args.arcs);
  return indirect_start(s.ocp_at, theta, ig, s.options.indirect);
}

// A new path's first point: --init, else (indirect) a collocation on `nodes`
// (41 by default) whose multipliers start the shooting, else a cold collocation.
PathPoint first_point(const PathSetup& s) {
  const ContinuePathOptions& a = s.args;
  if (!a.init.empty()) return point_from_file(s, a.init, a.from);
  if (s.options.method == ContinuationMethod::direct)
    return direct_start(s.ocp_at, a.from, nullptr, s.options.direct);
  DirectOptions d = s.options.direct;
  d.nodes = a.nodes > 0 ? a.nodes : 41;
  const DirectSolution direct = solve_collocation(s.ocp_at(a.from), d, nullptr);
  if (!direct.summary.converged)
    throw SolverError("the collocation that initialises the path did not converge (" +
                      direct.summary.termination + ")" +
                      (direct.summary.nonfinite.empty()
                           ? std::string()
                           : "; last non-finite evaluation: " + direct.summary.nonfinite));
  return indirect_start(s.ocp_at, a.from, guess_from_direct(direct), s.options.indirect);
}

// ---- point.json: a path point exactly --------------------------------------
// What the next steps use of an accepted point (the unknowns, the trajectory
// and the NLP's primal-dual point the correctors start from, the tangents),
// every double in the shortest form that reads back to the same bits (JSON
// numbers as nlohmann writes them; null for a non-finite value). Solving the
// stored solution.json again instead lands a few ulps away, and the path
// after a resume then differs in the last digits.

nlohmann::json vector_json(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i)
    a.push_back(std::isfinite(v(i)) ? nlohmann::json(v(i)) : nlohmann::json(nullptr));
  return a;
}
nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  const Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(m.data(), m.size());
  return {{"rows", m.rows()}, {"cols", m.cols()}, {"data", vector_json(flat)}};
}
double number_from(const nlohmann::json& j) {
  return j.is_null() ? std::nan("") : j.get<double>();
}
Eigen::VectorXd vector_from(const nlohmann::json& a) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) v(static_cast<Eigen::Index>(i)) = number_from(a[i]);
  return v;
}
Eigen::MatrixXd matrix_from(const nlohmann::json& j) {
  const Eigen::VectorXd flat = vector_from(j.at("data"));
  const auto rows = j.at("rows").get<Eigen::Index>(), cols = j.at("cols").get<Eigen::Index>();
  if (rows < 0 || cols < 0 || rows * cols != flat.size())
    throw InputError("a matrix of point.json has not rows x cols entries");
  return Eigen::Map<const Eigen::MatrixXd>(flat.data(), rows, cols);
}

std::string point_text(const PathPoint& p) {
  const DirectSolution& d = p.solution;
  nlohmann::json sol{
      {"tf", d.tf},
      {"s", d.s},
      {"z", matrix_json(d.z)},
      {"u", matrix_json(d.u)},
      {"control_interpolation",
       d.control_interpolation == Interpolation::piecewise_constant ? "constant" : "linear"},
      {"nlp",
       {{"x", vector_json(d.nlp.x)},
        {"lambda", vector_json(d.nlp.lambda)},
        {"z_lower", vector_json(d.nlp.z_lower)},
        {"z_upper", vector_json(d.nlp.z_upper)}}}};
  const nlohmann::json j{{"value", p.value},
                         {"unknowns", vector_json(p.unknowns)},
                         {"det_sign", p.det_sign},
                         {"dtau_ds", p.dtau_ds},
                         {"dy_dtau", vector_json(p.dy_dtau)},
                         {"tangent", vector_json(p.tangent)},
                         {"arclength_scale", vector_json(p.arclength_scale)},
                         {"solution", sol}};
  return j.dump(1) + "\n";
}

// The point stored in `file` at theta (the value of its path.csv row); nothing
// when there is no point.json (a path written before it existed).
std::optional<PathPoint> point_from_point_file(const PathSetup& s, const std::string& file,
                                               double theta) {
  std::ifstream in(file);
  if (!in) return std::nullopt;
  PathPoint p;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    p.value = j.at("value").get<double>();
    if (p.value != theta) throw InputError(file + ": its value is not that of path.csv");
    p.unknowns = vector_from(j.at("unknowns"));
    p.det_sign = j.at("det_sign").get<double>();
    p.dtau_ds = j.at("dtau_ds").get<double>();
    p.dy_dtau = vector_from(j.at("dy_dtau"));
    p.tangent = vector_from(j.at("tangent"));
    p.arclength_scale = vector_from(j.at("arclength_scale"));
    const nlohmann::json& sol = j.at("solution");
    DirectSolution& d = p.solution;
    d.summary.converged = true;
    d.tf = sol.at("tf").get<double>();
    d.s = sol.at("s").get<std::vector<double>>();
    d.z = matrix_from(sol.at("z"));
    d.u = matrix_from(sol.at("u"));
    d.control_interpolation = sol.at("control_interpolation") == "constant"
                                  ? Interpolation::piecewise_constant
                                  : Interpolation::piecewise_linear;
    const nlohmann::json& nlp = sol.at("nlp");
    d.nlp.x = vector_from(nlp.at("x"));
    d.nlp.lambda = vector_from(nlp.at("lambda"));
    d.nlp.z_lower = vector_from(nlp.at("z_lower"));
    d.nlp.z_upper = vector_from(nlp.at("z_upper"));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file + ": " + e.what());
  }
  p.ocp = s.ocp_at(theta);
  const Ocp& ocp = *p.ocp;
  const auto nodes = static_cast<Eigen::Index>(p.solution.s.size());
  if (p.solution.z.rows() != ocp.nz() || p.solution.u.rows() != ocp.nu() ||
      p.solution.z.cols() != nodes || p.solution.u.cols() != nodes || p.unknowns.size() == 0)
    throw InputError(file + ": its dimensions are not those of " + ocp.data().name);
  return p;
}

// path.csv and path.log as they grow; every step rewrites both atomically.
struct PathFiles {
  std::filesystem::path dir;
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  std::string log;

  void append(const PathRow& row, const std::string& line) {
    rows.push_back(row.values());
    write_file_atomically((dir / "path.csv").string(), format_csv(header, rows));
    log += line;
    write_file_atomically((dir / "path.log").string(), log);
  }
};

// Where a resumed path starts: its last accepted step (and the one before, for
// a secant predictor), the step index and size to go on with.
struct Resume {
  std::optional<PathPoint> start, before_start;
  int first_index = 0;
  double step_size = 0.0;
};

Resume resume_from(const PathSetup& s, PathFiles& files) {
  const std::string file = (files.dir / "path.csv").string();
  const CsvTable t = read_csv(file, /*allow_nan=*/true);
  std::vector<PathRow> rows;
  for (std::size_t r = 0; r < t.rows.size(); ++r)
    rows.push_back(PathRow::parse(t, r, *s.base.ocp, file));
  std::vector<std::size_t> accepted;
  for (std::size_t r = 0; r < rows.size(); ++r)
    if (rows[r].accepted == 1.0) accepted.push_back(r);
  if (accepted.empty()) throw InputError(file + ": no accepted step to resume from");
  const auto step_file = [&](const PathRow& row, const char* name) {
    return (files.dir / ("step-" + std::to_string(static_cast<int>(row.step))) / name).string();
  };
  // The exact point when its point.json is there; else the stored solution
  // solved again (close, not the same bits).
  const auto point_of = [&](const PathRow& row) {
    if (auto p = point_from_point_file(s, step_file(row, "point.json"), row.value))
      return std::move(*p);
    return point_from_file(s, step_file(row, "solution.json"), row.value);
  };
  Resume r;
  const PathRow& last = rows[accepted.back()];
  r.first_index = static_cast<int>(rows.back().step);
  r.step_size = rows.back().next_step_size > 0 ? rows.back().next_step_size
                : last.step_size > 0           ? last.step_size
                                               : 0.0;
  r.start = point_of(last);
  if (accepted.size() >= 2) {
    const PathRow& prev = rows[accepted[accepted.size() - 2]];
    try {
      r.before_start = point_of(prev);
    } catch (const SolverError&) {
      r.before_start.reset();  // the secant starts over
    }
  }
  files.rows = t.rows;
  std::ifstream log((files.dir / "path.log").string());
  std::stringstream ss;
  ss << log.rdbuf();
  files.log = ss.str() + "resumed at step " + std::to_string(r.first_index) + "\n";
  return r;
}

// An accepted step's files (solution, and the Monte Carlo check when asked) and
// the row's values that come from them. A failed Monte Carlo check is recorded
// (NaN, and the reason returned for path.log), not a reason to stop the path.
std::string write_step(const PathSetup& s, const PathStep& step, const std::filesystem::path& dir,
                       PathRow& row) {
  const PathPoint& p = *step.point;
  const std::filesystem::path step_dir = dir / ("step-" + std::to_string(step.step));
  const ProblemInstance inst = s.path.at(p.value);
  nlohmann::json ind = nullptr;
  if (p.indirect)
    ind = indirect_block(inst.ocp, *p.indirect, step.step == 0 ? "path start" : "continuation step",
                         s.args.arcs);
  const nlohmann::json j = write_solution_files(step_dir, inst, p.solution, ind);
  write_file_atomically((step_dir / "point.json").string(), point_text(p));
  const CostSplit& c = p.solution.cost;
  row.tf = p.solution.tf;
  row.cost = c.total;
  const auto std_f = j.at("final_std").get<std::vector<double>>();
  for (std::size_t i = 0; i < row.std.size() && i < std_f.size(); ++i) row.std[i] = std_f[i];
  row.fuel = c.fuel;
  row.terminal_cov = c.terminal_cov;
  row.running_cov = c.running_cov;
  row.regularization = c.regularization;
  row.det_sign = p.det_sign;
  row.error_indicator = j.at("error_indicator").get<double>();
  if (s.args.mc_samples <= 0) return {};
  try {
    const MonteCarloStudy study = monte_carlo((step_dir / "solution.json").string(), s.monte_carlo);
    write_monte_carlo_files(step_dir, study);
    row.mc_max_rel_err_mean = study.json.at("max_rel_err_mean").get<double>();
    row.mc_max_rel_err_cov = study.json.at("max_rel_err_cov").get<double>();
  } catch (const SolverError& e) {
    return std::string("Monte Carlo check failed: ") + e.what();
  }
  return {};
}

std::string log_line(const ContinuePathOptions& a, const PathStep& s,
                     const std::string& mc_failure) {
  std::ostringstream line;
  line << "step " << s.step << " " << a.param << " = " << s.value << ": "
       << (s.accepted ? "accepted" : "rejected") << ", " << s.iterations << " iterations, residual "
       << s.residual << (s.message.empty() ? "" : " (" + s.message + ")")
       << (mc_failure.empty() ? "" : "; " + mc_failure) << "\n";
  return line.str();
}

void write_status(const std::filesystem::path& dir, const ContinuePathOptions& a,
                  const ContinuationResult* r, const char* unfinished = "running") {
  nlohmann::json j{{"arguments", arguments_json(a)}};
  if (r == nullptr) {
    j["status"] = unfinished;
  } else {
    j["status"] = r->completed ? "completed" : "stopped";
    j["reason"] = r->reason;
    j["events"] = r->events;
    j["accepted"] = r->accepted;
    j["rejected"] = r->rejected;
    j["wall_s"] = r->wall_s;
  }
  write_file_atomically((dir / "continuation.json").string(), j.dump(2) + "\n");
}

}  // namespace

ContinuePathSummary continue_path(const ContinuePathOptions& options,
                                  const PathProgress& progress) {
  const auto t0 = Clock::now();
  PathSetup s(options);
  // --max-wall bounds the whole run: the start's solve and the path after it.
  s.options.direct.ipopt.max_wall_s = std::min(s.options.direct.ipopt.max_wall_s, s.args.max_wall);
  s.options.indirect.newton.max_wall_s =
      std::min(s.options.indirect.newton.max_wall_s, s.args.max_wall);

  const bool resuming = !s.args.resume.empty();
  PathFiles files{s.args.out, PathRow::header(*s.base.ocp), {}, {}};
  Resume r;
  if (resuming) {
    r = resume_from(s, files);
  } else {
    ensure_directory(s.args.out);
    r.start = first_point(s);
  }
  write_status(files.dir, s.args, nullptr);

  const ContinuationOptions& o = s.options;
  const double tau_span = std::abs(o.geometric ? std::log(o.to / o.from) : o.to - o.from);
  const auto fraction_done = [&](double value) {
    return tau_span > 0
               ? std::abs(o.geometric ? std::log(value / o.from) : value - o.from) / tau_span
               : 1.0;
  };
  const StepCallback on_step = [&](const PathStep& step) {
    PathRow row;
    row.step = step.step;
    row.value = step.value;
    row.accepted = step.accepted;
    row.converged = step.converged;
    row.std.assign(static_cast<std::size_t>(s.base.ocp->nx()), std::nan(""));
    row.iterations = step.iterations;
    row.residual = step.residual;
    row.step_size = step.step_size;
    row.wall_s = step.wall_s;
    row.predictor_error = step.predictor_error;
    row.next_step_size = step.next_step_size;
    // A resumed path's start is already the last row of path.csv.
    if (!resuming || step.message != "start") {
      const std::string mc_failure =
          step.point != nullptr ? write_step(s, step, files.dir, row) : std::string();
      files.append(row, log_line(s.args, step, mc_failure));
    }
    if (progress) progress(step, fraction_done(step.value));
  };
  ContinuePathSummary summary;
  summary.dir = files.dir;
  s.options.max_wall_s = std::max(1e-9, s.args.max_wall - seconds_since(t0));
  try {
    summary.result =
        continue_solution(s.ocp_at, *r.start, s.options, on_step,
                          r.before_start ? &*r.before_start : nullptr, r.first_index, r.step_size);
  } catch (const Interrupted&) {
    write_status(files.dir, s.args, nullptr, "interrupted");
    throw;
  }
  write_status(files.dir, s.args, &summary.result);
  return summary;
}

}  // namespace statlin
