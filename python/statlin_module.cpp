// statlin._statlin: the binding of the library entry points (studies/) that
// the package statlin (python/statlin/*.py) wraps. Each function converts its
// arguments, releases the GIL, calls one entry point and converts the result;
// the arguments are checked by the library, whose InputError becomes
// ValueError with the command line's message.
//
// Ctrl-C: a long call installs a SIGINT handler that sets the stop flag of
// the library's loops (IPOPT iterations, Newton evaluations, Monte Carlo
// samples, continuation steps), restores the previous handler when it
// returns, and then raises KeyboardInterrupt. Nothing is written by an
// interrupted call (a continuation keeps the steps it accepted, each complete).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "core/version.hpp"
#include "io/atomic_file.hpp"
#include "io/control_file.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "studies/continue_path.hpp"
#include "studies/simulate.hpp"
#include "studies/solution_files.hpp"
#include "studies/solve_arguments.hpp"
#include "studies/sweep.hpp"

namespace py = pybind11;

namespace statlin::python {

namespace {

// A signal handler can reach only a global; the library itself keeps none (it
// is handed a pointer to this flag).
std::atomic<bool> sigint_received{false};
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void on_sigint(int) {
  sigint_received.store(true);
}

bool in_main_thread() {
  const py::object threading = py::module_::import("threading");
  return threading.attr("current_thread")().is(threading.attr("main_thread")());
}

// SIGINT sets the flag while this lives (only in the main thread, where
// Python itself takes Ctrl-C); the previous handler comes back with it.
class SigintScope {
 public:
  SigintScope() {
    if (!in_main_thread()) return;
    sigint_received.store(false);
    struct sigaction action = {};
    action.sa_handler = on_sigint;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART;  // a file write in progress completes
    installed_ = sigaction(SIGINT, &action, &previous_) == 0;
  }
  ~SigintScope() { restore(); }
  SigintScope(const SigintScope&) = delete;
  SigintScope& operator=(const SigintScope&) = delete;
  StopFlag flag() const { return installed_ ? &sigint_received : nullptr; }
  bool interrupted() const { return installed_ && sigint_received.load(); }
  void restore() {
    if (installed_) sigaction(SIGINT, &previous_, nullptr);
    installed_ = false;
  }

