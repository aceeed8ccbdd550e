"""The package's functions and result types over the binding statlin._statlin.

Arguments are checked for their Python type here (ValueError naming the
argument); every value check is the library's, with the command line's
message (which names the flag: "--max-iter, --max-wall and --tol must be
positive").
"""
import collections.abc
import csv
import json
import math
import numbers
import os
import shutil
import tempfile

import numpy as np

from . import _statlin

SolverError = _statlin.SolverError
SolverError.__doc__ = "A numerical method failed (integrator, Newton, NLP); the message says where."


class ConvergenceError(SolverError):
    """The solve ended without converging; `solution` is its last iterate."""

    def __init__(self, message, solution):
        super().__init__(message)
        self.solution = solution


# ---- argument checks ------------------------------------------------------------------

_INT32 = (-(2**31), 2**31 - 1)
_INT64 = (-(2**63), 2**63 - 1)


def _is_int(value):
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _int(name, value, bounds=_INT32):
    if not _is_int(value):
        raise ValueError(f"{name} must be an integer, not {value!r}")
    value = int(value)
    if not bounds[0] <= value <= bounds[1]:
        raise ValueError(f"{name} is out of range: {value}")
    return value


def _float(name, value):
    if not isinstance(value, numbers.Real) or isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a number, not {value!r}")
    return float(value)


def _bool(name, value):
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, not {value!r}")
    return bool(value)


def _no_nul(name, value):
    # The library takes C++ strings: a NUL would cut a path (or a message) short.
    if "\0" in value:
        raise ValueError(f"{name} must not contain a NUL character: {value!r}")
    return value


def _str(name, value):
    if not isinstance(value, str):
        raise ValueError(f"{name} must be a string, not {value!r}")
    return _no_nul(name, value)


def _path(name, value):
    if not isinstance(value, (str, os.PathLike)):
        raise ValueError(f"{name} must be a path, not {value!r}")
    value = os.fspath(value)
    if not isinstance(value, str):  # a PathLike of bytes
        raise ValueError(f"{name} must be a path, not {value!r}")
    return _no_nul(name, value)


def _strings(name, value):
    """A list of "name=value" strings from a list of them or a dict."""
    if isinstance(value, collections.abc.Mapping):
        return [f"{_str(name, k)}={_str(name, v) if isinstance(v, str) else v}"
                for k, v in value.items()]
    if isinstance(value, (str, bytes)) or not isinstance(value, collections.abc.Iterable):
        raise ValueError(f"{name} must be a list of 'name=value' strings or a dict, not {value!r}")
    return [_str(name, v) for v in value]


def _set_options(target, options, kinds, what):
    for key, value in options.items():
        kind = kinds.get(key)
        if kind is None:
            raise ValueError(f"unknown {what} option '{key}' (known: {', '.join(sorted(kinds))})")
        setattr(target, kind[0], kind[1](key, value))


# ---- config ---------------------------------------------------------------------------


def _toml_number(key, value):
    if _is_int(value):
        return str(int(value))
    if not isinstance(value, numbers.Real) or isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{key}: expected a number, not {value!r}")
    value = float(value)
    if math.isnan(value):
        raise ValueError(f"{key}: NaN is not a config value")
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(value)


def _toml_value(key, value):
    """A Python value as the text of `--set key=value`."""
    if isinstance(value, str):
        return _no_nul(key, value)  # as on the command line: TOML, else a bare string
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, numbers.Real):
        return _toml_number(key, value)
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise ValueError(f"{key}: expected a 1-D array, got shape {value.shape}")
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_toml_number(key, v) for v in value) + "]"
    raise ValueError(f"{key}: cannot set a config key to {value!r}")


def _assignments(overrides, keywords):
    out = []
    if overrides is not None:
        if isinstance(overrides, collections.abc.Mapping):
            keywords = {**dict(overrides), **keywords}
        elif isinstance(overrides, str):
            out.append(_no_nul("override", overrides))
        elif isinstance(overrides, collections.abc.Iterable):
            out.extend(_str("override", o) for o in overrides)
        else:
            raise ValueError(f"overrides must be a dict or 'key=value' strings, not {overrides!r}")
    for key, value in keywords.items():
        out.append(f"{_str('key', key)}={_toml_value(key, value)}")
    return out


