#!/usr/bin/python3
"""Problem 7's saturation smoothing eps followed by the indirect method, 0.005 to 0.5.

    /usr/bin/python3 paper/p7_eps_indirect.py [--init EXTREMAL.json] [--out DIR]
                                              [--results paper/results] [--check-nodes 300]

The start is the extremal at eps = 0.02 (20 arcs): --init, or solved here from
data/p7_direct_75652.json (the needle step's direct minimum of `make paper`). From it
`statlin continue --method indirect` runs down to 0.005 and up to 0.5 (tangent
predictor, geometric steps). Every accepted step is checked by collocation on
--check-nodes nodes started from its extremal (the independent criterion: the two
methods agree within the collocation's discretisation error, docs/studies/eps-families.md). Writes
p7_eps_indirect.md and .csv and path_eps_indirect_{down,up}.png into --results.
"""
import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import time

from study_io import load, number, paper_values, run_statlin, write_study

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("STATLIN_BIN", os.path.join(ROOT, "build", "bin", "statlin"))
PY = "/usr/bin/python3"
PROBLEM = "powered_descent_saturated"
EPS = number(paper_values(), "parameters", "saturation_eps")  # the paper's, that of the start


def statlin(args, log, allow_failure=False):
    return run_statlin(BIN, args, log, allow_failure)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--init")
    ap.add_argument("--out", default=os.path.join(ROOT, "paper", "out", "p7_eps_indirect"))
    ap.add_argument("--results", default=os.path.join(ROOT, "paper", "results"))
    ap.add_argument("--check-nodes", type=int, default=300)
    ap.add_argument("--max-wall", type=float, default=1800.0, help="per leg, s")
    ap.add_argument("--threads", type=int, default=min(2, os.cpu_count() or 1),
                    help="threads integrating the shooting arcs (the same numbers for any count)")
    ap.add_argument("--reuse", action="store_true",
                    help="keep the legs already in --out (e.g. one stopped by hand) and only "
                         "check and tabulate them")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    log = os.path.join(a.out, "statlin.log")
    open(log, "w").close()
    t0 = time.time()
    init = a.init
    if not init:
        statlin(["solve", PROBLEM, "--method", "indirect", "--arcs", 20, "--threads", a.threads,
                 "--init",
                 os.path.join(ROOT, "data", "p7_direct_75652.json"), "--out",
                 os.path.join(a.out, "start")], log)
        init = os.path.join(a.out, "start", "solution.json")
    legs = {}
    for leg, to in (("down", 0.005), ("up", 0.5)):
        d = os.path.join(a.out, leg)
        if a.reuse and os.path.exists(os.path.join(d, "path.csv")):
            rows = list(csv.DictReader(open(os.path.join(d, "path.csv"))))
            code, wall = None, sum(float(r["wall_s"]) for r in rows)
        else:
            shutil.rmtree(d, ignore_errors=True)
            code, wall = statlin(["continue", PROBLEM, "--param", "eps", "--from", EPS, "--to",
                                  to, "--method", "indirect", "--arcs", 20, "--threads",
                                  a.threads, "--init", init,
                                  "--max-wall", a.max_wall, "--out", d], log, allow_failure=True)
        legs[leg] = dict(dir=d, exit=code, wall=wall)
        subprocess.run([PY, os.path.join(ROOT, "paper", "plot_path.py"), d, "--out",
                        os.path.join(a.results, "path_eps_indirect_%s.png" % leg)], check=True,
                       capture_output=True)
        r = subprocess.run([PY, os.path.join(ROOT, "paper", "plot_path.py"), d, "--summary"],
                           check=True, capture_output=True, text=True)
        legs[leg]["summary"] = json.loads(r.stdout)
    rows = []
    for leg in ("down", "up"):
        d = legs[leg]["dir"]
        path = list(csv.DictReader(open(os.path.join(d, "path.csv"))))
        for p in path:
            if p["accepted"] != "1" or (leg == "up" and p["step"] == "0"):
                continue
            step = os.path.join(d, "step-%s" % p["step"])
            sol = load(os.path.join(step, "solution.json"))
            eps = float(p["value"])
            chk = step + "-direct%d" % a.check_nodes
            code, _ = statlin(["solve", PROBLEM, "--set", "eps=%.17g" % eps, "--nodes",
                               a.check_nodes, "--init", os.path.join(step, "solution.json"),
                               "--out", chk], log, allow_failure=True)
            direct = load(os.path.join(chk, "solution.json"))
            rows.append(dict(eps=eps, leg=leg, tf=sol["tf"], cost=sol["cost"]["total"],
                             std_y=float(p["std_y"]), std_z=float(p["std_z"]),
                             std_vy=float(p["std_vy"]), std_vz=float(p["std_vz"]),
                             newton_iterations=int(p["iterations"]),
                             residual=float(p["residual"]), wall_s=float(p["wall_s"]),
                             switch_times=" ".join("%.3f" % x
                                                   for x in sol["indirect"]["switch_times"]),
                             direct_converged=bool(direct["converged"]),
                             direct_cost=direct["cost"]["total"], direct_tf=direct["tf"]))
    rows.sort(key=lambda r: r["eps"])

    def status(leg):
        st = legs[leg]["summary"].get("status")
        return "stopped from outside while running" if st == "running" else st

    lines = ["# Problem 7: eps followed by the indirect method", "",
             "Generated by `/usr/bin/python3 paper/p7_eps_indirect.py%s` (this run %.0f s on %d "
             "cores%s); nothing typed by hand. From the extremal at eps = %g (20 arcs), "
             "`statlin continue --method indirect` down to 0.005 (%s, %.0f s in its steps) and "
             "up to 0.5 (%s, %.0f s). Each step checked by collocation on %d nodes started "
             "from its extremal." % ("".join(" " + x for x in sys.argv[1:]), time.time() - t0,
                                     os.cpu_count() or 1,
                                     ", the legs reused from an earlier run" if a.reuse else "",
                                     EPS,
                                     status("down"), legs["down"]["wall"], status("up"),
                                     legs["up"]["wall"], a.check_nodes), "",
             "| eps | tf (s) | cost | final std y, z, vy, vz | Newton its | residual | wall (s) "
             "| switches (s) | collocation %d: cost - extremal (relative), tf - extremal (s) |"
             % a.check_nodes, "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        check = ("%.3g (%.1e), %.1e" % (r["direct_cost"] - r["cost"],
                                         (r["direct_cost"] - r["cost"]) / abs(r["cost"]),
                                         r["direct_tf"] - r["tf"])
                 if r["direct_converged"] else "not converged")
        lines.append("| %.4g | %.4f | %.2f | %.2f, %.2f, %.3f, %.3f | %d | %.1e | %.0f | %s | %s |"
                     % (r["eps"], r["tf"], r["cost"], r["std_y"], r["std_z"], r["std_vy"],
                        r["std_vz"], r["newton_iterations"], r["residual"], r["wall_s"],
                        r["switch_times"] or "-", check))
    for leg in ("down", "up"):
        s = legs[leg]["summary"]
        reached = [r["eps"] for r in rows if r["leg"] == leg]
        log_tail = open(os.path.join(legs[leg]["dir"], "path.log")).read().splitlines()
        rejected = [x for x in log_tail if "rejected" in x]
        lines += ["", "- %s: %s, %s steps accepted, %s rejected%s, %.0f s in its steps; the "
                  "last accepted eps = %s; saturation active in the mean on %s of the horizon "
                  "there." % (
                      leg, status(leg), s.get("accepted"), s.get("rejected"),
                      "" if s.get("status") in ("completed", "running") else
                      " (%s)" % s.get("reason"), legs[leg]["wall"],
                      "%.4g" % (max(reached) if leg == "up" else min(reached)) if reached else "-",
                      "%.3g" % s["steps"][-1]["saturated_fraction"] if s.get("steps") else "-")]
        if rejected:
            lines.append("  Last rejection: `%s`" % rejected[-1][:400])
        lines.append("  ![eps %s](path_eps_indirect_%s.png)" % (leg, leg))
    write_study(a.results, "p7_eps_indirect", lines, rows)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
