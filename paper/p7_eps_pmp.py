#!/usr/bin/python3
"""How far Problem 7's direct minima are from Pontryagin extremals, along eps.

    /usr/bin/python3 paper/p7_eps_pmp.py [--out DIR] [--results paper/results] [--nodes 150]

Why the indirect method does not start at eps = 0.5 (issue: continuation): the eps path
by the direct method is run both ways — down from a cold solve at eps = 0.5 (the issue's
start) and up from the direct minimum at eps = 0.02 (data/p7_direct_75652.json) — and
`statlin pmp` checks every accepted step's solution with its multiplier costate: the
spread of H (constant along an extremal of this autonomous free-tf problem, and 0), the
nodes where H_uu is not negative definite at the solution's control (Legendre-Clebsch),
and the largest gain of H by a Newton ascent from the node's control (0 at a maximum).
An indirect solve can start from a direct minimum only near an extremal. Writes
p7_eps_pmp.md and .csv into --results.
"""
import argparse
import csv
import os
import time

from study_io import load, number, paper_values, run_statlin, write_study

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("STATLIN_BIN", os.path.join(ROOT, "build", "bin", "statlin"))
PROBLEM = "powered_descent_saturated"
EPS = number(paper_values(), "parameters", "saturation_eps")  # the paper's, that of the start


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "paper", "out", "p7_eps_pmp"))
    ap.add_argument("--results", default=os.path.join(ROOT, "paper", "results"))
    ap.add_argument("--nodes", type=int, default=150)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    log = os.path.join(a.out, "statlin.log")
    open(log, "w").close()
    t0 = time.time()
    legs = {
        "down": ["--from", 0.5, "--to", 0.005],
        "up": ["--from", EPS, "--to", 0.5, "--init",
               os.path.join(ROOT, "data", "p7_direct_75652.json")],
    }
    rows = []
    for leg, args in legs.items():
        d = os.path.join(a.out, leg)
        run_statlin(BIN, ["continue", PROBLEM, "--param", "eps", "--method", "direct",
                          "--nodes", a.nodes, "--max-steps", 40, "--out", d] + args, log,
                    allow_failure=True)
        with open(os.path.join(d, "path.csv")) as f:
            path = [r for r in csv.DictReader(f) if r["accepted"] == "1"]
        for r in path:
            sol = os.path.join(d, "step-%s" % r["step"], "solution.json")
            if r["converged"] != "1" or not os.path.exists(sol):
                continue
            pmp_dir = os.path.join(d, "pmp-%s" % r["step"])
            run_statlin(BIN, ["pmp", sol, "--out", pmp_dir], log)
            p = load(os.path.join(pmp_dir, "pmp.json"))
            rows.append({
                "leg": leg, "eps": float(r["value"]), "tf": float(r["tf"]),
                "cost": float(r["cost"]), "H_min": p["H_min"], "H_max": p["H_max"],
                "H_spread": p["H_spread"], "lc_violations": p["lc_violations"],
                "nodes": p["nodes"], "worst_ascent_gain": p["worst_ascent_gain"],
                "worst_ascent_gain_t": p["worst_ascent_gain_t"],
                "worst_sampled_gap": p["worst_sampled_gap"],
            })
    wall = time.time() - t0
    lines = [
        "# Problem 7: direct minima against Pontryagin's conditions along eps",
        "",
        "`/usr/bin/python3 paper/p7_eps_pmp.py` (%.0f s): collocation on %d held-trapezoid "
        "nodes along eps (`statlin continue --method direct`), each accepted step checked by "
        "`statlin pmp` with its multiplier costate. `H spread`: (max H - min H) over the nodes, "
        "relative to the size of H's terms (0 on an extremal); `LC`: nodes where H_uu is not "
        "negative definite at the solution's control; `ascent gain`: the largest increase of H "
        "by a Newton ascent from a node's control (0 at a local maximum)." % (wall, a.nodes),
        "",
        "| leg | eps | tf (s) | cost | H in | H spread | LC violated | ascent gain (at t) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append("| %s | %.4g | %.3f | %.2f | [%.0f, %.0f] | %.2g | %d of %d | %.3g (%.2f s) |" % (
            r["leg"], r["eps"], r["tf"], r["cost"], r["H_min"], r["H_max"], r["H_spread"],
            r["lc_violations"], r["nodes"], r["worst_ascent_gain"], r["worst_ascent_gain_t"]))
    write_study(a.results, "p7_eps_pmp", lines, rows)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
