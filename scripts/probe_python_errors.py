#!/usr/bin/python3
"""Probes every public function of the Python module with bad arguments, each
case in its own subprocess (so a segfault or abort shows as such), and where
the command line has the same case, runs it too and compares the messages.

    PYTHONPATH=build/python /usr/bin/python3 scripts/probe_python_errors.py \
        --bin build/bin/statlin [--work DIR] [NAME-SUBSTRING ...]

Prints one line per case: the exception type and message (CRASH when the
process died on a signal), the CLI's message after "statlin: " and the files a
failed call left behind; writes DIR/results.json. Exit 1 when a case crashed
or raised something other than ValueError, KeyError (a config's missing key),
ConvergenceError/SolverError (numerical failures) or TypeError (a Python call
with a wrong number of arguments). Takes a few minutes (about 500 cases).
"""
import argparse, concurrent.futures as cf, json, os, shutil, subprocess, sys, tempfile

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--bin", required=True, help="the statlin program")
ap.add_argument("--work", default=None, help="scratch directory (default: a temporary one)")
ap.add_argument("only", nargs="*", help="run the cases whose names contain one of these")
ARGS = ap.parse_args()
CLI = os.path.abspath(ARGS.bin)
WORK = os.path.abspath(ARGS.work) if ARGS.work else tempfile.mkdtemp(prefix="statlin-probe-")
FX = os.path.join(WORK, "fx")
# The cases run in their own directories: an absolute PYTHONPATH.
os.environ["PYTHONPATH"] = os.pathsep.join(
    os.path.abspath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)

PRELUDE = r'''
import math, os, sys, json, resource, pathlib
resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))  # a huge grid: MemoryError, not the OOM killer
import numpy as np
import statlin
FX = os.environ["PROBE_FX"]
LO = "linear_oscillator"; DI = "double_integrator"
def lo():
    return statlin.load(FX + "/lo")
def fresh():
    return statlin.solve(LO, nodes=12)
nan, inf = math.nan, math.inf
W = os.environ["PROBE_W"]
'''

def fixtures():
    os.makedirs(FX, exist_ok=True)
    env = dict(os.environ, PROBE_W=WORK, PROBE_FX=FX)
    subprocess.run([sys.executable, "-c", "import statlin, sys\n"
                    "statlin.solve('linear_oscillator', nodes=12).save(sys.argv[1] + '/lo')\n"
                    "statlin.solve('double_integrator', nodes=12).save(sys.argv[1] + '/di')", FX],
                   check=True, env=env)
    j = json.load(open(f"{FX}/lo/solution.json"))
    def put(name, text, mode="w"):
        d = f"{FX}/{name}"; os.makedirs(d, exist_ok=True)
        with open(f"{d}/solution.json", mode) as f: f.write(text)
    put("empty", "")
    txt = open(f"{FX}/lo/solution.json").read()
    put("trunc", txt[: len(txt) // 2])
    put("obj", "{}")
    put("arr", "[]")
    put("null", "null")
    put("garbage", b"\x00\xff\xfe garbage \x89PNG", "wb")
    put("latin1", txt.replace('"linear_oscillator"', '"linear_oscillator"').encode() + b"\n\xff", "wb")
    for key in ["u", "z", "t", "tf", "config_toml", "problem", "summary", "cost", "costate0"]:
        k = dict(j); k.pop(key, None); put("no_" + key, json.dumps(k))
    k = dict(j); k["t"] = "abc"; put("t_str", json.dumps(k))
    k = dict(j); k["u"] = None; put("u_null", json.dumps(k))
    k = dict(j); k["z"] = [[1.0]]; put("z_small", json.dumps(k))
    k = dict(j); k["t"] = k["t"][:3]; put("t_short", json.dumps(k))
    k = dict(j); k["tf"] = "x"; put("tf_str", json.dumps(k))
    k = dict(j); k["cost"] = None; put("cost_null", json.dumps(k))
    k = dict(j); k["summary"] = 3; put("summary_int", json.dumps(k))
    k = dict(j); k["config_toml"] = 'problem = "double_integrator"\n'; put("other_toml", json.dumps(k))
    k = dict(j); k["config_toml"] = 'problem = "nope"\n'; put("bad_toml", json.dumps(k))
    k = dict(j); k["converged"] = "yes"; put("conv_str", json.dumps(k))
    k = dict(j); k["method"] = None; put("method_null", json.dumps(k))
    k = dict(j); k["cost"] = {"total": "x"}; put("cost_str", json.dumps(k))
    # a directory named solution.json; trajectory.csv a directory
    os.makedirs(f"{FX}/dirjson/solution.json", exist_ok=True)
    d = f"{FX}/trajdir"; os.makedirs(f"{d}/trajectory.csv", exist_ok=True)
    open(f"{d}/solution.json", "w").write(txt)
    os.makedirs(f"{FX}/emptydir", exist_ok=True)
    open(f"{FX}/afile", "w").write("x")
    open(f"{FX}/bad.toml", "w").write("problem = [\n")
    open(f"{FX}/bin.toml", "wb").write(b"\xff\xfe\x00\x01")
    open(f"{FX}/noproblem.toml", "w").write("omega = 1\n")
    os.makedirs(f"{FX}/adir.toml", exist_ok=True)

def _limit_memory():
    import resource
    resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))  # as the module's cases


