#!/usr/bin/python3
"""Every table and figure of the paper (and the studies beyond it) from scratch.

    /usr/bin/python3 paper/make_paper.py [--out paper/out] [--reduced] [--jobs 2]
                                         [--results paper/results]

Drives statlin through its Python module (build/python, or $STATLIN_PYTHONPATH) and
runs build/bin/statlin (or $STATLIN_BIN) for `pmp` and `accessibility`; writes into OUT:
  table.md, table.csv      per problem and method: tf, final mass, cost split, final std
                           from the SL and from Monte Carlo (1000 samples as the paper, and
                           1e5 for the table) with 95% half-widths, iterations; the paper's
                           values beside them with the difference. No wall time: two runs
                           give identical tables (timings.csv has the times).
  fig2_open_loop.png, fig3_chance.png, fig4_saturated.png   the paper's Figs. 2-4
  fig5_moment_errors.png   the paper's Fig. 5 (Problem 7, 1000 samples)
  path_*.png, paths.json   continuation paths (eps, eps_b, sigma_scale, p)
  accessibility.md         the rank test of paper section 4.2
  error_indicator.png      the indicator of Proposition 3 against the Monte Carlo error
  alternatives.md          the measured effect of each interpretation choice
  report.md                all of it tied together, with the wall time of this run
--reduced: coarse grids, short Monte Carlo and paths (the test suite's version,
compared against data/paper_reduced_reference.csv). --results DIR: copy report.md,
table.md and figs. 2, 5 and the indicator's into DIR (`make paper`: paper/results/, the
committed copy).

The paper's printed numbers come from data/paper_values.json; the prose of report.md,
table.md, alternatives.md and accessibility.md from paper/templates/ (the documents of
those names, and parts.md for their repeated and optional pieces). A missing or
malformed value or template is an error (exit 2).
"""
import argparse
import concurrent.futures as futures
import csv
import json
import math
import os
import platform
import shutil
import subprocess
import time

from study_io import (Parts, fail, fill, import_statlin, load, log_call, number, numbers,
                      paper_values, read_template, run_statlin, solve_into)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("STATLIN_BIN", os.path.join(ROOT, "build", "bin", "statlin"))
PY = "/usr/bin/python3"
HERE = os.path.dirname(os.path.abspath(__file__))

statlin = import_statlin()
PAPER = paper_values()
PART = Parts("parts.md")
PROBLEMS = [  # (key, built-in problem, whose paper values the key's rows are compared with)
    ("open_loop", "powered_descent_open_loop"),
    ("chance", "powered_descent_chance"),
    ("saturated", "powered_descent_saturated"),
    ("open_loop_uz_free", "powered_descent_open_loop"),
]
# Overrides of a key's built-in config. Problem 5's default reading forbids
# downward thrust (u_z >= 0); where the costate asks for it the maximising
# thrust direction has a kink, and the shooting Newton does not converge
# through it. Without the sign constraint (the mass-variance reading alone)
# the indirect method converges, and direct and indirect are compared there.
OVERRIDES = {"open_loop_uz_free": ["thrust_up_only=false"]}
FIGURE = {"open_loop": "fig2_open_loop.png", "chance": "fig3_chance.png",
          "saturated": "fig4_saturated.png"}
STATES = ("y", "z", "vy", "vz")


# The paper's printed numbers (data/paper_values.json), all read here, at the start.
RESULTS = {p: (number(PAPER, "results", p, "tf"),  # (tf, final std per STATES)
               tuple(number(PAPER, "results", p, "final_std", x) for x in STATES))
           for _, p in PROBLEMS}
P0_PRINTED = numbers(PAPER, 5, "parameters", "P0_diagonal")
WEIGHTS_PRINTED = {k: "%g" % number(PAPER, "parameters", k) for k in ("Q_scale", "gain_penalty")}
P_PRINTED = number(PAPER, "parameters", "chance_p")
EPS_PRINTED = number(PAPER, "parameters", "saturation_eps")
ACCESS_RANKS = {
    "powered_descent_open_loop": number(PAPER, "accessibility_rank", "open_loop_at_most"),
    "powered_descent_saturated": number(PAPER, "accessibility_rank", "partial_feedback")}


def label(key):
    """The table's name of a PROBLEMS key (parts.md: label_KEY)."""
    values = {"chance": {"p": "%g" % P_PRINTED}, "saturated": {"eps": "%g" % EPS_PRINTED}}
    return PART("label_" + key, **values.get(key, {}))


def write_text(out, name, text):
    """OUT/name holds `text`; returns it."""
    with open(os.path.join(out, name), "w") as f:
        f.write(text)
    return text