class Config(collections.abc.Mapping):
    """A problem's effective config: its defaults, a file or TOML text, then
    overrides in order (the command line's `--set key=value`). Read-only; a
    mapping of the keys to their values; `set()` returns a new one."""

    def __init__(self, spec):
        info = _statlin.load_config(spec)
        setattr_ = super().__setattr__
        setattr_("_spec", spec)
        setattr_("problem", info["problem"])
        setattr_("toml", info["toml"])
        setattr_("continuable", tuple(info["continuable"]))
        setattr_("_values", json.loads(info["json"]))

    def __setattr__(self, name, value):
        # Read-only: solve() reads the config from its source and overrides,
        # so `cfg.problem = ...` would be silently ignored.
        hint = f" (set({name}=...) returns a changed config)" if name in self._values else ""
        raise AttributeError(f"a Config is read-only: cannot set '{name}'{hint}")

    def __delattr__(self, name):
        raise AttributeError(f"a Config is read-only: cannot delete '{name}'")

    @property
    def overrides(self):
        """The `--set` assignments applied to the source, in order."""
        return tuple(self._spec.overrides)

    def set(self, overrides=None, **keywords):
        """A new config with these keys set: set(eps=0.05), set({"P0": [...]}),
        set(["eps=0.05"]); ValueError naming an unknown key or a wrong value."""
        spec = self._spec
        return Config(_statlin.ConfigSpec(spec.source, spec.is_toml,
                                          list(spec.overrides) + _assignments(overrides, keywords)))

    def __getitem__(self, key):
        return self._values[key]

    def __iter__(self):
        return iter(self._values)

    def __len__(self):
        return len(self._values)

    def __repr__(self):
        values = ", ".join(f"{k}={v!r}" for k, v in self._values.items() if k != "problem")
        return f"statlin.Config({self.problem!r}: {values})"


def config(name_or_toml, overrides=None, **keywords):
    """The config of a built-in problem's name, a TOML file, TOML text, a
    Config or a Solution, with overrides (keywords, a dict or 'key=value'
    strings, applied in order as `--set`)."""
    if isinstance(name_or_toml, Config):
        return name_or_toml.set(overrides, **keywords)
    if isinstance(name_or_toml, Solution):
        return name_or_toml.config.set(overrides, **keywords)
    if isinstance(name_or_toml, os.PathLike):
        name_or_toml = os.fspath(name_or_toml)
    if not isinstance(name_or_toml, str):
        raise ValueError("config: expected a problem name, a TOML file or TOML text, not "
                         f"{name_or_toml!r}")
    _no_nul("config", name_or_toml)
    is_toml = "\n" in name_or_toml or "=" in name_or_toml
    return Config(_statlin.ConfigSpec(name_or_toml, is_toml, _assignments(overrides, keywords)))


def _as_config(value):
    return value if isinstance(value, Config) else config(value)


def problems():
    """The names of the built-in problems."""
    return list(_statlin.problems())


def problem_info(name):
    """A problem's summary, continuable keys and default config (TOML)."""
    return dict(_statlin.problem_info(_str("name", name)))


# ---- solutions ------------------------------------------------------------------------


def _floats(rows):
    return np.array(rows, dtype=float)  # JSON null (a non-finite number) becomes NaN