def run(case):
    name, code, cli = case
    w = os.path.join(WORK, "w", f"{abs(hash(name))}")
    shutil.rmtree(w, ignore_errors=True)
    os.makedirs(w)
    src = PRELUDE + "\ntry:\n" + "".join("    " + l + "\n" for l in code.splitlines()) + \
        "    print(json.dumps({'type': None, 'msg': ''}))\nexcept BaseException as e:\n" \
        "    print(json.dumps({'type': type(e).__module__ + '.' + type(e).__qualname__, 'msg': str(e)}))\n"
    env = dict(os.environ, PROBE_W=w, PROBE_FX=FX)
    try:
        p = subprocess.run([sys.executable, "-c", src], capture_output=True, text=True, timeout=180, env=env, cwd=w)
        rc = p.returncode
        try:
            r = json.loads(p.stdout.strip().splitlines()[-1])
        except Exception:
            r = {"type": "NO OUTPUT", "msg": p.stderr[-300:]}
    except subprocess.TimeoutExpired:
        rc, r = "timeout", {"type": "TIMEOUT", "msg": ""}
    r.update(name=name, rc=rc, crashed=isinstance(rc, int) and rc < 0)
    left = sorted(os.path.relpath(os.path.join(a, f), w) for a, _, fs in os.walk(w) for f in fs)
    r["left"] = left
    if cli:
        args = [a.replace("$W", w + "/cli") for a in cli]
        try:
            q = subprocess.run([CLI, *args], capture_output=True, text=True, timeout=180, cwd=w,
                               preexec_fn=_limit_memory)
            r["cli_rc"] = q.returncode
            e = q.stderr.strip().splitlines()
            r["cli"] = e[-1][len("statlin: "):] if e and e[-1].startswith("statlin: ") else (e[-1] if e else "")
        except subprocess.TimeoutExpired:
            r["cli_rc"], r["cli"] = "timeout", ""
    return r

LO = "linear_oscillator"
C = []
def case(name, code, cli=None):
    C.append((name, code, cli))

# problems / problem_info
case("problems()", "statlin.problems()")
case("problems(1)", "statlin.problems(1)")
for v, s in [("None", None), ("1", None), ("''", ""), ("'abc'", "abc"), ("b'x'", None), ("['a']", None),
             ("'linear_oscillator\\0x'", None), ("' linear_oscillator'", " linear_oscillator")]:
    case(f"problem_info({v})", f"statlin.problem_info({v})", ["problems", s] if s is not None else None)

# config: source
for v, cli in [("None", None), ("1", None), ("True", None), ("2.5", None), ("''", ""), ("'abc'", "abc"), ("'='", "="),
               ("'\\n'", None), ("b'linear_oscillator'", None), ("'/tmp'", "/tmp"),
               ("'/nonexistent/x.toml'", "/nonexistent/x.toml"), (f"'{FX}/bad.toml'", f"{FX}/bad.toml"),
               (f"'{FX}/bin.toml'", f"{FX}/bin.toml"), (f"'{FX}/noproblem.toml'", f"{FX}/noproblem.toml"),
               (f"'{FX}/adir.toml'", f"{FX}/adir.toml"), (f"pathlib.Path('{FX}/adir.toml')", None),
               ("'/proc/self/status'", "/proc/self/status"), ("'omega = 1'", None), ("'problem = 3'", None),
               ("'problem = \"linear_oscillator\"\\nomega = nan'", None),
               ("'problem = \"linear_oscillator\"\\nbogus = 1'", None),
               ("{}", None), ("[]", None), ("np.array(1.0)", None)]:
    case(f"config({v})", f"statlin.config({v})",
         ["solve", cli, "--out", "$W"] if cli is not None else None)
