#include "studies/sweep.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "io/atomic_file.hpp"
#include "problems/registry.hpp"
#include "studies/continue_path.hpp"
#include "studies/simulate.hpp"
#include "studies/solution_files.hpp"

namespace statlin {

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SweepAxis, key, values)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SolveArguments, method, scheme, init, nodes, max_iter,
                                   print_level, arcs, threads, max_wall, tol, lbfgs, no_scaling,
                                   relaxed, fd_hessian, chattering_pieces, lbfgs_history,
                                   ipopt_options)

namespace {

namespace fs = std::filesystem;

std::string number_text(double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", value);
  return buf;
}

// A CSV field: quoted (with doubled quotes) when it holds a comma, a quote or
// a line break.
std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string q = "\"";
  for (char c : text) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// JSON has no NaN: null stands for it.
nlohmann::json number_json(double value) {
  return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr);
}
double json_number(const nlohmann::json& j) {
  return j.is_number() ? j.get<double>() : std::nan("");
}

long point_count(const std::vector<SweepAxis>& grid) {
  long n = 1;
  for (const auto& a : grid) n *= static_cast<long>(a.values.size());
  return n;
}

// Point k's values, the last axis varying fastest.
std::vector<std::string> point_values(const std::vector<SweepAxis>& grid, long k) {
  std::vector<std::string> values(grid.size());
  for (std::size_t i = grid.size(); i-- > 0;) {
    const long n = static_cast<long>(grid[i].values.size());
    values[i] = grid[i].values[static_cast<std::size_t>(k % n)];
    k /= n;
  }
  return values;
}

std::vector<std::string> point_overrides(const SweepOptions& o,
                                         const std::vector<std::string>& values) {
  std::vector<std::string> ov = o.overrides;
  for (std::size_t i = 0; i < o.grid.size(); ++i) ov.push_back(o.grid[i].key + "=" + values[i]);
  return ov;
}

bool along(const SweepOptions& o) {
  return !o.along_key.empty();
}

fs::path point_dir(const SweepOptions& o, long k) {
  return fs::path(o.out) / ("point-" + std::to_string(k));
}

// Everything checked before anything is written; returns the base problem (the
// config with its overrides, and --along's key at `from`).
ProblemInstance validated(const SweepOptions& o) {
  if (o.config.empty()) throw InputError("sweep: CONFIG is required (or --resume DIR)");
  if (o.out.empty()) throw InputError("sweep: --out is required");
  if (o.grid.empty()) throw InputError("sweep: --grid key=v1,v2,... is required");
  const ProblemInstance base = load_problem(o.config, o.overrides);
  if (along(o)) {
    const auto& c = base.entry.continuable;
    if (std::find(c.begin(), c.end(), o.along_key) == c.end()) {
      std::string list;
      for (const auto& k : c) list += (list.empty() ? "" : ", ") + k;
      throw InputError("--along '" + o.along_key + "' is not continuable for " + base.entry.name +
                       " (continuable: " + (list.empty() ? "none" : list) + ")");
    }
  }
  std::vector<std::string> seen;
  for (const auto& axis : o.grid) {
    if (axis.key.empty() || axis.values.empty()) throw InputError("--grid: expected key=v1,v2,...");
    if (std::find(seen.begin(), seen.end(), axis.key) != seen.end())
      throw InputError("--grid: key '" + axis.key + "' given twice");
    seen.push_back(axis.key);
    if (!base.config.has(axis.key))
      throw InputError("--grid: unknown key '" + axis.key + "' for " + base.entry.name +
                       " (see `statlin problems " + base.entry.name + "`)");
    if (axis.key == o.along_key)
      throw InputError("--grid: key '" + axis.key + "' is also the --along key");
    for (const auto& v : axis.values) {
      if (v.empty()) throw InputError("--grid " + axis.key + ": an empty value");
      std::vector<std::string> ov = o.overrides;
      ov.push_back(axis.key + "=" + v);
      try {
        load_problem(o.config, ov);
      } catch (const InputError& e) {
        throw InputError("--grid " + axis.key + "=" + v + ": " + e.what());
      }
    }
  }
  solve_options(o.solve, base.config);
  MonteCarloArguments mc;
  mc.samples = o.mc_samples;
  mc.seed = o.mc_seed;
  mc.threads = o.mc_threads;
  monte_carlo_options(mc);
  if (!along(o)) return base;
  if (!std::isfinite(o.along_from) || !std::isfinite(o.along_to))
    throw InputError("--along: from and to must be finite numbers");
  if (o.solve.method != "direct" && o.solve.method != "indirect")
    throw InputError("--along needs --method direct or indirect");
  if (o.solve.relaxed) throw InputError("--along does not follow a --relaxed solve");
  std::vector<std::string> ov = o.overrides;
  ov.push_back(o.along_key + "=" + number_text(o.along_to));
  load_problem(o.config, ov);
  ov.back() = o.along_key + "=" + number_text(o.along_from);
  return load_problem(o.config, ov);
}