class Solution:
    """A solution on its nodes: t (N,), mean (N, n), cov (N, n, n), controls
    (N, m) in the exported form (as the files hold them), costate (N, nz), z
    (N, nz), tf, cost, converged, summary and the config it solved."""

    def __init__(self, data, handle=None, files=None, path=None):
        self.problem = data["problem"]
        self.method = data["method"]
        self.scheme = data["scheme"]
        self.converged = bool(data["converged"])
        self.tf = float(data["tf"])
        self.cost = {k: float(v) if v is not None else math.nan for k, v in data["cost"].items()}
        self.summary = dict(data["summary"])
        self.state_names = list(data["state_names"])
        self.control_names = list(data["control_names"])
        self.t = np.asarray(data["t"], dtype=float)
        self.mean = np.asarray(data["mean"], dtype=float)
        self.cov = np.asarray(data["cov"], dtype=float)
        self.controls = _floats(data["controls"])
        self.z = _floats(data["z"])
        self.costate = _floats(data["costate"])
        self.costate0 = _floats(data["costate0"])
        self.config = Config(_statlin.ConfigSpec(data["config_toml"], True, []))
        self.mesh = data.get("mesh")  # the mesh refinement's passes (solve(mesh_tol=...)), or None
        # The strategy's stages (direct solves: solution.json's `strategy` block), or None.
        self.strategy = data.get("strategy")
        self._handle = handle  # the C++ solution, written by the library's writer
        self._files = files  # or the text of the files it was read from
        self._file = path  # its solution.json on disk, when it came from or went there

    @property
    def std(self):
        """(N, n) standard deviations."""
        return np.sqrt(np.maximum(np.diagonal(self.cov, axis1=1, axis2=2), 0.0))

    def save(self, dir):
        """Writes DIR/solution.json and DIR/trajectory.csv, exactly what
        `statlin solve --out DIR` writes (each file atomically)."""
        dir = _path("dir", dir)
        if self._handle is not None:
            self._handle.write(dir)
        else:  # the files it was read from, by the library's writer (its messages)
            _statlin.write_files(dir, list(self._files.items()))
        self._file = _FileMark(os.path.join(dir, "solution.json"))
        return self._file.path

    def __repr__(self):
        state = "converged" if self.converged else "not converged"
        return (f"statlin.Solution({self.problem!r}, {self.method}, {state}, tf={self.tf:.6g}, "
                f"cost={self.cost['total']:.10g}, nodes={len(self.t)})")


def _solution_file(path):
    path = _path("path", path)
    return os.path.join(path, "solution.json") if os.path.isdir(path) else path


def _read_bytes(file):
    try:
        with open(file, "rb") as f:
            return f.read()
    except OSError:
        raise ValueError(f"{file}: cannot read solution file") from None


def _stored(file, j, key, kind, default):
    """An optional solution.json key the library's reader does not check."""
    value = j.get(key, default)
    ok = {
        "str": lambda v: isinstance(v, str),
        "bool": lambda v: isinstance(v, bool),
        "dict": lambda v: isinstance(v, dict),
        "numbers": lambda v: isinstance(v, dict) and all(
            x is None or (isinstance(x, (int, float)) and not isinstance(x, bool))
            for x in v.values()),
        "array": lambda v: isinstance(v, list),
    }[kind](value)
    if not ok:
        raise ValueError(f"{file}: missing or malformed solution key '{key}'")
    return value


def _optional_dict(file, j, key):
    """A block solution.json has only for some solves (`mesh`, `strategy`), else None."""
    return _stored(file, j, key, "dict", {}) if key in j else None