 private:
  bool installed_ = false;
  struct sigaction previous_ = {};
};

[[noreturn]] void raise_keyboard_interrupt() {
  PyErr_SetNone(PyExc_KeyboardInterrupt);
  throw py::error_already_set();
}

// f(stop) without the GIL; KeyboardInterrupt when Ctrl-C came during the call
// (whether or not the library had stopped yet: its result is dropped).
template <class F>
auto interruptible(F&& f) -> decltype(f(StopFlag{})) {
  SigintScope scope;
  using Result = decltype(f(StopFlag{}));
  std::optional<Result> result;
  bool stopped = false;
  {
    py::gil_scoped_release release;
    try {
      result.emplace(f(scope.flag()));
    } catch (const Interrupted&) {
      stopped = true;
    }
  }
  const bool interrupted = scope.interrupted() || stopped;
  scope.restore();
  if (interrupted) raise_keyboard_interrupt();
  return std::move(*result);
}

// The problem a config specification stands for: a name or file (as the CLI's
// CONFIG argument) or TOML text, then the `--set` assignments in order.
struct ConfigSpec {
  std::string source;
  bool is_toml = false;
  std::vector<std::string> overrides;
  ProblemInstance load() const {
    return is_toml ? load_problem_from_toml(source, "config", overrides)
                   : load_problem(source, overrides);
  }
};

// Rows of a matrix stored column-wise (nz x N) as an (N, nz) array.
py::array_t<double> rows_of(const Eigen::MatrixXd& columns) {
  py::array_t<double> a(
      {static_cast<py::ssize_t>(columns.cols()), static_cast<py::ssize_t>(columns.rows())});
  auto v = a.mutable_unchecked<2>();
  for (Eigen::Index k = 0; k < columns.cols(); ++k)
    for (Eigen::Index i = 0; i < columns.rows(); ++i) v(k, i) = columns(i, k);
  return a;
}

py::array_t<double> vector_of(const Eigen::VectorXd& x) {
  py::array_t<double> a(static_cast<py::ssize_t>(x.size()));
  auto v = a.mutable_unchecked<1>();
  for (Eigen::Index i = 0; i < x.size(); ++i) v(i) = x(i);
  return a;
}

py::array_t<double> vector_of(const std::vector<double>& x) {
  return vector_of(
      Eigen::Map<const Eigen::VectorXd>(x.data(), static_cast<Eigen::Index>(x.size())));
}

// Means (N, nx) and covariances (N, nx, nx) of SL states z (nz x N).
py::tuple moments_of(const Ocp& ocp, const Eigen::MatrixXd& z) {
  const auto N = static_cast<py::ssize_t>(z.cols()), n = static_cast<py::ssize_t>(ocp.nx());
  py::array_t<double> mean({N, n}), cov({N, n, n});
  auto m = mean.mutable_unchecked<2>();
  auto c = cov.mutable_unchecked<3>();
  for (py::ssize_t k = 0; k < N; ++k) {
    const Eigen::VectorXd mk = ocp.mean(z.col(k).data());
    const Eigen::MatrixXd Pk = ocp.covariance(z.col(k).data());
    for (py::ssize_t i = 0; i < n; ++i) {
      m(k, i) = mk(i);
      for (py::ssize_t j = 0; j < n; ++j) c(k, i, j) = Pk(i, j);
    }
  }
  return py::make_tuple(mean, cov);
}

// (N, nx) standard deviations from covariances.
py::array_t<double> stds_of(const std::vector<Eigen::MatrixXd>& cov, int n) {
  py::array_t<double> a({static_cast<py::ssize_t>(cov.size()), static_cast<py::ssize_t>(n)});
  auto v = a.mutable_unchecked<2>();
  for (std::size_t k = 0; k < cov.size(); ++k)
    for (int i = 0; i < n; ++i) v(k, i) = std::sqrt(std::max(0.0, cov[k](i, i)));
  return a;
}

// A JSON value of the library's writers as the Python value json.loads gives.
py::object python_of(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::null:
      return py::none();
    case nlohmann::json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
      return py::int_(j.get<std::int64_t>());
    case nlohmann::json::value_t::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case nlohmann::json::value_t::number_float:
      return py::float_(j.get<double>());
    case nlohmann::json::value_t::string:
      return py::str(j.get<std::string>());
    case nlohmann::json::value_t::array: {
      py::list list;
      for (const auto& v : j) list.append(python_of(v));
      return std::move(list);
    }
    case nlohmann::json::value_t::object: {
      py::dict dict;
      for (const auto& [key, v] : j.items()) dict[py::str(key)] = python_of(v);
      return std::move(dict);
    }
    default:
      throw std::logic_error("python_of: a JSON value without a Python counterpart");
  }
}

// ---- solve -------------------------------------------------------------------------

struct Solved {
  ProblemInstance problem;
  Solution solution;