nlohmann::json read_json(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot read");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string() + ": " + e.what());
  }
}

// The row's values from a point's final solution.json.
void fill_from_solution(const nlohmann::json& j, SweepRow& row) {
  row.converged = j.value("converged", false) ? 1.0 : 0.0;
  row.tf = json_number(j.value("tf", nlohmann::json()));
  if (j.contains("cost")) {
    const auto& c = j.at("cost");
    row.cost = json_number(c.value("total", nlohmann::json()));
    row.fuel = json_number(c.value("fuel", nlohmann::json()));
    row.terminal_cov = json_number(c.value("terminal_cov", nlohmann::json()));
    row.running_cov = json_number(c.value("running_cov", nlohmann::json()));
    row.regularization = json_number(c.value("regularization", nlohmann::json()));
  }
  if (j.contains("final_std"))
    for (std::size_t i = 0; i < row.std.size() && i < j.at("final_std").size(); ++i)
      row.std[i] = json_number(j.at("final_std")[i]);
  if (j.contains("iterations"))
    row.iterations = json_number(j.at("iterations"));
  else if (j.contains("summary"))
    row.iterations = json_number(j.at("summary").value("iterations", nlohmann::json()));
}

// Runs point k into DIR/point-<k>/ (emptied first: what a killed run left is
// redone) and returns its record; point.json is written last.
SweepRow run_point(const SweepOptions& o, long k, std::size_t nx) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path dir = point_dir(o, k);
  fs::remove_all(dir);
  // Outside the point's failures: a folder that cannot be made stops the sweep.
  ensure_directory(dir.string());
  SweepRow row;
  row.index = k;
  row.rank = o.group.rank;
  row.values = point_values(o.grid, k);
  row.std.assign(nx, std::nan(""));
  try {
    std::vector<std::string> ov = point_overrides(o, row.values);
    std::vector<std::string> solve_ov = ov;
    if (along(o)) solve_ov.push_back(o.along_key + "=" + number_text(o.along_from));
    ProblemInstance problem = load_problem(o.config, solve_ov);
    const Solution solution = solve_with_arguments(problem, o.solve, o.stop);
    write_solution_files(dir, problem, solution);
    fs::path final_file = dir / "solution.json";
    if (!solution.converged()) {
      row.status = "not_converged";
      row.reason = solution.solution.summary.termination;
    } else if (along(o)) {
      ContinuePathOptions c;
      c.config = o.config;
      c.overrides = ov;
      c.param = o.along_key;
      c.from = o.along_from;
      c.to = o.along_to;
      c.method = o.solve.method;
      c.init = final_file.string();
      c.out = (dir / "path").string();
      c.nodes = o.solve.nodes;
      c.scheme = o.solve.scheme;
      c.arcs = shooting_arcs(o.solve, problem.config);
      c.threads = o.solve.threads;
      c.stop = o.stop;
      const ContinuePathSummary path = continue_path(c);
      int last = -1;
      for (const auto& s : path.result.steps)
        if (s.accepted) last = s.step;
      if (last >= 0) final_file = dir / "path" / ("step-" + std::to_string(last)) / "solution.json";
      if (!path.result.completed) {
        row.status = "not_converged";
        row.reason = "the path stopped: " + path.result.reason;
      }
    }
    const nlohmann::json j = read_json(final_file);
    fill_from_solution(j, row);
    if (row.status.empty() && o.mc_samples > 0) {
      MonteCarloArguments a;
      a.samples = o.mc_samples;
      a.seed = o.mc_seed;
      a.threads = o.mc_threads;
      const MonteCarloOptions mco = monte_carlo_options(a, o.stop);
      const MonteCarloStudy study = [&] {
        try {
          return monte_carlo(final_file.string(), mco);
        } catch (const SolverError& e) {
          throw SolverError(std::string("Monte Carlo: ") + e.what());
        }
      }();
      write_monte_carlo_files(dir, study);
      row.mc_max_rel_err_mean = study.json.at("max_rel_err_mean").get<double>();
      row.mc_max_rel_err_cov = study.json.at("max_rel_err_cov").get<double>();
    }
    if (row.status.empty()) row.status = "converged";
  } catch (const InputError& e) {
    row.status = "refused";
    row.reason = e.what();
  } catch (const SolverError& e) {
    row.status = "failed";
    row.reason = e.what();
  }
  if (row.status != "converged") row.converged = 0;
  row.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_file_atomically((dir / "point.json").string(), to_json(row).dump(2) + "\n");
  return row;
}