def load(path):
    """The solution in DIR (or DIR/solution.json), as `statlin solve --out DIR`
    wrote it; ValueError when it cannot be read."""
    file = _solution_file(path)
    moments = _statlin.read_solution(file)  # the library's reader checks the file
    text = _read_bytes(file)
    try:
        # As the library's reader: the first JSON value of the file.
        j, _ = json.JSONDecoder().raw_decode(text.decode("utf-8", errors="replace").lstrip())
    except ValueError:
        raise ValueError(f"{file}: not a JSON solution file") from None
    if not isinstance(j, dict):
        raise ValueError(f"{file}: not a JSON solution file")
    files = {"solution.json": text}
    trajectory = os.path.join(os.path.dirname(file), "trajectory.csv")
    if os.path.isfile(trajectory):
        try:
            with open(trajectory, "rb") as f:
                files["trajectory.csv"] = f.read()
        except OSError:
            pass  # solution.json is the solution; save() then writes it alone
    try:
        data = {
            "problem": j["problem"],
            "method": _stored(file, j, "method", "str", ""),
            "scheme": _stored(file, j, "scheme", "str", ""),
            "converged": _stored(file, j, "converged", "bool", False),
            "tf": j["tf"],
            "cost": _stored(file, j, "cost", "numbers", {}),
            "summary": _stored(file, j, "summary", "dict", {}),
            "state_names": moments["state_names"],
            "control_names": moments["control_names"],
            "t": j["t"],
            "mean": moments["mean"],
            "cov": moments["cov"],
            "controls": j["u"],
            "z": j["z"],
            "costate": _stored(file, j, "costate", "array", []),
            "costate0": _stored(file, j, "costate0", "array", []),
            "config_toml": j["config_toml"],
            "mesh": _optional_dict(file, j, "mesh"),
            "strategy": _optional_dict(file, j, "strategy"),
        }
        return Solution(data, files=files, path=_FileMark(os.path.abspath(file)))
    except (KeyError, TypeError, ValueError) as e:
        if isinstance(e, ValueError) and str(e).startswith(file):
            raise
        raise ValueError(f"{file}: missing or malformed solution key ({e})") from None


_SOLVE_OPTIONS = {
    "scheme": ("scheme", _str),
    "max_iter": ("max_iter", _int),
    "tol": ("tol", _float),
    "max_wall": ("max_wall", _float),
    "arcs": ("arcs", _int),
    "lbfgs": ("lbfgs", _bool),
    "lbfgs_history": ("lbfgs_history", _int),
    "fd_hessian": ("fd_hessian", _bool),
    "no_scaling": ("no_scaling", _bool),
    "print_level": ("print_level", _int),
    "relaxed": ("relaxed", _bool),
    "chattering_pieces": ("chattering_pieces", _int),
    "ipopt_options": ("ipopt_options", _strings),
    "mesh_tol": ("mesh_tol", _float),
    "max_nodes": ("max_nodes", _int),
    "strategy": ("strategy", _str),
    "coarse_nodes": ("coarse_nodes", _int),
}


class _FileMark:
    """A file as it was when a solution was read from or written to it: the
    solution stands for it only while it has not changed (another solution
    saved to the same directory replaces it)."""

    def __init__(self, path):
        self.path = path
        self._stamp = self._stat()

    def _stat(self):
        try:
            st = os.stat(self.path)
        except OSError:
            return None
        return (st.st_ino, st.st_mtime_ns, st.st_size)

    def unchanged(self):
        return self._stamp is not None and self._stat() == self._stamp


class _SolutionPath:
    """A solution's file for the library: its own, or a temporary copy (path
    None for no solution)."""

    def __init__(self, solution):
        self._tmp = None
        if solution is None:
            self.path, self.recorded = None, False
        elif isinstance(solution, Solution):
            if solution._file is not None and solution._file.unchanged():
                self.path, self.recorded = solution._file.path, True
            else:
                self._tmp = tempfile.mkdtemp(prefix="statlin-")
                self.path, self.recorded = solution.save(self._tmp), False
                solution._file = None
        else:
            self.path, self.recorded = _solution_file(solution), True

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)