def settings(reduced):
    # Every run ends at convergence or at an iteration limit (IPOPT's max_iter,
    # KINSOL's 50 Newton iterations), never at a wall-time limit: where a wall
    # limit stops a run depends on the machine's load, and with the earlier
    # 300 s limit Problem 8's multiple shooting converged on an idle machine
    # (20 iterations) and stopped unconverged on a loaded one (12), which
    # changed the table. The wall limits below are only a guard.
    if reduced:
        return dict(nodes=20, coarse_nodes=0, ms_intervals=10, mc=200, mc_big=0, paths=20, path_nodes=15,
                    sigma_to=20.0, path_mc=100, indirect_wall=600, feedback_indirect_wall=600,
                    ms_wall=600, alt_nodes=15)
    return dict(nodes=150, coarse_nodes=40, ms_intervals=40, mc=1000, mc_big=100000, paths=100, path_nodes=40,
                sigma_to=100.0, path_mc=1000, indirect_wall=3600, feedback_indirect_wall=3600,
                ms_wall=3600, alt_nodes=40, mc_threads=2)


def run(args, log):
    return run_statlin(BIN, args, log, allow_failure=True)


def fmt(x, digits=4):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return "%.*g" % (digits, x)


# ---- per problem: the three methods and the Monte Carlo checks -----------------------

def monte_carlo_into(out_dir, log, solution, **options):
    """statlin.monte_carlo of the solution file in `solution`, written into out_dir as
    `statlin mc --out` writes it: (mc.json's content, or None when it failed; wall s)."""
    call = "monte_carlo(%s, %s)" % (solution, ", ".join("%s=%r" % kv
                                                        for kv in sorted(options.items())))
    t0 = time.time()
    try:
        mc = statlin.monte_carlo(solution, **options)
    except statlin.SolverError as e:
        log_call(log, call, "failed: %s" % e, time.time() - t0)
        return None, time.time() - t0
    except ValueError as e:
        fail("%s: bad input: %s" % (call, e))
    mc.save(out_dir)
    wall = time.time() - t0
    log_call(log, call, "done", wall)
    return mc.json, wall


def flight_gaps(path):
    """The plan flown: solution.json's re-integration of the exported law by CVODES on the
    SL system against the solver's final mean (position m, velocity m/s, mass kg), and
    the law's verdict against the problem's flight tolerance."""
    j = load(path)
    gap = j["reintegration"]["final_mean_gap"]
    if not gap:
        return {"flies": False}
    return {"flight_gap_pos": max(abs(gap[0]), abs(gap[1])),
            "flight_gap_vel": max(abs(gap[2]), abs(gap[3])),
            "flight_gap_mass": abs(gap[4]), "flies": bool(j["law"]["flies"])}