// Point k's record when its point.json is complete and belongs to this sweep's
// point k; otherwise the point is (re)done.
bool stored_row(const SweepOptions& o, long k, SweepRow& row) {
  const fs::path file = point_dir(o, k) / "point.json";
  if (!fs::exists(file)) return false;
  try {
    row = sweep_row_from_json(read_json(file));
  } catch (const std::exception&) {
    return false;
  }
  return row.index == k && row.values == point_values(o.grid, k);
}

// --resume DIR: the arguments stored in DIR, the files in DIR.
SweepOptions resumed(const SweepOptions& given) {
  SweepOptions o = stored_sweep_arguments(given.resume, given);
  if (!given.out.empty() && fs::absolute(given.out) != fs::absolute(given.resume))
    throw InputError("--resume continues in its own directory; drop --out or give the same");
  o.out = given.resume;
  return o;
}

std::vector<char> bytes_of(const nlohmann::json& j) {
  const std::string s = j.dump();
  return {s.begin(), s.end()};
}

}  // namespace

SweepAxis parse_grid_axis(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
    throw InputError("--grid '" + text + "': expected key=v1,v2,...");
  SweepAxis axis;
  axis.key = text.substr(0, eq);
  std::stringstream values(text.substr(eq + 1));
  std::string v;
  while (std::getline(values, v, ',')) {
    if (v.empty()) throw InputError("--grid '" + text + "': an empty value");
    axis.values.push_back(v);
  }
  if (text.back() == ',') throw InputError("--grid '" + text + "': an empty value");
  return axis;
}

void parse_along(const std::string& text, SweepOptions& options) {
  const auto a = text.find(':');
  const auto b = a == std::string::npos ? a : text.find(':', a + 1);
  const auto bad = [&] { return InputError("--along '" + text + "': expected key:from:to"); };
  if (a == std::string::npos || b == std::string::npos || a == 0) throw bad();
  const auto number = [&](const std::string& s) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(s, &used);
    } catch (const std::exception&) {
      throw bad();
    }
    if (used != s.size() || !std::isfinite(x)) throw bad();
    return x;
  };
  options.along_key = text.substr(0, a);
  options.along_from = number(text.substr(a + 1, b - a - 1));
  options.along_to = number(text.substr(b + 1));
}