def solve(config, method="direct", nodes=None, init=None, threads=1, **options):
    """Solves the problem of `config` (a Config, or anything config() takes).

    method: "direct" | "indirect" | "multiple-shooting" | "single-shooting";
    nodes: the grid (default: the config's; 41 for shooting); init: a start,
    a Solution or a solution directory / solution.json; threads: as --threads;
    options: scheme, max_iter, tol, max_wall, arcs, lbfgs, lbfgs_history,
    fd_hessian, no_scaling, print_level, relaxed, chattering_pieces,
    ipopt_options, mesh_tol, max_nodes, strategy, coarse_nodes (the `statlin solve` flags; strategy
    "plain" | "refine" | "global", default as for `statlin solve`). ConvergenceError (with the
    last iterate in .solution) when it does not converge."""
    cfg = _as_config(config)
    args = _statlin.SolveArguments()
    args.method = _str("method", method)
    if nodes is not None:
        args.nodes = _int("nodes", nodes)
        if args.nodes < 1:
            raise ValueError(f"nodes must be positive, not {args.nodes}")
    args.threads = _int("threads", threads)
    _set_options(args, options, _SOLVE_OPTIONS, "solve")
    if "arcs" in options and args.arcs < 1:  # 0 is the library's "not given"
        raise ValueError("--arcs must be at least 1")
    with _SolutionPath(init) as start:
        if start.path is not None:
            args.init = start.path
        handle = _statlin.solve(cfg._spec, args)
    solution = Solution(handle.data(), handle=handle)
    if not solution.converged:
        what = "the shooting" if solution.method == "indirect" else "the NLP"
        raise ConvergenceError(
            f"{what} did not converge ({solution.summary['termination']})", solution)
    return solution


# ---- Monte Carlo and simulation ----------------------------------------------------------

_MC_OPTIONS = {
    "steps": ("steps", _int),
    "outputs": ("outputs", _int),
}


class MonteCarlo:
    """The true SDE sampled under a control law, beside the SL moments (paper
    Fig. 5): at the snapshot times t (M,), the sample mean (M, n), std (M, n)
    and cov (M, n, n); the SL's sl_mean and sl_std; the error curves
    rel_err_mean and rel_err_cov (M,) and their maxima; at tf the mean and
    std with their 95% confidence half-widths (final_mean_ci, final_std_ci);
    the applied control norm's min, mean and max (u_norm_*). `json` is
    mc.json's content and save(DIR) writes mc.json and mc_errors.csv."""

    def __init__(self, data, handle=None):
        self.state_names = list(data["state_names"])
        self.t = np.asarray(data["mc_t"])
        self.mean = np.asarray(data["mc_mean"])
        self.std = np.asarray(data["mc_std"])
        self.cov = np.asarray(data["mc_cov"])
        for key in ("final_mean", "final_std", "final_mean_ci", "final_std_ci", "u_norm_min",
                    "u_norm_mean", "u_norm_max", "rel_err_mean", "rel_err_cov", "sl_mean",
                    "sl_std"):
            setattr(self, key, np.asarray(data[key]))
        self.max_rel_err_mean = float(data["max_rel_err_mean"])
        self.max_rel_err_cov = float(data["max_rel_err_cov"])
        self.max_err_mean_over_std = float(data["max_err_mean_over_std"])
        self.samples = int(data["samples"])
        self.seed = int(data["seed"])
        self.wall_s = float(data["wall_s"])
        self.json = json.loads(data["json"]) if "json" in data else None
        self._handle = handle

    def save(self, dir):
        """DIR/mc.json, DIR/mc_errors.csv (and samples.csv with paths), as `statlin mc --out DIR`."""
        dir = _path("dir", dir)
        if self._handle is None:
            raise ValueError("this Monte Carlo is a Simulation's: Simulation.save(dir) writes its "
                             "mc.json and mc_errors.csv")
        self._handle.write(dir)

    def __repr__(self):
        return (f"statlin.MonteCarlo({self.samples} samples, max relative error of the SL mean "
                f"{self.max_rel_err_mean:.3g}, covariance {self.max_rel_err_cov:.3g})")


def _mc_arguments(samples, seed, threads, options, paths=0):
    args = _statlin.MonteCarloArguments()
    args.samples = _int("samples", samples, _INT64)
    args.seed = _int("seed", seed, _INT64)
    args.threads = _int("threads", threads)
    args.paths = _int("paths", paths, _INT64)
    _set_options(args, options, _MC_OPTIONS, "Monte Carlo")
    return args