  py::dict data() const {
    const DirectSolution& s = solution.solution;
    const Ocp& ocp = *solution.ocp;
    py::dict d;
    d["problem"] = problem.entry.name;
    d["method"] = s.method;
    d["scheme"] = s.scheme;
    d["converged"] = s.summary.converged;
    d["tf"] = s.tf;
    // The keys of solution.json's blocks (their writers), and the reports.
    d["cost"] = python_of(cost_json(s.cost));
    py::dict summary = python_of(summary_json(s.summary)).cast<py::dict>();
    summary["report"] = s.summary.report();
    if (solution.indirect) summary["indirect_report"] = solution.indirect->summary.report();
    d["summary"] = summary;
    d["state_names"] = ocp.data().state_names;
    d["control_names"] = ocp.control_column_names();
    std::vector<double> t(s.s.size());
    for (std::size_t k = 0; k < t.size(); ++k) t[k] = s.s[k] * s.tf;
    d["t"] = vector_of(t);
    const bool sampled = s.s.size() >= 2;
    const Eigen::MatrixXd z = sampled ? s.z : Eigen::MatrixXd(ocp.nz(), 0);
    const py::tuple mc = moments_of(ocp, z);
    d["mean"] = mc[0];
    d["cov"] = mc[1];
    d["z"] = rows_of(z);
    d["controls"] = rows_of(sampled ? Eigen::MatrixXd(ocp.export_controls(s.z, s.u))
                                    : Eigen::MatrixXd(ocp.nu(), 0));
    d["costate"] = rows_of(sampled ? s.costate : Eigen::MatrixXd(ocp.nz(), 0));
    d["costate0"] = vector_of(s.costate0);
    d["config_toml"] = problem.config.to_toml();
    d["mesh"] = solution.mesh ? python_of(mesh_json(*solution.mesh)) : py::none();
    d["strategy"] = solution.strategy ? python_of(strategy_json(*solution.strategy)) : py::none();
    return d;
  }
};

Solved solve_config(const ConfigSpec& spec, const SolveArguments& arguments) {
  return interruptible([&](StopFlag stop) {
    Solved out{spec.load(), {}};
    out.solution = solve_with_arguments(out.problem, arguments, stop);
    return out;
  });
}

// A solution.json read back: the file's text and the moments of its z (the
// rest is JSON the package reads itself).
py::dict read_solution_file(const std::string& path) {
  const StoredSolution stored = read_solution(path);
  const ProblemInstance problem = load_problem_from_toml(stored.config_toml, path);
  if (stored.guess.z.rows() != problem.ocp->nz())
    throw InputError(path + ": state dimension differs");  // as studies/simulate.cpp
  py::dict d;
  const py::tuple mc = moments_of(*problem.ocp, stored.guess.z);
  d["mean"] = mc[0];
  d["cov"] = mc[1];
  d["state_names"] = problem.ocp->data().state_names;
  d["control_names"] = problem.ocp->control_column_names();
  return d;
}

// ---- simulate and Monte Carlo -------------------------------------------------------

void put_monte_carlo(py::dict& d, const Ocp& ocp, const MonteCarloResult& r,
                     const MomentErrors& e) {
  d["mc_t"] = vector_of(r.t);
  d["mc_mean"] = rows_of(r.mean);
  d["mc_std"] = stds_of(r.cov, ocp.nx());
  const auto M = static_cast<py::ssize_t>(r.cov.size()), n = static_cast<py::ssize_t>(ocp.nx());
  py::array_t<double> cov({M, n, n});
  auto c = cov.mutable_unchecked<3>();
  for (py::ssize_t k = 0; k < M; ++k)
    for (py::ssize_t i = 0; i < n; ++i)
      for (py::ssize_t j = 0; j < n; ++j) c(k, i, j) = r.cov[k](i, j);
  d["mc_cov"] = cov;
  d["final_mean"] = vector_of(r.final_mean);
  d["final_std"] = vector_of(r.final_std);
  d["final_mean_ci"] = vector_of(r.final_mean_ci);
  d["final_std_ci"] = vector_of(r.final_std_ci);
  d["u_norm_min"] = vector_of(r.control_norm_min);
  d["u_norm_mean"] = vector_of(r.control_norm_mean);
  d["u_norm_max"] = vector_of(r.control_norm_max);
  d["rel_err_mean"] = vector_of(e.rel_err_mean);
  d["rel_err_cov"] = vector_of(e.rel_err_cov);
  d["sl_mean"] = rows_of(e.sl_mean);
  d["sl_std"] = rows_of(e.sl_std);
  d["max_rel_err_mean"] = e.max_rel_err_mean;
  d["max_rel_err_cov"] = e.max_rel_err_cov;
  d["max_err_mean_over_std"] = e.max_err_mean_over_std;
  d["wall_s"] = r.wall_s;
  d["samples"] = r.options.samples;
  d["seed"] = r.options.seed;
}

struct Simulated {
  ProblemInstance problem;  // in the exported form
  Simulation simulation;