# config: overrides
OV = [("omega", "True", "true"), ("nodes", "True", "true"), ("nodes", "2.5", "2.5"), ("nodes", "1e300", "1e300"),
      ("nodes", "-1", "-1"), ("nodes", "0", "0"), ("nodes", "1", "1"), ("nodes", "2**70", str(2**70)), ("omega", "2**70", str(2**70)),
      ("nodes", "2**31", str(2**31)), ("nodes", "2**63", str(2**63)),
      ("omega", "inf", "inf"), ("omega", "-inf", "-inf"), ("omega", "nan", "nan"), ("omega", "''", ""), ("omega", "'abc'", "abc"),
      ("omega", "[]", "[]"), ("omega", "{}", None), ("omega", "None", None), ("omega", "np.float32('nan')", None),
      ("omega", "np.array(1.0)", None), ("omega", "np.array([1.0])", None), ("omega", "1+2j", None), ("omega", "np.int64(2)", None),
      ("omega", "-0.0", "-0.0"), ("omega", "1e400", None), ("omega", "'1e400'", "1e400"),
      ("sigma", "np.array([1+1j, 2])", None), ("sigma", "np.array(['a', 'b'])", None), ("sigma", "np.array([nan, 1.0])", None),
      ("sigma", "np.array([0.1, 0.2], dtype=object)", None), ("sigma", "np.array([1, 2])", None), ("sigma", "np.array([])", None),
      ("sigma", "np.zeros(4)[::2]", None), ("sigma", "np.zeros((1, 2))", None), ("sigma", "np.zeros((2,2,2))", None),
      ("sigma", "[[0.1], [0.2]]", "[[0.1],[0.2]]"), ("sigma", "(0.1, 0.2)", None), ("sigma", "[True, False]", "[true,false]"),
      ("sigma", "[2**70, 1]", None), ("sigma", "[0.1, None]", None), ("sigma", "[0.1, 'a']", None), ("sigma", "[0.1, inf]", None),
      ("sigma", "{0.1, 0.2}", None), ("sigma", "range(2)", None), ("sigma", "0.1", "0.1"),
      ("problem", "'double_integrator'", "double_integrator"), ("problem", "3", "3"),
      ("nodes", "np.int64(5)", None), ("nodes", "np.float64(5.0)", None), ("nodes", "'5'", "5"),
      ("omega", "'1\\n[x]'", "1\n[x]"), ("omega", "'1 # c'", "1 # c"),
      ]
for k, v, cli in OV:
    case(f"config(LO, {k}={v})", f"statlin.config(LO, **{{'{k}': {v}}})",
         ["solve", LO, "--set", f"{k}={cli}", "--out", "$W"] if cli is not None else None)
for v, cli in [("1", None), ("['omega']", "omega"), ("[1]", None), ("'omega'", "omega"), ("'=1'", "=1"), ("{1: 2}", None),
               ("{'': 1}", "=1"), ("{'omega ': 1}", "omega =1"), ("{'omega=3': 1}", "omega=3=1"), ("{'a.b': 1}", "a.b=1"),
               ("'omega=1=2'", "omega=1=2"), ("[None]", None), ("b'omega=1'", None), ("'nodes='", "nodes="),
               ("'omega = 2'", "omega = 2")]:
    case(f"config(LO, {v})", f"statlin.config(LO, {v})",
         ["solve", LO, "--set", cli, "--out", "$W"] if cli is not None else None)
case("Config.set(1)", "statlin.config(LO).set(1)")
case("Config.set(omega=None)", "statlin.config(LO).set(omega=None)")
case("cfg[1]", "statlin.config(LO)[1]")
case("cfg[None]", "statlin.config(LO)[None]")
case("cfg.problem=", "c = statlin.config(LO); c.problem = 'x'; statlin.solve(c, nodes=10)")
case("config(Solution)", "statlin.config(lo(), omega=2)")

# solve
SOLVE = [("method", "None", None), ("method", "1", None), ("method", "''", ""), ("method", "'DIRECT'", "DIRECT"),
         ("nodes", "True", None), ("nodes", "2.5", "2.5"), ("nodes", "1e300", "1e300"), ("nodes", "-1", "-1"), ("nodes", "0", "0"),
         ("nodes", "1", "1"), ("nodes", "2", "2"), ("nodes", "2**70", str(2**70)), ("nodes", "2**31-1", str(2**31 - 1)),
         ("nodes", "'20'", None), ("nodes", "np.int64(10)", None), ("nodes", "nan", "nan"),
         ("threads", "True", None), ("threads", "2.5", "2.5"), ("threads", "-1", "-1"), ("threads", "0", "0"),
         ("threads", "2**70", str(2**70)), ("threads", "2**31", str(2**31)), ("threads", "100000", "100000"), ("threads", "None", None),
         ("max_iter", "0", "0"), ("max_iter", "-1", "-1"), ("max_iter", "2**70", str(2**70)), ("max_iter", "True", None), ("max_iter", "2.5", "2.5"),
         ("tol", "nan", "nan"), ("tol", "inf", "inf"), ("tol", "-1", "-1"), ("tol", "0", "0"), ("tol", "'1e-8'", None), ("tol", "1e300", "1e300"),
         ("tol", "True", None), ("tol", "2**70", None), ("tol", "1+0j", None),
         ("max_wall", "inf", "inf"), ("max_wall", "nan", "nan"), ("max_wall", "0", "0"), ("max_wall", "-1", "-1"), ("max_wall", "1e-300", "1e-300"),
         ("arcs", "0", "0"), ("arcs", "-1", "-1"), ("arcs", "2**31", str(2**31)), ("arcs", "1000000", "1000000"),
         ("lbfgs", "1", None), ("lbfgs", "'true'", None), ("lbfgs", "None", None),
         ("lbfgs_history", "-1", "-1"), ("lbfgs_history", "0", "0"), ("lbfgs_history", "2**31", str(2**31)),
         ("print_level", "-1", "-1"), ("print_level", "13", "13"), ("print_level", "100", "100"),
         ("chattering_pieces", "-1", "-1"), ("chattering_pieces", "0", "0"),
         ("scheme", "''", ""), ("scheme", "'abc'", "abc"), ("scheme", "None", None),
         ]