def monte_carlo(solution, samples, seed=1, threads=1, paths=0, **options):
    """The Monte Carlo of a solution's control law on the true SDE (`statlin
    mc`): solution is a Solution or a solution directory / solution.json;
    options: steps (Euler-Maruyama steps, 10000), outputs (snapshots, 201).
    The same numbers for any thread count."""
    args = _mc_arguments(samples, seed, threads, options, paths)
    with _SolutionPath(solution) as file:
        run = _statlin.monte_carlo(file.path, args, file.recorded)
    return MonteCarlo(run.data(), run)


class Simulation:
    """The SL moments under a control law at `outputs` times: t, mean, cov,
    controls; with samples > 0, `monte_carlo` (a MonteCarlo without json)."""

    def __init__(self, data, handle):
        self.state_names = list(data["state_names"])
        self.control_names = list(data["control_names"])
        self.t = np.asarray(data["t"])
        self.mean = np.asarray(data["mean"])
        self.cov = np.asarray(data["cov"])
        self.controls = np.asarray(data["controls"])
        self.monte_carlo = MonteCarlo(data) if "mc_t" in data else None
        self._handle = handle

    @property
    def std(self):
        return np.sqrt(np.maximum(np.diagonal(self.cov, axis1=1, axis2=2), 0.0))

    def save(self, dir):
        """DIR/trajectory.csv (and mc.json, mc_errors.csv), as `statlin simulate --out DIR`."""
        self._handle.write(_path("dir", dir))