nlohmann::json sweep_arguments_json(const SweepOptions& o) {
  nlohmann::json j;
  j["config"] = o.config;
  j["overrides"] = o.overrides;
  j["grid"] = o.grid;
  j["solve"] = o.solve;
  j["along"] =
      along(o) ? nlohmann::json{{"key", o.along_key}, {"from", o.along_from}, {"to", o.along_to}}
               : nlohmann::json(nullptr);
  j["mc_samples"] = o.mc_samples;
  j["mc_seed"] = o.mc_seed;
  j["mc_threads"] = o.mc_threads;
  return j;
}

SweepOptions stored_sweep_arguments(const std::string& dir, SweepOptions o) {
  const fs::path file = fs::path(dir) / "sweep.json";
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot read (is " + dir + " a sweep?)");
  try {
    const nlohmann::json j = nlohmann::json::parse(in).at("arguments");
    j.at("config").get_to(o.config);
    j.at("overrides").get_to(o.overrides);
    j.at("grid").get_to(o.grid);
    j.at("solve").get_to(o.solve);
    const auto& a = j.at("along");
    if (a.is_null()) {
      o.along_key.clear();
    } else {
      a.at("key").get_to(o.along_key);
      a.at("from").get_to(o.along_from);
      a.at("to").get_to(o.along_to);
    }
    j.at("mc_samples").get_to(o.mc_samples);
    j.at("mc_seed").get_to(o.mc_seed);
    j.at("mc_threads").get_to(o.mc_threads);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file.string() + ": " + e.what());
  }
  return o;
}

nlohmann::json to_json(const SweepRow& r) {
  nlohmann::json std_f = nlohmann::json::array();
  for (double s : r.std) std_f.push_back(number_json(s));
  return {{"index", r.index},
          {"values", r.values},
          {"status", r.status},
          {"reason", r.reason},
          {"converged", r.converged},
          {"tf", number_json(r.tf)},
          {"cost",
           {{"total", number_json(r.cost)},
            {"fuel", number_json(r.fuel)},
            {"terminal_cov", number_json(r.terminal_cov)},
            {"running_cov", number_json(r.running_cov)},
            {"regularization", number_json(r.regularization)}}},
          {"final_std", std_f},
          {"iterations", number_json(r.iterations)},
          {"wall_s", r.wall_s},
          {"mc_max_rel_err_mean", number_json(r.mc_max_rel_err_mean)},
          {"mc_max_rel_err_cov", number_json(r.mc_max_rel_err_cov)},
          {"rank", r.rank}};
}

SweepRow sweep_row_from_json(const nlohmann::json& j) {
  SweepRow r;
  j.at("index").get_to(r.index);
  j.at("values").get_to(r.values);
  j.at("status").get_to(r.status);
  j.at("reason").get_to(r.reason);
  r.converged = json_number(j.at("converged"));
  r.tf = json_number(j.at("tf"));
  const auto& c = j.at("cost");
  r.cost = json_number(c.at("total"));
  r.fuel = json_number(c.at("fuel"));
  r.terminal_cov = json_number(c.at("terminal_cov"));
  r.running_cov = json_number(c.at("running_cov"));
  r.regularization = json_number(c.at("regularization"));
  for (const auto& s : j.at("final_std")) r.std.push_back(json_number(s));
  r.iterations = json_number(j.at("iterations"));
  r.wall_s = json_number(j.at("wall_s"));
  r.mc_max_rel_err_mean = json_number(j.at("mc_max_rel_err_mean"));
  r.mc_max_rel_err_cov = json_number(j.at("mc_max_rel_err_cov"));
  r.rank = j.value("rank", 0);
  return r;
}