  py::dict data() const {
    const Ocp& ocp = *problem.ocp;
    py::dict d;
    d["state_names"] = ocp.data().state_names;
    d["control_names"] = ocp.control_column_names();
    d["t"] = vector_of(simulation.sl.t());
    const py::tuple m = moments_of(ocp, simulation.sl.z);
    d["mean"] = m[0];
    d["cov"] = m[1];
    d["controls"] = rows_of(simulation.sl.u);
    if (simulation.mc) put_monte_carlo(d, ocp, *simulation.mc, *simulation.errors);
    return d;
  }
  void write(const std::string& dir) const {
    py::gil_scoped_release release;
    write_simulation_files(dir, problem, simulation);
  }
};

Simulated simulate_config(const ConfigSpec& spec, const std::vector<double>& t,
                          const py::array_t<double, py::array::c_style | py::array::forcecast>& u,
                          const MonteCarloArguments& arguments) {
  if (u.ndim() != 2) throw InputError("controls: expected a 2-D array (times x controls)");
  const auto view = u.unchecked<2>();
  Eigen::MatrixXd values(view.shape(1), view.shape(0));
  for (py::ssize_t k = 0; k < view.shape(0); ++k)
    for (py::ssize_t i = 0; i < view.shape(1); ++i) values(i, k) = view(k, i);
  return interruptible([&](StopFlag stop) {
    const MonteCarloOptions options = monte_carlo_options(arguments, stop);
    // The controls are in the exported (absolute) parametrisation, as in a control file.
    Simulated out{in_exported_form(spec.load()), {}};
    const ControlFile control = control_from_samples(t, values, *out.problem.ocp, "controls");
    out.simulation = simulate(out.problem.ocp, control.law, control.tf, options);
    return out;
  });
}

struct MonteCarloRun {
  MonteCarloStudy study;

  py::dict data() const {
    py::dict d;
    d["state_names"] = study.problem.ocp->data().state_names;
    put_monte_carlo(d, *study.problem.ocp, study.result, study.errors);
    d["json"] = study.json.dump();
    return d;
  }
  void write(const std::string& dir) const {
    py::gil_scoped_release release;
    write_monte_carlo_files(dir, study);
  }
};

MonteCarloRun monte_carlo_file(const std::string& path, const MonteCarloArguments& arguments,
                               bool record_path) {
  return interruptible([&](StopFlag stop) {
    const MonteCarloOptions options = monte_carlo_options(arguments, stop);
    if (options.samples == 0) throw InputError("--samples must be at least 2");
    MonteCarloRun out{monte_carlo(path, options)};
    if (!record_path) out.study.json["solution"] = nullptr;  // a temporary file
    return out;
  });
}

// ---- continuation -------------------------------------------------------------------

py::dict continue_config(ContinuePathOptions options) {
  const ContinuePathSummary summary = interruptible([&](StopFlag stop) {
    options.stop = stop;
    return continue_path(options);
  });
  const ContinuationResult& r = summary.result;
  py::dict d;
  d["completed"] = r.completed;
  d["reason"] = r.reason;
  d["events"] = r.events;
  d["accepted"] = r.accepted;
  d["rejected"] = r.rejected;
  d["wall_s"] = r.wall_s;
  d["dir"] = summary.dir.string();
  return d;
}

// ---- sweep ---------------------------------------------------------------------------

py::dict sweep_config(SweepOptions options) {
  const SweepSummary summary = interruptible([&](StopFlag stop) {
    options.stop = stop;
    return run_sweep(options);
  });
  py::dict d;
  d["points"] = summary.rows.size();
  d["computed"] = summary.computed;
  d["resumed"] = summary.resumed;
  d["dir"] = summary.dir.string();
  return d;
}

}  // namespace

}  // namespace statlin::python