def _real(x):
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _float_array(name, value, ndim):
    try:
        a = np.asarray(value)
        # Real numbers only: no silent casts of booleans, strings, complex
        # numbers (numpy drops the imaginary part) or None.
        if a.dtype.kind not in "iuf" and not (
                a.dtype.kind == "O" and all(_real(x) for x in a.flat)):
            raise TypeError
        a = a.astype(float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected an array of numbers, not {value!r}") from None
    if a.ndim != ndim:
        raise ValueError(f"{name}: expected a {ndim}-D array, got shape {a.shape}")
    return a


def simulate(config, t, controls, samples=0, seed=1, threads=1, **options):
    """The SL moments of `config` under the control law through (t, controls)
    (K,) and (K, m), linear in between, in the exported form (as a control
    file of `statlin simulate`); with samples > 0 a Monte Carlo beside them.
    options: steps, outputs."""
    cfg = _as_config(config)
    t = _float_array("t", t, 1)
    try:
        u = np.asarray(controls, dtype=object)
    except (TypeError, ValueError):
        raise ValueError(f"controls: expected an array of numbers, not {controls!r}") from None
    if u.ndim == 1:
        controls = np.reshape(_float_array("controls", controls, 1), (-1, 1))
    controls = _float_array("controls", controls, 2)
    args = _mc_arguments(samples, seed, threads, options)
    run = _statlin.simulate(cfg._spec, t.tolist(), np.ascontiguousarray(controls), args)
    return Simulation(run.data(), run)


# ---- continuation ------------------------------------------------------------------------

_CONTINUE_OPTIONS = {
    "predictor": ("predictor", _str),
    "steps": ("steps", _str),
    "scheme": ("scheme", _str),
    "max_steps": ("max_steps", _int),
    "nodes": ("nodes", _int),
    "arcs": ("arcs", _int),
    "first_step": ("first_step", _float),
    "min_step": ("min_step", _float),
    "max_step": ("max_step", _float),
    "max_wall": ("max_wall", _float),
    "arclength": ("arclength", _bool),
    "mc_samples": ("mc_samples", lambda k, v: _int(k, v, _INT64)),
    "mc_seed": ("mc_seed", lambda k, v: _int(k, v, _INT64)),
    "mc_threads": ("mc_threads", _int),
    "threads": ("threads", _int),
}


class Path:
    """A continuation path: `table` (path.csv's columns as arrays, one entry
    per attempted step), `solutions` (the accepted steps' Solutions, in
    order, with their step numbers in `steps`), completed, reason, events,
    accepted, rejected, and `dir` (None when it was a temporary directory).
    It unpacks as `table, solutions`."""

    def __init__(self, summary, table, steps, solutions, dir):
        self.completed = bool(summary["completed"])
        self.reason = summary["reason"]
        self.events = list(summary["events"])
        self.accepted = int(summary["accepted"])
        self.rejected = int(summary["rejected"])
        self.wall_s = float(summary["wall_s"])
        self.table = table
        self.steps = steps
        self.solutions = solutions
        self.dir = dir

    def __iter__(self):
        """table, solutions = statlin.continue_path(...)"""
        return iter((self.table, self.solutions))

    def __repr__(self):
        return (f"statlin.Path({self.accepted} steps accepted, {self.rejected} rejected, "
                f"{'completed' if self.completed else 'stopped: ' + self.reason})")


def _read_path_csv(file):
    with open(file, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: np.array([float(r[i]) for r in body]) for i, name in enumerate(header)}


def continue_path(config, key, start, stop, method="indirect", out=None, init=None, **options):
    """Follows a solution of `config` along the continuable key from `start`
    to `stop` (`statlin continue`). method: "indirect" | "direct"; out: a
    directory to keep the files in (default: a temporary one, removed);
    init: a start (Solution or solution path); options: predictor, steps,
    scheme, max_steps, nodes, arcs, first_step, min_step, max_step, max_wall,
    arclength, mc_samples, mc_seed, mc_threads, threads. Returns a Path."""
    cfg = _as_config(config)
    opts = _statlin.ContinuePathOptions()
    opts.param = _str("key", key)
    opts.from_ = _float("start", start)  # finite: the library's check
    opts.to = _float("stop", stop)
    opts.method = _str("method", method)
    _set_options(opts, options, _CONTINUE_OPTIONS, "continue")
    keep = out is not None
    if keep and _path("out", out) == "":
        raise ValueError("continue: --out is required")  # the library's message, before a write
    dir = os.path.abspath(_path("out", out)) if keep else tempfile.mkdtemp(prefix="statlin-path-")
    config_file = None
    created = keep and not os.path.lexists(dir)
    try:
        opts.out = dir
        if cfg._spec.is_toml:
            # The path reads its config from a file (continuation.json records it).
            config_file = os.path.join(dir, "config.toml")
            _statlin.write_files(dir, [("config.toml", cfg._spec.source)])
            opts.config = config_file
        else:
            opts.config = cfg._spec.source
        opts.overrides = list(cfg._spec.overrides)
        with _SolutionPath(init) as start:
            if start.path is not None:
                opts.init = start.path
            summary = _statlin.continue_path(opts)
    except BaseException:
        # Refused (or interrupted) before the path began: take back what was
        # written for it. A path that wrote continuation.json keeps its files
        # (`statlin continue --resume DIR`).
        if keep and not os.path.exists(os.path.join(dir, "continuation.json")):
            if config_file is not None and os.path.isfile(config_file):
                os.remove(config_file)
            if created and os.path.isdir(dir) and not os.listdir(dir):
                os.rmdir(dir)
        if not keep:
            shutil.rmtree(dir, ignore_errors=True)
        raise
    try:
        table = _read_path_csv(os.path.join(dir, "path.csv"))
        steps = [int(s) for s, a in zip(table["step"], table["accepted"]) if a == 1.0]
        solutions = [load(os.path.join(dir, f"step-{s}")) for s in steps]
        if not keep:
            for s in solutions:
                s._file = None
        return Path(summary, table, steps, solutions, dir if keep else None)
    finally:
        if not keep:
            shutil.rmtree(dir, ignore_errors=True)


# ---- sweep -------------------------------------------------------------------------------


def _read_sweep_csv(file):
    """sweep.csv as columns: numbers as float arrays (nan where a point has no
    value), `point` as integers, `status` and `reason` as lists of strings,
    and a grid column as floats when every value is a number, else strings
    (as given)."""
    with open(file, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    table = {}
    for i, name in enumerate(header):
        column = [r[i] for r in body]
        if name in ("status", "reason"):
            table[name] = column
            continue
        try:
            values = np.array([float(v) for v in column])
        except ValueError:
            table[name] = column
            continue
        table[name] = values.astype(int) if name == "point" else values
    return table


def sweep(config=None, grid=None, method="direct", nodes=None, threads=1, along=None, mc_samples=0,
          mc_seed=1, mc_threads=1, out=None, resume=None, **options):
    """Solves `config` at every point of `grid` (`statlin sweep`): a dict of
    config keys to lists of values (each applied as an override; the Cartesian
    product, the last key varying fastest). method, nodes, threads and options
    (those of solve()) say how each point is solved; along: (key, from, to), a
    continuation path from each point's solution at key = from to key = to;
    mc_samples: a Monte Carlo of each converged point's final solution; out: a
    directory to keep the files in (default: a temporary one, removed); resume:
    the directory of an interrupted sweep to complete (its stored arguments;
    the others are ignored). Returns the table of sweep.csv: a dict of its
    columns (see _read_sweep_csv), one entry per point. A point that fails is a
    row with its status and reason, not an exception."""
    opts = _statlin.SweepOptions()
    if resume is not None:
        opts.resume = os.path.abspath(_path("resume", resume))
        if out is not None:
            opts.out = os.path.abspath(_path("out", out))
        summary = _statlin.sweep(opts)
        return _read_sweep_csv(os.path.join(summary["dir"], "sweep.csv"))
    cfg = _as_config(config)
    if not isinstance(grid, collections.abc.Mapping) or len(grid) == 0:
        raise ValueError(f"grid must be a non-empty dict of key: [values], not {grid!r}")
    axes = []
    for key, values in grid.items():
        _str("grid key", key)
        if isinstance(values, (str, bytes)) or not isinstance(values, collections.abc.Iterable):
            values = [values]
        values = [_toml_value(key, v) for v in values]
        if not values:
            raise ValueError(f"--grid {key}: no values")
        axes.append((key, values))
    args = _statlin.SolveArguments()
    args.method = _str("method", method)
    if nodes is not None:
        args.nodes = _int("nodes", nodes)
        if args.nodes < 1:
            raise ValueError(f"nodes must be positive, not {args.nodes}")
    args.threads = _int("threads", threads)
    _set_options(args, options, _SOLVE_OPTIONS, "sweep")
    opts.solve = args
    opts.grid = axes
    if along is not None:
        if isinstance(along, (str, bytes)) or len(along) != 3:
            raise ValueError(f"along must be (key, from, to), not {along!r}")
        opts.along_key = _str("along key", along[0])
        opts.along_from = _float("along from", along[1])
        opts.along_to = _float("along to", along[2])
    opts.mc_samples = _int("mc_samples", mc_samples, _INT64)
    opts.mc_seed = _int("mc_seed", mc_seed, _INT64)
    opts.mc_threads = _int("mc_threads", mc_threads)
    keep = out is not None
    if keep and _path("out", out) == "":
        raise ValueError("sweep: --out is required")
    dir = os.path.abspath(_path("out", out)) if keep else tempfile.mkdtemp(prefix="statlin-sweep-")
    config_file = None
    created = keep and not os.path.lexists(dir)
    try:
        opts.out = dir
        if cfg._spec.is_toml:
            # The sweep reads its config from a file (sweep.json records it).
            config_file = os.path.join(dir, "config.toml")
            _statlin.write_files(dir, [("config.toml", cfg._spec.source)])
            opts.config = config_file
        else:
            opts.config = cfg._spec.source
        opts.overrides = list(cfg._spec.overrides)
        summary = _statlin.sweep(opts)
        return _read_sweep_csv(os.path.join(summary["dir"], "sweep.csv"))
    except BaseException:
        # Refused before the sweep began: take back what was written for it. A
        # sweep that wrote sweep.json keeps its files (`resume=`).
        if keep and not os.path.exists(os.path.join(dir, "sweep.json")):
            if config_file is not None and os.path.isfile(config_file):
                os.remove(config_file)
            if created and os.path.isdir(dir) and not os.listdir(dir):
                os.rmdir(dir)
        raise
    finally:
        if not keep:
            shutil.rmtree(dir, ignore_errors=True)