FLAG = {"method": "--method", "nodes": "--nodes", "threads": "--threads", "max_iter": "--max-iter", "tol": "--tol",
        "max_wall": "--max-wall", "arcs": "--arcs", "lbfgs_history": "--lbfgs-history", "print_level": "--print-level",
        "chattering_pieces": "--chattering-pieces", "scheme": "--scheme"}
for k, v, cli in SOLVE:
    extra = "" if k == "nodes" else ", nodes=10"
    case(f"solve({k}={v})", f"statlin.solve(LO{extra}, **{{'{k}': {v}}})",
         ["solve", LO] + ([] if k == "nodes" else ["--nodes", "10"]) + [FLAG[k], cli, "--out", "$W/o"] if cli is not None else None)
case("solve(arcs=0, indirect)", "statlin.solve(LO, method='indirect', arcs=0)", ["solve", LO, "--method", "indirect", "--arcs", "0", "--out", "$W/o"])
case("solve(arcs=-1, indirect)", "statlin.solve(LO, method='indirect', arcs=-1)", ["solve", LO, "--method", "indirect", "--arcs", "-1", "--out", "$W/o"])
case("solve(arcs=1000, indirect)", "statlin.solve(LO, method='indirect', arcs=1000)", ["solve", LO, "--method", "indirect", "--arcs", "1000", "--out", "$W/o"])
case("solve(relaxed=True, LO)", "statlin.solve(LO, nodes=10, relaxed=True)", ["solve", LO, "--nodes", "10", "--relaxed", "--out", "$W/o"])
case("solve(chattering_pieces=0, relaxed)", "statlin.solve(LO, nodes=10, relaxed=True, chattering_pieces=0)", ["solve", LO, "--nodes", "10", "--relaxed", "--chattering-pieces", "0", "--out", "$W/o"])
case("solve(nodes=1, indirect)", "statlin.solve(LO, method='indirect', nodes=1)", ["solve", LO, "--method", "indirect", "--nodes", "1", "--out", "$W/o"])
case("solve(nodes=1, multiple-shooting)", "statlin.solve(LO, method='multiple-shooting', nodes=1)", ["solve", LO, "--method", "multiple-shooting", "--nodes", "1", "--out", "$W/o"])
case("solve(nodes=2, single-shooting)", "statlin.solve(LO, method='single-shooting', nodes=2)", ["solve", LO, "--method", "single-shooting", "--nodes", "2", "--out", "$W/o"])
case("solve(config nodes=1)", "statlin.solve(statlin.config(LO, nodes=1))", ["solve", LO, "--set", "nodes=1", "--out", "$W/o"])
case("solve(config nodes=0)", "statlin.solve(statlin.config(LO, nodes=0))", ["solve", LO, "--set", "nodes=0", "--out", "$W/o"])
case("solve(config nodes=-5)", "statlin.solve(statlin.config(LO, nodes=-5))", ["solve", LO, "--set", "nodes=-5", "--out", "$W/o"])
case("solve(config omega=inf)", "statlin.solve(statlin.config(LO, omega=inf), nodes=10)", ["solve", LO, "--set", "omega=inf", "--nodes", "10", "--out", "$W/o"])
case("solve(config tf=0)", "statlin.solve(statlin.config(LO, tf=0), nodes=10)", ["solve", LO, "--set", "tf=0", "--nodes", "10", "--out", "$W/o"])
case("solve(config tf=-1)", "statlin.solve(statlin.config(LO, tf=-1), nodes=10)", ["solve", LO, "--set", "tf=-1", "--nodes", "10", "--out", "$W/o"])
case("solve(config P0 wrong len)", "statlin.solve(statlin.config(LO, P0=[1.0]), nodes=10)", ["solve", LO, "--set", "P0=[1.0]", "--nodes", "10", "--out", "$W/o"])
case("solve(config P0 negative)", "statlin.solve(statlin.config(LO, P0=[-1.0, 0, 0, -1]), nodes=10)", ["solve", LO, "--set", "P0=[-1.0,0,0,-1]", "--nodes", "10", "--out", "$W/o"])
case("solve(config sigma=[1e300,1e300])", "statlin.solve(statlin.config(LO, sigma=[1e300, 1e300]), nodes=10)", ["solve", LO, "--set", "sigma=[1e300,1e300]", "--nodes", "10", "--out", "$W/o"])
IP = [("{}", []), ("[]", []), ("{'tol': 1}", ["tol=1"]), ("{'tol': 'abc'}", ["tol=abc"]), ("['tol']", ["tol"]), ("['=1']", ["=1"]),
      ("['tol=nan']", ["tol=nan"]), ("['max_iter=abc']", ["max_iter=abc"]), ("{'print_level': 100}", ["print_level=100"]),
      ("['linear_solver=ma27']", ["linear_solver=ma27"]), ("['output_file=/proc/x/y']", ["output_file=/proc/x/y"]),
      ("{'hessian_approximation': 'bogus'}", ["hessian_approximation=bogus"]), ("{1: 2}", None), ("{'tol': None}", None),
      ("{'tol': 1e-9, 'max_iter': 2.5}", ["tol=1e-09", "max_iter=2.5"]), ("'tol=1'", None), ("None", None), ("[b'tol=1']", None),
      ("{'tol': True}", None), ("['max_iter=-5']", ["max_iter=-5"]), ("['print_level=-1']", ["print_level=-1"])]