PYBIND11_MODULE(_statlin, m) {
  using namespace statlin;
  using namespace statlin::python;
  m.doc() = "statlin's C++ binding; use the package `statlin`";
  m.attr("version") = kVersion;

  static py::exception<SolverError> solver_error(m, "SolverError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const SolverError& e) {
      solver_error(e.what());
    } catch (const OutputError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const Interrupted&) {
      PyErr_SetNone(PyExc_KeyboardInterrupt);
    }
  });

  m.def("problems", [] {
    std::vector<std::string> names;
    for (const auto& e : problem_registry()) names.push_back(e.name);
    return names;
  });
  m.def("problem_info", [](const std::string& name) {
    const ProblemEntry e = checked_entry(find_problem(name));
    py::dict d;
    d["name"] = e.name;
    d["summary"] = e.summary;
    d["continuable"] = e.continuable;
    d["default_config"] = e.default_config;
    return d;
  });

  py::class_<ConfigSpec>(m, "ConfigSpec")
      .def(py::init<std::string, bool, std::vector<std::string>>())
      .def_readonly("source", &ConfigSpec::source)
      .def_readonly("is_toml", &ConfigSpec::is_toml)
      .def_readonly("overrides", &ConfigSpec::overrides);
  m.def("load_config", [](const ConfigSpec& spec) {
    const ProblemInstance p = spec.load();
    py::dict d;
    d["problem"] = p.entry.name;
    d["toml"] = p.config.to_toml();
    d["json"] = p.config.to_json().dump();
    d["continuable"] = p.entry.continuable;
    return d;
  });

  py::class_<SolveArguments>(m, "SolveArguments")
      .def(py::init<>())
      .def_readwrite("method", &SolveArguments::method)
      .def_readwrite("scheme", &SolveArguments::scheme)
      .def_readwrite("init", &SolveArguments::init)
      .def_readwrite("nodes", &SolveArguments::nodes)
      .def_readwrite("max_iter", &SolveArguments::max_iter)
      .def_readwrite("print_level", &SolveArguments::print_level)
      .def_readwrite("arcs", &SolveArguments::arcs)
      .def_readwrite("threads", &SolveArguments::threads)
      .def_readwrite("max_wall", &SolveArguments::max_wall)
      .def_readwrite("tol", &SolveArguments::tol)
      .def_readwrite("lbfgs", &SolveArguments::lbfgs)
      .def_readwrite("no_scaling", &SolveArguments::no_scaling)
      .def_readwrite("relaxed", &SolveArguments::relaxed)
      .def_readwrite("fd_hessian", &SolveArguments::fd_hessian)
      .def_readwrite("chattering_pieces", &SolveArguments::chattering_pieces)
      .def_readwrite("lbfgs_history", &SolveArguments::lbfgs_history)
      .def_readwrite("ipopt_options", &SolveArguments::ipopt_options)
      .def_readwrite("mesh_tol", &SolveArguments::mesh_tol)
      .def_readwrite("max_nodes", &SolveArguments::max_nodes)
      .def_readwrite("strategy", &SolveArguments::strategy)
      .def_readwrite("coarse_nodes", &SolveArguments::coarse_nodes);

  py::class_<MonteCarloArguments>(m, "MonteCarloArguments")
      .def(py::init<>())
      .def_readwrite("samples", &MonteCarloArguments::samples)
      .def_readwrite("seed", &MonteCarloArguments::seed)
      .def_readwrite("threads", &MonteCarloArguments::threads)
      .def_readwrite("steps", &MonteCarloArguments::steps)
      .def_readwrite("outputs", &MonteCarloArguments::outputs)
      .def_readwrite("paths", &MonteCarloArguments::paths);

  py::class_<ContinuePathOptions>(m, "ContinuePathOptions")
      .def(py::init<>())
      .def_readwrite("config", &ContinuePathOptions::config)
      .def_readwrite("param", &ContinuePathOptions::param)
      .def_readwrite("method", &ContinuePathOptions::method)
      .def_readwrite("init", &ContinuePathOptions::init)
      .def_readwrite("out", &ContinuePathOptions::out)
      .def_readwrite("resume", &ContinuePathOptions::resume)
      .def_readwrite("predictor", &ContinuePathOptions::predictor)
      .def_readwrite("steps", &ContinuePathOptions::steps)
      .def_readwrite("scheme", &ContinuePathOptions::scheme)
      .def_readwrite("from_", &ContinuePathOptions::from)
      .def_readwrite("to", &ContinuePathOptions::to)
      .def_readwrite("max_steps", &ContinuePathOptions::max_steps)
      .def_readwrite("nodes", &ContinuePathOptions::nodes)
      .def_readwrite("arcs", &ContinuePathOptions::arcs)
      .def_readwrite("first_step", &ContinuePathOptions::first_step)
      .def_readwrite("min_step", &ContinuePathOptions::min_step)
      .def_readwrite("max_step", &ContinuePathOptions::max_step)
      .def_readwrite("max_wall", &ContinuePathOptions::max_wall)
      .def_readwrite("arclength", &ContinuePathOptions::arclength)
      .def_readwrite("mc_samples", &ContinuePathOptions::mc_samples)
      .def_readwrite("mc_seed", &ContinuePathOptions::mc_seed)
      .def_readwrite("mc_threads", &ContinuePathOptions::mc_threads)
      .def_readwrite("overrides", &ContinuePathOptions::overrides)
      .def_readwrite("threads", &ContinuePathOptions::threads);

  py::class_<SweepOptions>(m, "SweepOptions")
      .def(py::init<>())
      .def_readwrite("config", &SweepOptions::config)
      .def_readwrite("overrides", &SweepOptions::overrides)
      .def_property(
          "grid",
          [](const SweepOptions& o) {
            std::vector<std::pair<std::string, std::vector<std::string>>> g;
            for (const auto& a : o.grid) g.emplace_back(a.key, a.values);
            return g;
          },
          [](SweepOptions& o,
             const std::vector<std::pair<std::string, std::vector<std::string>>>& g) {
            o.grid.clear();
            for (const auto& [key, values] : g) o.grid.push_back(SweepAxis{key, values});
          })
      .def_readwrite("solve", &SweepOptions::solve)
      .def_readwrite("along_key", &SweepOptions::along_key)
      .def_readwrite("along_from", &SweepOptions::along_from)
      .def_readwrite("along_to", &SweepOptions::along_to)
      .def_readwrite("mc_samples", &SweepOptions::mc_samples)
      .def_readwrite("mc_seed", &SweepOptions::mc_seed)
      .def_readwrite("mc_threads", &SweepOptions::mc_threads)
      .def_readwrite("out", &SweepOptions::out)
      .def_readwrite("resume", &SweepOptions::resume);
  m.def("sweep", &sweep_config);

  py::class_<Solved>(m, "Solved")
      .def("data", &Solved::data)
      .def("write", [](const Solved& s, const std::string& dir) {
        py::gil_scoped_release release;
        write_solution_files(dir, s.problem, s.solution);
      });
  m.def("solve", &solve_config);
  // The files of a solution read back, written again by the library's writer
  // (the directory, then each file atomically), with its messages.
  m.def("write_files",
        [](const std::string& dir, const std::vector<std::pair<std::string, std::string>>& files) {
          py::gil_scoped_release release;
          ensure_directory(dir);
          for (const auto& [name, text] : files)
            write_file_atomically((std::filesystem::path(dir) / name).string(), text);
        });
  m.def("read_solution", &read_solution_file);

  py::class_<Simulated>(m, "Simulated")
      .def("data", &Simulated::data)
      .def("write", &Simulated::write);
  m.def("simulate", &simulate_config);
  py::class_<MonteCarloRun>(m, "MonteCarloRun")
      .def("data", &MonteCarloRun::data)
      .def("write", &MonteCarloRun::write);
  m.def("monte_carlo", &monte_carlo_file);
  m.def("continue_path", &continue_config);
}