def problem_pipeline(key, problem, out, s, log):
    d = os.path.join(out, "runs", key)
    os.makedirs(d, exist_ok=True)
    rows, times = [], []
    config = statlin.config(problem, OVERRIDES.get(key, []))

    def solve(method, sub, overrides=(), **options):
        """The Solution written into d/sub (None when the method failed before an iterate)."""
        sol, wall = solve_into(statlin, os.path.join(d, sub), log, config.set(list(overrides)),
                               method, **options)
        times.append((key, method, "solve", wall))
        return sol

    def run_pmp(solution, sub, extra=()):
        code, wall = run(["pmp", solution, "--out", os.path.join(d, sub)] + list(extra), log)
        times.append((key, "direct", "pmp " + sub, wall))
        return code

    # The feedback problems by the library's global strategy (studies/strategy.hpp,
    # `statlin solve --strategy global`): a coarse grid, the paper's grid from it,
    # rounds of the relaxation escape and of the needle step while the cost falls
    # (their stages are in solution.json's `strategy` block and in report.md).
    # Cold at 150 nodes IPOPT stops in worse local minima (Problem 7: 89028.66).
    # The reduced run (no coarse grid) is one solve on its grid.
    feedback = not key.startswith("open_loop")
    globally = bool(s["coarse_nodes"]) and feedback
    direct = solve("direct", "direct", nodes=s["nodes"],
                   **(dict(strategy="global", coarse_nodes=s["coarse_nodes"]) if globally else {}))
    methods = [("direct", direct, "direct")]
    # Multiple shooting: on the open-loop problem with L-BFGS from the paper-grid
    # solution; on the feedback problems L-BFGS did not converge in 400 iterations,
    # so the difference Hessian, from the collocation on its own grid of held
    # controls (the intervals of multiple shooting) started from the direct solution.
    init = os.path.join(d, "direct")
    if key == "open_loop":
        methods.append(("multiple shooting", solve(
            "multiple-shooting", "ms", nodes=s["ms_intervals"] + 1, max_iter=500, init=init),
            "ms"))
    elif globally and direct and direct.converged:
        start = solve("direct", "ms-start", nodes=s["ms_intervals"], init=init)
        if start and start.converged:
            methods.append(("multiple shooting", solve(
                "multiple-shooting", "ms", nodes=s["ms_intervals"] + 1, fd_hessian=True,
                max_iter=100, max_wall=s["ms_wall"], init=os.path.join(d, "ms-start")), "ms"))
    if key.startswith("open_loop"):
        methods.append(("indirect", solve("indirect", "indirect", init=init,
                                          max_wall=s["indirect_wall"]), "indirect"))
    elif globally:
        # From the minimum the needle step reaches, Problem 7 converges (about
        # 80 s); Problem 8 stops at a fold of the maximum it follows (docs/studies/p7-indirect.md).
        methods.append(("indirect", solve("indirect", "indirect", init=init, arcs=20,
                                          max_wall=s["feedback_indirect_wall"]), "indirect"))
    for method, sol, sub in methods:
        row = {"problem": key, "method": method, "converged": bool(sol and sol.converged)}
        # A solve that did not converge is reported as such, without its last
        # iterate: not a result, and where a wall-time limit stops it varies.
        if sol is not None and not row["converged"]:
            row["termination"] = sol.summary["termination"]
        elif sol is not None:
            row.update(tf=sol.tf, final_mass=sol.mean[-1][4], iterations=sol.summary["iterations"],
                       **{"cost_" + k: v for k, v in sol.cost.items()})
            for i, x in enumerate(STATES):
                row["sl_std_" + x] = sol.std[-1][i]
            row["termination"] = sol.summary["termination"]
            row.update(flight_gaps(os.path.join(d, sub, "solution.json")))
        if row["converged"]:
            for label, n, paths in (("mc1k", s["mc"], s["paths"]), ("mc100k", s["mc_big"], 0)):
                if n == 0:
                    continue
                # Two threads for 1e5 samples give the same samples (seeded per
                # sample) and use the core the other pipeline leaves idle near the end.
                m, wall = monte_carlo_into(os.path.join(d, sub + "-" + label), log,
                                           os.path.join(d, sub), samples=n, seed=1, paths=paths,
                                           threads=s["mc_threads"] if label == "mc100k" else 1)
                times.append((key, method, label, wall))
                if m is not None:
                    for i, x in enumerate(STATES):
                        row["%s_std_%s" % (label, x)] = m["final_std"][i]
                        row["%s_ci_%s" % (label, x)] = m["final_std_ci"][i]
                        row["reint_std_" + x] = m["sl_final_std"][i]
                    row[label + "_max_rel_err_mean"] = m["max_rel_err_mean"]
                    row[label + "_max_rel_err_cov"] = m["max_rel_err_cov"]
        rows.append(row)
    # Pontryagin's conditions on the direct solution and its multiplier
    # estimates: how near an extremal the indirect method starts (report.md).
    if direct and direct.converged:
        run_pmp(os.path.join(d, "direct", "solution.json"), "direct-pmp")
    # The paper's figures from the direct solution (the paper's method).
    if direct and direct.converged and key in FIGURE:
        fig = os.path.join(out, FIGURE[key])
        subprocess.run([PY, os.path.join(HERE, "figures.py"), "trajectories",
                        os.path.join(d, "direct"), os.path.join(d, "direct-mc1k"), "--out", fig],
                       check=True, capture_output=True)
        if key == "saturated":
            subprocess.run([PY, os.path.join(HERE, "figures.py"), "moments",
                            os.path.join(d, "direct-mc1k"), "--out",
                            os.path.join(out, "fig5_moment_errors.png")], check=True,
                           capture_output=True)
    return rows, times


# ---- continuation paths ------------------------------------------------------------------