for v, cli in IP:
    args = None
    if cli is not None:
        args = ["solve", LO, "--nodes", "10"] + sum((["--ipopt-option", a] for a in cli), []) + ["--out", "$W/o"]
    case(f"solve(ipopt_options={v})", f"statlin.solve(LO, nodes=10, ipopt_options={v})", args)
INIT = [("3.5", None), ("True", None), ("''", ""), ("'/nonexistent'", "/nonexistent"), (f"'{FX}/emptydir'", f"{FX}/emptydir"),
        (f"'{FX}/afile'", f"{FX}/afile"), ("statlin.config(LO)", None), ("'/proc/self/status'", "/proc/self/status"), ("[1]", None)]
for name in ["empty", "trunc", "obj", "arr", "null", "garbage", "latin1", "no_u", "no_z", "no_t", "no_tf", "no_config_toml",
             "no_problem", "no_summary", "no_cost", "no_costate0", "t_str", "u_null", "z_small", "t_short", "tf_str", "cost_null", "summary_int",
             "other_toml", "bad_toml", "conv_str", "method_null", "cost_str", "dirjson", "trajdir", "di"]:
    INIT.append((f"'{FX}/{name}'", f"{FX}/{name}" + ("" if name in ("dirjson",) else "/solution.json")))
for v, cli in INIT:
    case(f"solve(init={v})", f"statlin.solve(LO, nodes=10, init={v})",
         ["solve", LO, "--nodes", "10", "--init", cli, "--out", "$W/o"] if cli is not None else None)
case("solve(init=, indirect, no costate0)", f"statlin.solve(LO, method='indirect', init='{FX}/no_costate0')",
     ["solve", LO, "--method", "indirect", "--init", f"{FX}/no_costate0/solution.json", "--out", "$W/o"])
case("solve(init=DI Solution)", "statlin.solve(LO, init=statlin.load(FX + '/di'))")
case("solve(bogus=1)", "statlin.solve(LO, bogus=1)")
case("solve(out=...)", "statlin.solve(LO, out='x')")
case("solve(None)", "statlin.solve(None)")
case("solve(1)", "statlin.solve(1)")
case("solve('abc')", "statlin.solve('abc')", ["solve", "abc", "--out", "$W/o"])

# load
LOAD = [("None", None), ("1", None), ("''", ""), ("'/nonexistent'", "/nonexistent"), (f"'{FX}/emptydir'", f"{FX}/emptydir"),
        (f"'{FX}/afile'", f"{FX}/afile"), ("'/proc/self/status'", "/proc/self/status"), ("'/proc'", "/proc"), ("b'/tmp'", None),
        ("pathlib.Path(FX + '/lo')", None), (f"'{FX}/lo\\0junk'", None)]
for name in ["empty", "trunc", "obj", "arr", "null", "garbage", "latin1", "no_u", "no_z", "no_t", "no_tf", "no_config_toml",
             "no_problem", "no_summary", "no_cost", "no_costate0", "t_str", "u_null", "z_small", "t_short", "tf_str", "cost_null",
             "summary_int", "other_toml", "bad_toml", "conv_str", "method_null", "cost_str", "dirjson", "trajdir"]:
    LOAD.append((f"'{FX}/{name}'", f"{FX}/{name}" + ("" if name in ("dirjson",) else "/solution.json")))
for v, cli in LOAD:
    case(f"load({v})", f"s = statlin.load({v}); s.save(W + '/resaved'); statlin.monte_carlo(s, samples=4, steps=100, outputs=11)",
         ["mc", cli, "--samples", "4", "--steps", "100", "--outputs", "11", "--out", "$W/mc"] if cli is not None else None)

# save
SAVE = [("None", None), ("1", None), ("''", ""), ("W + '/afile'", None), ("W + '/afile/sub'", None), ("'/proc/x'", None), ("'/proc'", None),
        ("'/'", None), ("W + '/' + 'a' * 300", None), ("W + '/x\\0y'", None), ("b'/tmp/x'", None),
        ("W + '/sj'", None), ("W + '/tj'", None), ("pathlib.Path(W) / 'ok'", None)]
for v, _ in SAVE:
    pre = "open(W + '/afile', 'w').write('x'); os.makedirs(W + '/sj/solution.json'); os.makedirs(W + '/tj/trajectory.csv'); "
    case(f"fresh().save({v})", pre + f"fresh().save({v})")
    case(f"lo().save({v})", pre + f"lo().save({v})")