std::string format_sweep_csv(const SweepSummary& s) {
  std::string out = "point";
  for (const auto& k : s.keys) out += "," + csv_field("grid." + k);
  out += ",status,converged,tf,cost,fuel,terminal_cov,running_cov,regularization";
  for (const auto& n : s.state_names) out += ",std_" + n;
  out += ",iterations,wall_s,mc_max_rel_err_mean,mc_max_rel_err_cov,reason\n";
  for (const SweepRow& r : s.rows) {
    out += std::to_string(r.index);
    for (const auto& v : r.values) out += "," + csv_field(v);
    out += "," + r.status;
    for (double x :
         {r.converged, r.tf, r.cost, r.fuel, r.terminal_cov, r.running_cov, r.regularization})
      out += "," + number_text(x);
    for (double x : r.std) out += "," + number_text(x);
    for (double x : {r.iterations, r.wall_s, r.mc_max_rel_err_mean, r.mc_max_rel_err_cov})
      out += "," + number_text(x);
    // One line per row: a reason's line breaks become spaces.
    std::string reason = r.reason;
    std::replace(reason.begin(), reason.end(), '\n', ' ');
    std::replace(reason.begin(), reason.end(), '\r', ' ');
    out += "," + csv_field(reason) + "\n";
  }
  return out;
}

SweepSummary run_sweep(const SweepOptions& options) {
  const SweepOptions o = options.resume.empty() ? options : resumed(options);
  const ProblemInstance base = validated(o);
  const ProcessGroup& group = o.group;
  const long n = point_count(o.grid);
  SweepSummary summary;
  summary.dir = o.out;
  for (const auto& a : o.grid) summary.keys.push_back(a.key);
  summary.state_names = base.ocp->data().state_names;
  const std::size_t nx = static_cast<std::size_t>(base.ocp->nx());

  // Process 0 writes sweep.json before any point; a process that fails here
  // (a directory it cannot create) is reported by the agreement below.
  if (group.rank == 0 && o.resume.empty()) {
    ensure_directory(o.out);
    nlohmann::json j{{"arguments", sweep_arguments_json(o)},
                     {"points", n},
                     {"order", "point k: the last --grid axis varies fastest"}};
    write_file_atomically((fs::path(o.out) / "sweep.json").string(), j.dump(2) + "\n");
  }

  long long local_ticket = 0;
  const auto next = [&]() -> long long {
    return group.next_ticket ? group.next_ticket() : local_ticket++;
  };
  std::vector<SweepRow> mine;
  for (long long k = next(); k < n; k = next()) {
    SweepRow row;
    if (!o.resume.empty() && stored_row(o, static_cast<long>(k), row)) {
      ++summary.resumed;
    } else {
      row = run_point(o, static_cast<long>(k), nx);
      ++summary.computed;
    }
    mine.push_back(std::move(row));
  }

  std::vector<SweepRow> rows = mine;
  if (group.size > 1) {
    const GroupOutcome outcome = group.agree(0);
    if (outcome.status != 0) throw GroupFailed(outcome.status);
    nlohmann::json j = nlohmann::json::array();
    for (const auto& r : mine) j.push_back(to_json(r));
    rows.clear();
    for (const auto& bytes : group.all_gather(bytes_of(j)))
      for (const auto& r : nlohmann::json::parse(bytes.begin(), bytes.end()))
        rows.push_back(sweep_row_from_json(r));
  }
  std::sort(rows.begin(), rows.end(),
            [](const SweepRow& a, const SweepRow& b) { return a.index < b.index; });
  if (static_cast<long>(rows.size()) != n)
    throw std::runtime_error("the sweep's processes returned " + std::to_string(rows.size()) +
                             " of " + std::to_string(n) + " points");
  summary.rows = std::move(rows);
  if (group.rank == 0)
    write_file_atomically((fs::path(o.out) / "sweep.csv").string(), format_sweep_csv(summary));
  return summary;
}

}  // namespace statlin