def paths_pipeline(out, s, log):
    d = os.path.join(out, "runs", "paths")
    os.makedirs(d, exist_ok=True)
    n = s["path_nodes"]
    specs = [  # (name, problem, key, from, to, options)
        ("eps_saturated", "powered_descent_saturated", "eps", 0.5, 0.005,
         dict(method="direct", nodes=n)),
        ("eps_b_open_loop", "powered_descent_open_loop_as_printed", "eps_b", 1e8, 1e-5,
         dict(method="indirect")),
        ("sigma_saturated", "powered_descent_saturated", "sigma_scale", 0, s["sigma_to"],
         dict(method="direct", nodes=n, first_step=s["sigma_to"] / 20, mc_samples=s["path_mc"])),
        ("P0_open_loop", "powered_descent_open_loop", "P0_scale", 1, 25,
         dict(method="direct", nodes=n, mc_samples=s["path_mc"] * 10)),
        ("p_chance", "powered_descent_chance", "p", 0.5, 0.999,
         dict(method="direct", nodes=n, first_step=0.1)),
    ]
    results, times = {}, []
    for name, problem, key, start, stop, options in specs:
        pd = os.path.join(d, name)
        shutil.rmtree(pd, ignore_errors=True)
        code, wall = continue_into(pd, log, problem, key, start, stop, **options)
        times.append((name, "continue", "path", wall))
        if os.path.exists(os.path.join(pd, "path.csv")):
            subprocess.run([PY, os.path.join(HERE, "plot_path.py"), pd, "--out",
                            os.path.join(out, "path_%s.png" % name)], check=True,
                           capture_output=True)
            r = subprocess.run([PY, os.path.join(HERE, "plot_path.py"), pd, "--summary"],
                               check=True, capture_output=True, text=True)
            summary = json.loads(r.stdout)
            summary.pop("wall_s", None)
            summary["problem"] = problem
            summary["exit"] = code
            results[name] = summary
    error_indicator_figure([("Problem 7, sigma_scale", os.path.join(d, "sigma_saturated")),
                            ("Problem 5, P0_scale", os.path.join(d, "P0_open_loop"))], out)
    return results, times


def continue_into(out_dir, log, problem, key, start, stop, **options):
    """statlin.continue_path with its files in out_dir, as `statlin continue --out`
    writes them: (0 when the path reached `stop`, 1 when it stopped early or its start
    failed, the program's exit codes; wall s)."""
    call = "continue_path(%s, %s, %r, %r, %s)" % (
        problem, key, start, stop, ", ".join("%s=%r" % kv for kv in sorted(options.items())))
    t0 = time.time()
    try:
        path = statlin.continue_path(problem, key, start, stop, out=out_dir, **options)
        code, outcome = (0, "completed") if path.completed else (1, "stopped: " + path.reason)
    except statlin.SolverError as e:
        code, outcome = 1, "failed: %s" % e
    except ValueError as e:
        fail("%s: bad input: %s" % (call, e))
    wall = time.time() - t0
    log_call(log, call, outcome, wall)
    return code, wall


def indicator_rows(pd):
    """(value, indicator, MC error of the mean, of the covariance) of a path's MC steps."""
    if not os.path.exists(os.path.join(pd, "path.csv")):
        return []
    with open(os.path.join(pd, "path.csv")) as f:
        rows = [r for r in csv.DictReader(f)
                if r["accepted"] == "1" and r["mc_max_rel_err_mean"] != "nan"]
    return [tuple(float(r[k]) for k in ("value", "error_indicator", "mc_max_rel_err_mean",
                                        "mc_max_rel_err_cov")) for r in rows]