# monte carlo
MC = [("samples", "None", None), ("samples", "True", None), ("samples", "2.5", "2.5"), ("samples", "1e300", "1e300"), ("samples", "-1", "-1"),
      ("samples", "0", "0"), ("samples", "1", "1"), ("samples", "2**70", str(2**70)), ("samples", "2**63", str(2**63)), ("samples", "'10'", None),
      ("samples", "nan", "nan"), ("seed", "-1", "-1"), ("seed", "2**64", str(2**64)), ("seed", "2**63", str(2**63)), ("seed", "True", None),
      ("threads", "0", "0"), ("threads", "-1", "-1"), ("threads", "2**31", str(2**31)), ("threads", "100000", "100000"),
      ("paths", "-1", "-1"), ("paths", "2**70", str(2**70)), ("paths", "11", "11"),
      ("steps", "0", "0"), ("steps", "-1", "-1"), ("steps", "1", "1"), ("steps", "2**31", str(2**31)), ("steps", "2**31-1", str(2**31 - 1)),
      ("outputs", "0", "0"), ("outputs", "1", "1"), ("outputs", "2", "2"), ("outputs", "-1", "-1"), ("outputs", "20000", "20000"),
      ("outputs", "2**31-1", str(2**31 - 1)), ("steps", "None", None), ("outputs", "2.0", None)]
for k, v, cli in MC:
    kw = {"samples": "10", "steps": "100", "outputs": "11"}
    kw[k] = v
    call = ", ".join(f"{a}={b}" for a, b in kw.items())
    args = None
    if cli is not None:
        ca = {"samples": "10", "steps": "100", "outputs": "11"}; ca[k] = cli
        args = ["mc", f"{FX}/lo/solution.json"] + sum(([f"--{a}", b] for a, b in ca.items()), []) + ["--out", "$W/mc"]
    case(f"monte_carlo({k}={v})", f"statlin.monte_carlo(lo(), {call})", args)
for v in ["None", "42", "''", "'/nonexistent'", f"'{FX}/emptydir'", f"'{FX}/trunc'", f"'{FX}/other_toml'", "statlin.config(LO)", "[FX + '/lo']"]:
    case(f"monte_carlo({v})", f"statlin.monte_carlo({v}, samples=10, steps=100, outputs=11)")
case("monte_carlo(unconverged)", "try:\n    statlin.solve(LO, nodes=10, max_iter=1)\nexcept statlin.ConvergenceError as e:\n    s = e.solution\nstatlin.monte_carlo(s, samples=10, steps=100, outputs=11)")
for v in ["None", "W + '/afile'", "W + '/afile/sub'", "'/proc/x'", "''", "W + '/x\\0y'"]:
    case(f"mc.save({v})", "open(W + '/afile', 'w').write('x'); " + f"statlin.monte_carlo(lo(), samples=10, steps=100, outputs=11).save({v})")
case("mc.save(ok)", "statlin.monte_carlo(lo(), samples=10, steps=100, outputs=11, paths=2).save(W + '/ok')")

# simulate
T = "np.linspace(0, 2, 5)"
U = "np.zeros((5, 1))"
SIM = [("None", U), ("'abc'", U), ("[]", "[]"), ("[0]", "[[0]]"), ("np.array(0.0)", U), ("np.zeros((5, 1))", U),
       ("np.array([0, 1, 2], dtype=object)", "np.zeros((3, 1))"), ("np.array([0, 1, 2], dtype=complex)", "np.zeros((3, 1))"),
       ("np.array([0, 1, 2])", "np.zeros((3, 1))"), ("np.array([False, True])", "np.zeros((2, 1))"), ("[0, inf]", "np.zeros((2, 1))"),
       ("[0, 1e300]", "np.zeros((2, 1))"), ("np.linspace(0, 2, 9)[::2]", U), ("[0, 2, 1]", "np.zeros((3, 1))"),
       ("{0: 1}", U), ("[0, '1']", "np.zeros((2, 1))"), ("[0, None]", "np.zeros((2, 1))"), ("[-1, 0, 1]", "np.zeros((3, 1))"),
       (T, "None"), (T, "[]"), (T, "np.array(0.0)"), (T, "np.zeros((5, 1, 1))"), (T, "np.zeros((5, 1), dtype=complex)"),
       (T, "np.zeros((5, 1), dtype=object)"), (T, "[['a']] * 5"), (T, "np.zeros((5, 1), dtype=int)"), (T, "np.zeros((1, 5)).T"),
       (T, "np.asfortranarray(np.zeros((5, 2)))"), (T, "np.zeros((10, 2))[::2, :1]"), (T, "np.full((5, 1), nan)"),
       (T, "np.full((5, 1), inf)"), (T, "np.zeros(5)"), (T, "[[0], [0, 1], [0], [0], [0]]"), (T, "np.zeros((5, 0))"),
       (T, "np.zeros((0, 1))"), (T, "np.full((5, 1), 1e300)"), (T, "np.zeros((5, 1), dtype=bool)"), (T, "'0'")]
for t, u in SIM:
    case(f"simulate(t={t}, u={u})", f"statlin.simulate(LO, {t}, {u}, outputs=11, steps=100)")
for k, v in [("samples", "1"), ("samples", "-1"), ("samples", "None"), ("seed", "-1"), ("threads", "0"), ("steps", "0"),
             ("outputs", "1"), ("paths", "1"), ("bogus", "1"), ("samples", "2**70")]:
    kw = {"steps": "100", "outputs": "11"}; kw[k] = v
    call = ", ".join(f"{a}={b}" for a, b in kw.items())
    case(f"simulate({k}={v})", f"statlin.simulate(LO, {T}, {U}, {call})")
case("simulate(None config)", f"statlin.simulate(None, {T}, {U})")
case("simulate(DI, m=2? u (5,))", f"statlin.simulate('powered_descent_open_loop', {T}, np.zeros(5), outputs=11, steps=100)")
case("sim.monte_carlo.save", f"statlin.simulate(LO, {T}, {U}, samples=4, outputs=11, steps=100).monte_carlo.save(W + '/m')")
for v in ["None", "W + '/afile/sub'", "'/proc/x'", "''"]:
    case(f"sim.save({v})", "open(W + '/afile', 'w').write('x'); " + f"statlin.simulate(LO, {T}, {U}, outputs=11, steps=100).save({v})")

# continue_path
CP = "statlin.continue_path(LO, 'sigma_scale', 1.0, 1.2, method='direct', nodes=10, max_steps=3"
CPCLI = ["continue", LO, "--param", "sigma_scale", "--from", "1", "--to", "1.2", "--method", "direct", "--nodes", "10", "--max-steps", "3"]
def cp(name, extra, cli_extra=None, base=CP, basecli=CPCLI, out=True):
    code = base + (", out=W + '/p'" if out else "") + extra + ")"
    case(name, code, basecli + cli_extra + ["--out", "$W/p"] if cli_extra is not None else None)
cp("continue ok", "", [])
for v, cli in [("None", None), ("1", None), ("''", ""), ("'bogus'", "bogus"), ("'nodes'", "nodes"), ("'omega'", "omega")]:
    case(f"continue(key={v})", f"statlin.continue_path(LO, {v}, 1.0, 1.2, method='direct', out=W + '/p')",
         ["continue", LO, "--param", cli, "--from", "1", "--to", "1.2", "--method", "direct", "--out", "$W/p"] if cli is not None else None)
for a, b, ca, cb in [("None", "1.2", None, None), ("'1'", "1.2", None, None), ("True", "1.2", None, None), ("nan", "1.2", "nan", "1.2"),
                     ("inf", "1.2", "inf", "1.2"), ("2**70", "1.2", str(2**70), "1.2"), ("1.0", "1.0", "1", "1"), ("1e300", "1.2", "1e300", "1.2"),
                     ("-1.0", "1.2", "-1", "1.2"), ("0.0", "1.2", "0", "1.2"), ("1+0j", "1.2", None, None), ("np.float64(1)", "1.2", None, None)]:
    case(f"continue(start={a}, stop={b})", f"statlin.continue_path(LO, 'sigma_scale', {a}, {b}, method='direct', nodes=10, max_steps=3, out=W + '/p')",
         ["continue", LO, "--param", "sigma_scale", "--from", ca, "--to", cb, "--method", "direct", "--nodes", "10", "--max-steps", "3", "--out", "$W/p"] if ca is not None else None)
CONT = [("method", "None", None), ("method", "''", ""), ("method", "'bogus'", "bogus"), ("predictor", "'bogus'", "bogus"), ("predictor", "None", None),
        ("steps", "'bogus'", "bogus"), ("steps", "''", ""), ("steps", "3", None), ("max_steps", "0", "0"), ("max_steps", "-1", "-1"), ("max_steps", "2**70", str(2**70)),
        ("nodes", "0", "0"), ("nodes", "1", "1"), ("nodes", "-1", "-1"), ("nodes", "True", None), ("arcs", "0", "0"), ("arcs", "-1", "-1"),
        ("first_step", "nan", "nan"), ("first_step", "0", "0"), ("first_step", "-1", "-1"), ("first_step", "inf", "inf"),
        ("min_step", "1.0", "1"), ("max_step", "0", "0"), ("max_step", "-1", "-1"), ("min_step", "nan", "nan"), ("max_step", "nan", "nan"),
        ("max_wall", "nan", "nan"), ("max_wall", "0", "0"), ("max_wall", "-1", "-1"), ("arclength", "1", None),
        ("mc_samples", "-1", "-1"), ("mc_samples", "1", "1"), ("mc_seed", "-1", "-1"), ("mc_threads", "0", "0"), ("threads", "0", "0"),
        ("threads", "-1", "-1"), ("scheme", "'abc'", "abc"), ("bogus", "1", None), ("resume", "'x'", None), ("out", "1", None)]
CFLAG = {"method": "--method", "predictor": "--predictor", "steps": "--steps", "max_steps": "--max-steps", "nodes": "--nodes", "arcs": "--arcs",
         "first_step": "--first-step", "min_step": "--min-step", "max_step": "--max-step", "max_wall": "--max-wall", "mc_samples": "--mc-samples",
         "mc_seed": "--mc-seed", "mc_threads": "--mc-threads", "threads": "--threads", "scheme": "--scheme"}