def error_indicator_figure(studies, out):
    """The indicator of Proposition 3 against the MC-measured SL error, per study."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, len(studies), figsize=(5.6 * len(studies), 4.4), squeeze=False)
    for a, (label, pd) in zip(ax[0], studies):
        rows = indicator_rows(pd)
        if not rows:
            a.set_title(label + ": no data")
            continue
        ind = [r[1] for r in rows]
        a.loglog(ind, [r[2] for r in rows], "s-", label="MC max rel. error of the mean")
        a.loglog(ind, [r[3] for r in rows], "^-", label="MC max rel. error of the covariance")
        for r in rows:
            a.annotate("%g" % float("%.3g" % r[0]), (r[1], r[2]), fontsize=7,
                       textcoords="offset points", xytext=(3, 3))
        a.set_xlabel("error indicator  int phi(|u|) |P| dt")
        a.set_ylabel("Monte Carlo-measured SL error")
        a.set_title(label + " (labels: parameter value)", fontsize=10)
        a.legend(fontsize=8)
        a.grid(alpha=0.3, which="both")
    fig.suptitle("The error indicator of Proposition 3 against the Monte Carlo error of the SL")
    fig.tight_layout()
    tmp = os.path.join(out, "error_indicator.tmp.png")
    fig.savefig(tmp, dpi=110, metadata={"Software": None})
    os.replace(tmp, os.path.join(out, "error_indicator.png"))
    plt.close(fig)


def rank_correlation(a, b):
    import numpy as np
    ra, rb = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    if len(a) < 3 or np.std(ra) == 0 or np.std(rb) == 0:
        return float("nan")
    return float(np.corrcoef(ra, rb)[0, 1])


# ---- accessibility and the interpretation alternatives ---------------------------------------

def accessibility_table(out, reduced, log):
    lines, data = [], []
    for problem in ("powered_descent_open_loop", "powered_descent_saturated", "linear_oscillator",
                    "double_integrator"):
        system = PART("access_" + problem, **({"rank": "%d" % ACCESS_RANKS[problem]}
                                              if problem in ACCESS_RANKS else {}))
        r = subprocess.run([BIN, "accessibility", problem, "--points", "3" if reduced else "8"],
                           capture_output=True, text=True)
        with open(log, "a") as f:
            f.write("$ statlin accessibility %s\n%s\n" % (problem, r.stderr))
        if r.returncode != 0:
            lines.append(PART("access_failed", system=system))
            continue
        j = json.loads(r.stdout)
        data.append({"problem": problem, "target": j["target"], "min_rank": j["min_rank"],
                     "max_rank": j["max_rank"]})
        lines.append(PART("access_row", system=system, target="%d" % j["target"],
                          min_rank="%d" % j["min_rank"], max_rank="%d" % j["max_rank"],
                          points="%d" % len(j["points"])))
    text = fill(read_template("accessibility.md"), {"rows": "\n".join(lines)}, "accessibility.md")
    return write_text(out, "accessibility.md", text), data


# The joint chance constraint at the printed p, bounded by Bonferroni: each bound at (1 + p) / 2.
P_EACH = "%g" % ((1 + P_PRINTED) / 2)
ALTERNATIVES = [  # (problem, its reading: a part of parts.md and its values, overrides),
    # each against the shipped default
    ("powered_descent_open_loop", ("alt_open_loop_default", {}), []),
    ("powered_descent_open_loop", ("alt_mass_as_printed", {"mass_variance": "%g" % P0_PRINTED[4]}),
     ["P0=[%s]" % ",".join(repr(x) for x in P0_PRINTED)]),
    ("powered_descent_open_loop", ("alt_thrust_down", {}), ["thrust_up_only=false"]),
    ("powered_descent_open_loop", ("alt_diagonal", {}), ["dispersion=diagonal"]),
    ("powered_descent_chance", ("alt_chance_default", {}), []),
    ("powered_descent_chance", ("alt_weights_as_printed", WEIGHTS_PRINTED),
     ["%s=%s" % kv for kv in WEIGHTS_PRINTED.items()]),
    ("powered_descent_chance", ("alt_absolute", {}), ["feedback_form=absolute"]),
    ("powered_descent_chance", ("alt_joint", {"p": "%g" % P_PRINTED, "p_each": P_EACH}),
     ["p=" + P_EACH]),
    ("powered_descent_chance", ("alt_chance_per_node", {}), ["scheme=trapezoidal"]),
    ("powered_descent_saturated", ("alt_saturated_default", {}), []),
    ("powered_descent_saturated", ("alt_saturated_per_node", {}), ["scheme=trapezoidal"]),
]


def alternative_solve(k, out, s):
    """One reading of ALTERNATIVES on its own (a job of the pool, with its own log)."""
    problem, _, overrides = ALTERNATIVES[k]
    d = os.path.join(out, "runs", "alternatives")
    os.makedirs(d, exist_ok=True)
    solve_into(statlin, os.path.join(d, "alt%d" % k), os.path.join(d, "alt%d.log" % k),
               statlin.config(problem, overrides), "direct", nodes=s["alt_nodes"], max_iter=1500)


def alternatives_table(out):
    d = os.path.join(out, "runs", "alternatives")
    rows = []
    for k, (problem, (reading, values), overrides) in enumerate(ALTERNATIVES):
        p = os.path.join(d, "alt%d" % k, "solution.json")
        sol = load(p) if os.path.exists(p) else None
        ok = bool(sol and sol["converged"])
        std = ", ".join(fmt(x, 3) for x in sol["final_std"][:4]) if sol else "-"
        # The NLP's final mean against CVODES integrating the same control.
        gap = (", ".join(fmt(abs(x), 2) for x in sol["reintegration"]["final_mean_gap"][:2])
               if ok else "-")
        rows.append(PART("alt_row", problem=problem.replace("powered_descent_", ""),
                         reading=PART(reading, **values), converged=PART("yes" if ok else "no"),
                         tf=fmt(sol["tf"]) if ok else "-", std=std if ok else "-",
                         cost=fmt(sol["cost"]["total"]) if ok else "-", gap=gap))
    text = fill(read_template("alternatives.md"), {"rows": "\n".join(rows)}, "alternatives.md")
    return write_text(out, "alternatives.md", text)


# ---- the table and the report --------------------------------------------------------

COLUMNS = (["problem", "method", "converged", "tf", "final_mass", "cost_total", "cost_fuel",
            "cost_terminal_cov", "cost_running_cov", "cost_regularization"]
           + ["sl_std_" + x for x in STATES] + ["reint_std_" + x for x in STATES]
           + ["mc1k_std_" + x for x in STATES] + ["mc1k_ci_" + x for x in STATES]
           + ["mc100k_std_" + x for x in STATES] + ["mc100k_ci_" + x for x in STATES]
           + ["iterations", "paper_tf", "diff_tf"] + ["paper_std_" + x for x in STATES]
           + ["diff_std_" + x for x in STATES]
           + ["flight_gap_pos", "flight_gap_vel", "flight_gap_mass", "flies"])


def write_table(out, rows):
    for r in rows:
        tf, std = RESULTS[dict(PROBLEMS)[r["problem"]]]
        r["paper_tf"] = tf
        r["diff_tf"] = r["tf"] - tf if "tf" in r else None
        for i, x in enumerate(STATES):
            r["paper_std_" + x] = std[i]
            # The Monte Carlo with the most samples is the measured spread.
            mc = r.get("mc100k_std_" + x, r.get("mc1k_std_" + x))
            r["diff_std_" + x] = mc - std[i] if mc is not None else None
    with open(os.path.join(out, "table.csv.tmp"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow(["%.10g" % r[c] if isinstance(r.get(c), float) else
                        ("" if r.get(c) is None else r.get(c)) for c in COLUMNS])
    os.replace(os.path.join(out, "table.csv.tmp"), os.path.join(out, "table.csv"))
    md = []
    for r in rows:
        def stds(prefix, ci=None):
            if prefix + "y" not in r:
                return "-"
            if ci:
                return ", ".join("%s ± %s" % (fmt(r[prefix + x], 3), fmt(r[ci + x], 2))
                                 for x in STATES)
            return ", ".join(fmt(r[prefix + x], 3) for x in STATES)
        cost = ("%s (%s, %s, %s, %s)" % tuple(fmt(r.get("cost_" + k), 4) for k in (
            "total", "fuel", "terminal_cov", "running_cov", "regularization"))
                if "cost_total" in r else "-")
        md.append(PART(
            "table_row", problem=label(r["problem"]), method=r["method"],
            converged=PART("yes" if r["converged"] else "no"), tf=fmt(r.get("tf"), 4),
            paper_tf=str(r["paper_tf"]), final_mass=fmt(r.get("final_mass"), 6), cost=cost,
            sl_std=stds("sl_std_"), reint_std=stds("reint_std_"),
            mc1k_std=stds("mc1k_std_", "mc1k_ci_"), mc100k_std=stds("mc100k_std_", "mc100k_ci_"),
            paper_std=", ".join(str(r["paper_std_" + x]) for x in STATES),
            iterations=str(r.get("iterations", "-")),
            flight="-" if "flight_gap_pos" not in r else "%s m, %s m/s, %s kg (%s)" % (
                fmt(r["flight_gap_pos"], 2), fmt(r["flight_gap_vel"], 2),
                fmt(r["flight_gap_mass"], 2), PART("yes" if r["flies"] else "no"))))
    text = fill(read_template("table.md"), {"rows": "\n".join(md)}, "table.md")
    return write_text(out, "table.md", text)


def section(name, rows, **values):
    """A part of parts.md ending with a table of `rows`, followed by a blank line; "" without
    rows (the section is left out)."""
    return PART(name, rows="\n".join(rows), **values) + "\n\n" if rows else ""


def strategy_section(out, s):
    """The stages of each direct solve by the global strategy (solution.json's `strategy`)."""
    rows = []
    for key, _ in PROBLEMS:
        path = os.path.join(out, "runs", key, "direct", "solution.json")
        st = load(path).get("strategy") if os.path.exists(path) else None
        if not st or st["strategy"] != "global":
            continue
        for stage in st["stages"]:
            replaced = stage.get("replaced_nodes")
            rows.append(PART(
                "strategy_row", problem=label(key),
                stage=stage["name"] + (" *" if stage["name"] == st["kept"] else ""),
                nodes="%d" % stage["nodes"], iterations="%d" % stage["iterations"],
                cost=fmt(stage["cost"], 7) if stage["converged"] else "no (%s)" % stage["termination"],
                tf=fmt(stage["tf"], 6),
                replaced="" if replaced is None else "%d (%s)" % (replaced, fmt(stage["largest_gain"], 3)),
                wall=fmt(stage["wall_s"], 3)))
    return section("strategy", rows, coarse="%d" % s["coarse_nodes"], nodes="%d" % s["nodes"])


def pontryagin_section(out):
    """Pontryagin's conditions on each direct solution (`statlin pmp`)."""
    rows = []
    for key, _ in PROBLEMS:
        d = os.path.join(out, "runs", key, "direct-pmp")
        if not os.path.exists(os.path.join(d, "pmp.json")):
            continue
        j = load(os.path.join(d, "pmp.json"))
        rows.append(PART(
            "pontryagin_row", problem=label(key), nodes="%d" % j["nodes"], H_min=fmt(j["H_min"]),
            H_max=fmt(j["H_max"]), spread=fmt(j["H_spread"], 3),
            lc_fails="%d" % j["lc_violations"], ascent_fails="%d" % j["ascent_failures"],
            ascent_gain=fmt(j["worst_ascent_gain"], 3), ascent_t=fmt(j["worst_ascent_gain_t"], 3),
            beaten="%d" % j["nodes_beaten_by_sample"], sampled_gap=fmt(j["worst_sampled_gap"], 3),
            sampled_t=fmt(j["worst_sampled_gap_t"], 3)))
    return section("pontryagin", rows)


def path_lines(name, p):
    """The report's lines on one continuation path (paths.json entry p)."""
    steps = p.get("steps", [])
    head = dict(param=p["param"], problem=p["problem"], status=str(p.get("status")),
                accepted="%d" % p["accepted"], rejected="%d" % p["rejected"])
    if p.get("status") == "completed":
        lines = [PART("path", **head)]
    else:
        lines = [PART("path_stopped", reason=str(p.get("reason")), **head)]
    if steps:
        a, b = steps[0], steps[-1]
        lines.append(PART("path_ends", param=p["param"], value_from=fmt(a["value"]),
                          value_to=fmt(b["value"]), tf_from=fmt(a["tf"]),
                          std_from=fmt(a["final_std"]["y"], 3), tf_to=fmt(b["tf"]),
                          std_to=fmt(b["final_std"]["y"], 3)))
        if "saturated_fraction" in b:
            lines.append(PART("path_saturation", end=fmt(b["saturated_fraction"], 3),
                              start=fmt(a["saturated_fraction"], 3),
                              margin_up=fmt(b["min_margin_up"], 3),
                              margin_down=fmt(b["min_margin_down"], 3)))
        if "near_bound_fraction" in b:
            lines.append(PART("path_near_bound", end=fmt(b["near_bound_fraction"], 3),
                              structure=str(b.get("structure")),
                              switching_times=str(b.get("switching_times"))))
    lines.append(PART("path_figure", name=name))
    return lines


def indicator_lines(s, paths):
    """The error indicator against the Monte Carlo error along the paths that measure it."""
    lines = []
    for name, values in (("sigma_saturated", {"sigma_to": fmt(s["sigma_to"])}),
                         ("P0_open_loop", {})):
        steps = [x for x in paths.get(name, {}).get("steps", []) if "mc_max_rel_err_mean" in x]
        if not steps:
            continue
        ind = [x["error_indicator"] for x in steps]
        rc = {q: rank_correlation(ind, [x["mc_max_rel_err_" + q] for x in steps])
              for q in ("mean", "cov")}
        a, b = steps[0], steps[-1]
        lines.append(PART(
            "indicator", path=PART("indicator_" + name, **values), steps="%d" % len(steps),
            ind_from=fmt(a["error_indicator"], 3), ind_to=fmt(b["error_indicator"], 3),
            ind_ratio=fmt(b["error_indicator"] / a["error_indicator"], 3),
            mean_from=fmt(a["mc_max_rel_err_mean"], 3), mean_to=fmt(b["mc_max_rel_err_mean"], 3),
            cov_from=fmt(a["mc_max_rel_err_cov"], 3), cov_to=fmt(b["mc_max_rel_err_cov"], 3),
            rc_mean=fmt(rc["mean"], 3), rc_cov=fmt(rc["cov"], 3)))
        # The verdict, by a stated rule: the indicator "tracks" an error when both
        # move by more than 2x along the path and their rank correlation is >= 0.8.
        spread = lambda v: max(v) / max(min(v), 1e-300)
        verdicts = []
        for q in ("mean", "cov"):
            err = [x["mc_max_rel_err_" + q] for x in steps]
            what = PART("quantity_" + q)
            if spread(ind) < 1.1 and spread(err) < 1.1:
                verdicts.append(PART("verdict_still", quantity=what))
            elif spread(ind) > 2 and spread(err) > 2 and rc[q] >= 0.8:
                verdicts.append(PART("verdict_tracks", quantity=what,
                                     ind_spread=fmt(spread(ind), 3), err_spread=fmt(spread(err), 3)))
            else:
                verdicts.append(PART("verdict_untracked", quantity=what,
                                     ind_spread=fmt(spread(ind), 3), err_spread=fmt(spread(err), 3),
                                     rc=fmt(rc[q], 3)))
        lines.append(PART("verdict", verdicts="; ".join(verdicts)))
    return lines


def write_report(out, s, reduced, table, paths, access, alternatives, wall, times):
    printed_mass = P0_PRINTED[4]
    values = {
        "title": PART("title_reduced" if reduced else "title"),
        "reduced_flag": " --reduced" if reduced else "",
        "machine": platform.machine(), "cores": "%d" % (os.cpu_count() or 1),
        "platform": platform.platform(), "wall": "%.0f" % wall,
        "nodes": "%d" % s["nodes"], "coarse_nodes": str(s["coarse_nodes"] or "-"),
        "ms_intervals": "%d" % s["ms_intervals"], "mc": "%d" % s["mc"],
        "mc_big": PART("mc_big", mc_big="%d" % s["mc_big"]) if s["mc_big"] else "",
        "table": table,
        "printed_mass_variance": "%g" % printed_mass,
        "printed_mass_std": "%g" % math.sqrt(printed_mass),
        "printed_Q_scale": WEIGHTS_PRINTED["Q_scale"],
        "printed_gain_penalty": WEIGHTS_PRINTED["gain_penalty"],
        "alt_nodes": "%d" % s["alt_nodes"], "alternatives": alternatives,
        "strategy": strategy_section(out, s),
        "pontryagin": pontryagin_section(out),
        "paths": "".join(line + "\n" for name, p in paths.items() for line in path_lines(name, p)),
        "accessibility": access,
        "indicator": "".join(line + "\n" for line in indicator_lines(s, paths)),
        "wall_times": "\n".join(PART("wall_time_row", item=t[0], method=t[1], stage=t[2],
                                     wall="%.1f" % t[3]) for t in times),
    }
    write_text(out, "report.md", fill(read_template("report.md"), values, "report.md"))


def copy_results(out, results):
    """The committed copy: report.md, table.md and three figures of OUT into `results`."""
    os.makedirs(results, exist_ok=True)
    for f in ("fig2_open_loop.png", "fig5_moment_errors.png", "error_indicator.png"):
        if os.path.exists(os.path.join(out, f)):
            shutil.copyfile(os.path.join(out, f), os.path.join(results, f))
    for f in ("table.md", "report.md"):
        shutil.copyfile(os.path.join(out, f), os.path.join(results, f))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "paper", "out"))
    ap.add_argument("--reduced", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--results", help="copy the report, table and figures here too")
    a = ap.parse_args()
    if not os.access(BIN, os.X_OK):
        fail("%s is missing: build first (make build)" % BIN)
    t0 = time.time()
    s = settings(a.reduced)
    shutil.rmtree(a.out, ignore_errors=True)
    os.makedirs(a.out)
    log = os.path.join(a.out, "statlin.log")
    rows, times = [], []
    # Processes, not threads: IPOPT solves one at a time in a process (MUMPS is not
    # thread-safe), so two pipelines in one process would take turns.
    with futures.ProcessPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        # The longest first (Problems 8 and 7, about 330 s each on this machine),
        # then the shorter pipelines and the alternatives' single solves, which
        # fill the gaps.
        order = ["chance", "saturated", "open_loop", "open_loop_uz_free"]
        jobs = {k: pool.submit(problem_pipeline, k, p, a.out, s,
                               os.path.join(a.out, "statlin-%s.log" % k))
                for k, p in sorted(PROBLEMS, key=lambda x: order.index(x[0]))}
        paths_job = pool.submit(paths_pipeline, a.out, s, os.path.join(a.out, "statlin-paths.log"))
        alt_jobs = [pool.submit(alternative_solve, k, a.out, s) for k in range(len(ALTERNATIVES))]
        for k, _ in PROBLEMS:
            r, t = jobs[k].result()
            rows += r
            times += t
        paths, t = paths_job.result()
        times += t
        for j in alt_jobs:
            j.result()
    alternatives = alternatives_table(a.out)
    access, _ = accessibility_table(a.out, a.reduced, log)
    table = write_table(a.out, rows)
    with open(os.path.join(a.out, "paths.json"), "w") as f:
        json.dump(paths, f, indent=1, sort_keys=True)
    wall = time.time() - t0
    with open(os.path.join(a.out, "timings.csv"), "w") as f:
        f.write("item,method,stage,wall_s\n")
        for t in times:
            f.write("%s,%s,%s,%.3f\n" % t)
    write_report(a.out, s, a.reduced, table, paths, access, alternatives, wall, times)
    if a.results:
        copy_results(a.out, a.results)
    print("make_paper: %s written in %.0f s" % (a.out, wall))


if __name__ == "__main__":
    main()