for k, v, cli in CONT:
    kw = {"method": "'direct'", "nodes": "10", "max_steps": "3", "out": "W + '/p'"}
    kw[k] = v
    call = ", ".join(f"{a}={b}" for a, b in kw.items())
    args = None
    if cli is not None:
        ca = {"method": "direct", "nodes": "10", "max-steps": "3"}
        ca[CFLAG[k][2:]] = cli
        args = ["continue", LO, "--param", "sigma_scale", "--from", "1", "--to", "1.2"] + sum(([f"--{a}", b] for a, b in ca.items()), []) + ["--out", "$W/p"]
    case(f"continue({k}={v})", f"statlin.continue_path(LO, 'sigma_scale', 1.0, 1.2, {call})", args)
for v in ["W + '/afile'", "W + '/afile/sub'", "'/proc/x'", "''"]:
    case(f"continue(out={v})", "open(W + '/afile', 'w').write('x'); " +
         f"statlin.continue_path(LO, 'sigma_scale', 1.0, 1.2, method='direct', nodes=10, max_steps=3, out={v})")
case("continue(out=existing path dir)", "statlin.continue_path(LO, 'sigma_scale', 1.0, 1.2, method='direct', nodes=10, max_steps=3, out=W + '/p')\n"
     "statlin.continue_path(LO, 'sigma_scale', 1.0, 1.1, method='direct', nodes=10, max_steps=3, out=W + '/p')")
case("continue(TOML config, bad method, out)", "c = statlin.config(statlin.config(LO).toml)\n"
     "statlin.continue_path(c, 'sigma_scale', 1.0, 1.2, method='bogus', out=W + '/p')")
case("continue(bad method, out new)", "statlin.continue_path(LO, 'sigma_scale', 1.0, 1.2, method='bogus', out=W + '/p')")
for v in ["3.5", "'/nonexistent'", f"'{FX}/trunc'", f"'{FX}/di'", f"'{FX}/no_costate0'"]:
    case(f"continue(init={v})", f"statlin.continue_path(LO, 'sigma_scale', 1.0, 1.2, method='indirect', init={v}, out=W + '/p')",
         None)
case("continue(None config)", "statlin.continue_path(None, 'sigma_scale', 1.0, 1.2)")

# attributes
case("attrs Solution", "s = fresh(); [getattr(s, a) for a in ['problem','method','scheme','converged','tf','cost','t','mean','cov','std','controls','control_names','state_names','z','costate','costate0','summary','config']]; repr(s)")
case("attrs loaded", "s = lo(); [getattr(s, a) for a in ['problem','method','scheme','converged','tf','cost','t','mean','cov','std','controls','control_names','state_names','z','costate','costate0','summary','config']]; repr(s)")
case("attrs MC", "m = statlin.monte_carlo(lo(), samples=10, steps=100, outputs=11); [getattr(m, a) for a in ['t','mean','std','cov','sl_mean','sl_std','rel_err_mean','rel_err_cov','max_rel_err_mean','max_rel_err_cov','max_err_mean_over_std','final_mean','final_std','final_mean_ci','final_std_ci','u_norm_min','u_norm_mean','u_norm_max','samples','seed','wall_s','json']]; repr(m)")
case("attrs Path", "p = statlin.continue_path(LO, 'sigma_scale', 1.0, 1.2, method='direct', nodes=10, max_steps=3); t, s = p; repr(p); p.dir; p.table")
case("ConvergenceError attrs", "try:\n    statlin.solve(LO, nodes=10, max_iter=1)\nexcept statlin.ConvergenceError as e:\n    assert e.solution.mean.shape == (10, 2); e.solution.save(W + '/last'); raise")
case("ConvergenceError indirect", "statlin.solve(LO, method='indirect', max_wall=1e-6)")
case("ConvergenceError ms", "statlin.solve(LO, method='multiple-shooting', max_iter=1)")
case("ConvergenceError ss", "statlin.solve(LO, method='single-shooting', max_iter=1)")
CASES = C


def main():
    fixtures()
    cases = [c for c in CASES if not ARGS.only or any(o in c[0] for o in ARGS.only)]
    with cf.ThreadPoolExecutor(2) as ex:
        results = list(ex.map(run, cases))
    with open(os.path.join(WORK, "results.json"), "w") as f:
        json.dump(results, f, indent=1)
    ok = ("builtins.ValueError", "builtins.KeyError", "builtins.TypeError", None,
          "statlin._api.ConvergenceError", "statlin._statlin.SolverError")
    bad = 0
    for r in results:
        flag = "CRASH" if r["crashed"] else ""
        cli = f" | CLI[{r.get('cli_rc')}]: {r.get('cli')}" if "cli" in r else ""
        print(f"{flag}{r['name']}: {r['type']}: {r['msg'][:200]}{cli}" + (f" LEFT={r['left']}" if r['left'] else ""))
        expected = {"cfg.problem=": "builtins.AttributeError",  # a Config is read-only
                    "solve(nodes=2**31-1)": "builtins.MemoryError"}  # under the 6 GB limit
        bad += r["crashed"] or (r["type"] not in ok and r["type"] != expected.get(r["name"]))
    print(f"{len(results)} cases, {sum(r['crashed'] for r in results)} crashed, {bad} not as expected; "
          f"results in {WORK}/results.json")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
