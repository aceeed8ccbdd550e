#!/usr/bin/env python3
"""Fly a statlin plan from its files alone, as a third party would.

The statistical linearization (SL) of the powered descent is implemented here
from the paper's equations (Leparoux, Bonalli, Herisse, Jean: eq. dynVL, the
feedback uFB, the saturation dynsat with the smoothing of eq. sat2, the SL
syslinFB / syslinsat, the cost costCL) and docs/methods.md, not by calling
statlin and not from its sources:

    m' = f(m, u(t, m)),   P' = A P + P A^T + G(m) G(m)^T,   A = D_x f(x, u(t, x)) at x = m,

with f = (v, (T/mu) u - (0, g0), -q |u|), G = sigma_scale sigma / mu (one
Brownian column, or one per state with dispersion = "diagonal"), and the cost
-mu(tf) + tr(Qf P(tf)) + int tr(Q P) + gain_penalty (2 |Kn|^2 + |Kd|^2) dt
(Q, Qf scaled by Q_scale). The plan is read from solution.json and
trajectory.csv only, interpreted as docs/file-formats.md says ("Flying a plan
from the files"), and integrated by scipy's DOP853 (rtol 1e-10), interval by
interval so that a held control's jumps fall on step boundaries.

    fly_from_files.py --bin STATLIN --work DIR CASE
    fly_from_files.py check DIR [DIR ...] [--strict]

Cases (each runs statlin, then flies its files):
  p8         Problem 8 (powered_descent_chance) with its defaults (150 nodes),
             started from data/p8_direct_*.json
  p7         Problem 7 (powered_descent_saturated) with its defaults, started
             from data/p7_direct_75652.json
  p5         Problem 5 (powered_descent_open_loop) at --nodes 40: only the
             agreement with statlin's own re-integration is asserted; the gap
             to the reported values is printed (a mesh problem, issue 22 item 1)
  old-files  `mc`, `solve --init` and `continue --init` give the same numbers
             from a new solution.json and from the same file without the
             `law` block (what an earlier statlin wrote)

For p7 and p8 the flight must land within 0.1 m and 0.01 m/s of the target
in mean, its final mass within 1 kg of solution.json's final_mean, its final
standard deviations within 0.5% of final_std, its cost within 1e-4 (relative)
of cost.total (issue 22 item 2), both from solution.json's `law` block and
from trajectory.csv's columns alone; and the two must agree with statlin's
own CVODES re-integration (solution.json `reintegration`). For contrast the
script also prints the flight of the absolute columns held or interpolated
linearly as they are written (the reading that misses the target).

`check DIR` flies the files in DIR (written by any statlin run of Problems
5, 7 or 8) and prints the figures; with --strict it fails unless the
tolerances above hold.
"""
import argparse
import csv
import glob
import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
NX = 5  # y, z, vy, vz, mu
RTOL = 1e-10
ATOL = 1e-9

# Issue 22 item 2: what a plan that flies must meet.
TARGET_TOL = np.array([0.1, 0.1, 0.01, 0.01])  # m, m, m/s, m/s (the target r = v = 0)
MASS_TOL = 1.0  # kg, against final_mean
STD_REL_TOL = 5e-3  # against final_std
COST_REL_TOL = 1e-4  # against cost.total
# The same flight integrated by statlin's CVODES (rtol 1e-10) and here must
# agree far inside those tolerances: this is what the files decide.
AGREE_FRACTION = 1e-3


def weight_matrix(values, n=NX):
    a = np.asarray(values, dtype=float)
    if a.size == n:
        return np.diag(a)
    if a.size == n * n:
        return a.reshape(n, n)
    raise ValueError("a weight of %d entries" % a.size)


class Descent:
    """The SL of the paper's powered descent, for one of its three problems."""

    def __init__(self, problem, cfg):
        self.problem = problem
        self.feedback = problem in ("powered_descent_saturated", "powered_descent_chance")
        if not self.feedback and problem != "powered_descent_open_loop":
            raise ValueError("not a powered-descent problem: %s" % problem)
        self.T, self.q, self.g0 = cfg["T"], cfg["q"], cfg["g0"]
        self.umin, self.umax = cfg["umin"], cfg["umax"]
        sigma = cfg.get("sigma_scale", 1.0) * np.asarray(cfg["sigma"], dtype=float)
        # G G^T mu^2: G = sigma / mu as one column (paper §4.1) or one per state.
        self.GG_mu2 = np.outer(sigma, sigma) if cfg["dispersion"] == "column" else np.diag(sigma**2)
        qs = cfg.get("Q_scale", 1.0)
        self.Q = qs * weight_matrix(cfg["Q"])
        self.Qf = qs * weight_matrix(cfg["Qf"])
        self.P0 = cfg.get("P0_scale", 1.0) * weight_matrix(cfg["P0"])
        self.m0 = np.array(list(cfg["r0"]) + list(cfg["v0"]) + [cfg["mu0"]], dtype=float)
        self.eps = cfg["eps"] if problem == "powered_descent_saturated" else None
        self.gain_penalty = cfg.get("gain_penalty", 0.0) if self.feedback else 0.0

    def sat(self, s):
        """The thrust norm for the command s and its derivative (eq. dynsat, sat2)."""
        if self.eps is None:  # Problem 8: no saturation in the model
            return s, 1.0
        a, b, e = self.umin, self.umax, self.eps
        ra, rb = math.sqrt((s - a) ** 2 + e * e), math.sqrt((s - b) ** 2 + e * e)
        return 0.5 * (a + b) + 0.5 * (ra - rb), 0.5 * ((s - a) / ra - (s - b) / rb)

    def rhs(self, law, k, t, y):
        m = y[:NX]
        P = y[NX : NX + NX * NX].reshape(NX, NX)
        mu = m[4]
        w = self.T / mu
        A = np.zeros((NX, NX))
        A[0, 2] = A[1, 3] = 1.0
        dm = np.empty(NX)
        dm[0], dm[1] = m[2], m[3]
        if self.feedback:
            s, a, Kn, Kd = law.commands(k, t, m)
            n, dn = self.sat(s)
            c, sn = math.cos(a), math.sin(a)
            uy, uz = n * c, n * sn
            # u(x) = n(x) (cos, sin)(a(x)): D_xbar n = sat'(s) Kn, D_xbar a = Kd.
            A[2, :4] = w * (c * dn * Kn - n * sn * Kd)
            A[3, :4] = w * (sn * dn * Kn + n * c * Kd)
            A[4, :4] = -self.q * math.copysign(1.0, n) * dn * Kn
            norm = abs(n)
            reg = self.gain_penalty * (2.0 * Kn @ Kn + Kd @ Kd)
        else:
            uy, uz = law.value(k, t)
            norm = math.hypot(uy, uz)
            reg = 0.0
        dm[2] = w * uy
        dm[3] = w * uz - self.g0
        dm[4] = -self.q * norm
        A[2, 4] = -w / mu * uy
        A[3, 4] = -w / mu * uz
        dP = A @ P + P @ A.T + self.GG_mu2 / (mu * mu)
        return np.concatenate([dm, dP.ravel(), [np.trace(self.Q @ P), reg]])

    def fly(self, law):
        y = np.concatenate([self.m0, self.P0.ravel(), [0.0, 0.0]])
        t = law.t
        for k in range(len(t) - 1):
            r = solve_ivp(
                lambda tt, yy: self.rhs(law, k, tt, yy),
                (t[k], t[k + 1]),
                y,
                method="DOP853",
                rtol=RTOL,
                atol=ATOL,
            )
            if not r.success:
                raise RuntimeError("interval %d: %s" % (k, r.message))
            y = r.y[:, -1]
        m = y[:NX]
        P = y[NX : NX + NX * NX].reshape(NX, NX)
        terminal = -m[4] + np.trace(self.Qf @ P)
        return {
            "mean": m,
            "std": np.sqrt(np.maximum(np.diag(P), 0.0)),
            "cost": terminal + y[-2] + y[-1],
            "running_cov": y[-2],
            "regularization": y[-1],
            "terminal_cov": np.trace(self.Qf @ P),
        }


class Law:
    """A control law as read from the files: values on sample times t.

    kind "commands": (s, a, Kn, Kd), the commands at the mean and the gains,
                     u(t, x) = (s + Kn.(xbar - mbar)) (cos, sin)(a + Kd.(xbar - mbar));
    kind "absolute": (rho, theta, Kn, Kd), u(t, x) = (rho + Kn.xbar) (cos, sin)(theta + Kd.xbar);
    kind "thrust":   (u_y, u_z).
    Between samples the values are held (piecewise-constant: the last sample
    repeats the one before and is not used) or interpolated linearly in t.
    """

    def __init__(self, t, values, interpolation, kind):
        self.t = np.asarray(t, dtype=float)
        self.v = np.asarray(values, dtype=float)
        if interpolation not in ("piecewise-constant", "piecewise-linear"):
            raise ValueError("interpolation %r" % interpolation)
        self.constant = interpolation == "piecewise-constant"
        self.kind = kind

    def value(self, k, t):
        if self.constant:
            return self.v[k]
        th = (t - self.t[k]) / (self.t[k + 1] - self.t[k])
        return (1.0 - th) * self.v[k] + th * self.v[k + 1]

    def commands(self, k, t, m):
        v = self.value(k, t)
        Kn, Kd = v[2:6], v[6:10]
        if self.kind == "commands":
            return v[0], v[1], Kn, Kd
        assert self.kind == "absolute"
        return v[0] + Kn @ m[:4], v[1] + Kd @ m[:4], Kn, Kd


def read_files(directory):
    with open(os.path.join(directory, "solution.json")) as f:
        sol = json.load(f)
    with open(os.path.join(directory, "trajectory.csv")) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array([[float(c) for c in r] for r in rows[1:]])
    return sol, header, data


def law_from_solution_json(sol, feedback):
    """The `law` block: the law in the form it was held in (docs/file-formats.md)."""
    law = sol["law"]
    if law["form"] == "deviation":
        kind = "commands"
    elif law["form"] == "exported":
        kind = "absolute" if feedback else "thrust"
    else:
        raise ValueError("unknown law form %r" % law["form"])
    if law["t"] != sol["t"]:
        raise ValueError("law.t differs from t")
    return Law(law["t"], law["u"], law["interpolation"], kind)


def law_from_trajectory(sol, header, data, feedback):
    """trajectory.csv alone, read as documented: for a feedback law each
    sample's absolute values at that sample's mean give its commands at the
    mean, s = rho + Kn.mbar and a = theta + Kd.mbar, which are interpolated
    (with the gains) as solution.json's control_interpolation says."""
    t = data[:, header.index("t")]
    names = sol["controls"]
    u = data[:, [header.index(c) for c in names]]
    if not feedback:
        return Law(t, u, sol["control_interpolation"], "thrust")
    mbar = data[:, [header.index("m_" + s) for s in ("y", "z", "vy", "vz")]]
    v = u.copy()
    v[:, 0] = u[:, 0] + np.sum(u[:, 2:6] * mbar, axis=1)
    v[:, 1] = u[:, 1] + np.sum(u[:, 6:10] * mbar, axis=1)
    return Law(t, v, sol["control_interpolation"], "commands")


def naive_laws(sol, header, data):
    """The absolute columns flown as they are written: held, or linear."""
    t = data[:, header.index("t")]
    u = data[:, [header.index(c) for c in sol["controls"]]]
    return {
        "absolute held": Law(t, u, "piecewise-constant", "absolute"),
        "absolute linear": Law(t, u, "piecewise-linear", "absolute"),
    }


def gaps(flight, sol):
    """The flight against the target and against what solution.json reports."""
    mean, std = flight["mean"], flight["std"]
    reported_std = np.array(sol["final_std"], dtype=float)
    rel_std = np.array(
        [abs(std[i] - reported_std[i]) / reported_std[i] for i in range(NX) if reported_std[i] > 0]
    )
    return {
        "target_miss": mean[:4],  # the target is r = v = 0
        "mass_gap": mean[4] - sol["final_mean"][4],
        "std_rel_gap": rel_std,
        "cost_rel_gap": (flight["cost"] - sol["cost"]["total"]) / abs(sol["cost"]["total"]),
    }


def meets(g):
    return (
        np.all(np.abs(g["target_miss"]) <= TARGET_TOL)
        and abs(g["mass_gap"]) <= MASS_TOL
        and np.all(g["std_rel_gap"] <= STD_REL_TOL)
        and abs(g["cost_rel_gap"]) <= COST_REL_TOL
    )


def describe(name, g):
    miss = ", ".join("%.3g" % x for x in g["target_miss"])
    return "%-22s target miss (y, z, vy, vz) = (%s); mass %+.3g kg; std %.2e rel; cost %+.2e rel" % (
        name,
        miss,
        g["mass_gap"],
        np.max(np.abs(g["std_rel_gap"])),
        g["cost_rel_gap"],
    )


def fly_directory(directory, strict, contrast=True):
    """Flies DIR's files; returns a list of failures (empty: all good)."""
    sol, header, data = read_files(directory)
    model = Descent(sol["problem"], sol["config"])
    failures = []
    print("%s: %s, %s, %d nodes, %s" % (directory, sol["problem"], sol["scheme"], sol["nodes"],
                                       sol["control_interpolation"]))
    flights = {}
    if "law" in sol:
        flights["solution.json law"] = model.fly(law_from_solution_json(sol, model.feedback))
    else:
        failures.append("solution.json has no `law` block")
    flights["trajectory.csv"] = model.fly(law_from_trajectory(sol, header, data, model.feedback))
    # statlin's own CVODES re-integration of the law it holds: final_mean - final_mean_gap.
    cvodes = np.array(sol["final_mean"]) - np.array(sol["reintegration"]["final_mean_gap"])
    agree = np.concatenate([TARGET_TOL, [MASS_TOL]]) * AGREE_FRACTION
    for name, flight in flights.items():
        g = gaps(flight, sol)
        print("  " + describe(name, g))
        d = flight["mean"] - cvodes
        print("  %-22s minus statlin's re-integration: (%s)" % ("", ", ".join("%.2g" % x for x in d)))
        if not np.all(np.abs(d) <= agree):
            failures.append("%s: differs from statlin's re-integration by %s (allowed %s)" % (
                name, d, agree))
        if strict and not meets(g):
            failures.append("%s: outside the tolerances: %s" % (name, describe(name, g)))
    if len(flights) == 2:
        a, b = flights["solution.json law"], flights["trajectory.csv"]
        d = np.abs(a["mean"] - b["mean"])
        if not np.all(d <= np.concatenate([TARGET_TOL, [MASS_TOL]]) * AGREE_FRACTION):
            failures.append("the law block and trajectory.csv fly differently: %s" % d)
    if contrast and model.feedback:
        for name, law in naive_laws(sol, header, data).items():
            try:
                print("  " + describe(name, gaps(model.fly(law), sol)) + "  (not the contract)")
            except RuntimeError as e:
                print("  %-22s fails: %s" % (name, e))
    return failures


def run(cmd, timeout=600, ok=(0,)):
    print("+ " + " ".join(cmd), flush=True)
    t0 = time.time()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                       timeout=timeout)
    print(p.stdout.strip().splitlines()[-1] if p.stdout.strip() else "", "(%.1f s)" % (
        time.time() - t0))
    if p.returncode not in ok:
        raise SystemExit("exit %d:\n%s" % (p.returncode, p.stdout))
    return p.stdout


def fresh(path):
    shutil.rmtree(path, ignore_errors=True)
    os.makedirs(path)
    return path


def one_data_file(pattern):
    files = sorted(glob.glob(os.path.join(ROOT, "data", pattern)))
    if len(files) != 1:
        raise SystemExit("expected one data/%s, found %s" % (pattern, files))
    return files[0]


def case_feedback(args, problem, start):
    out = os.path.join(fresh(os.path.join(args.work, problem)), "run")
    run([args.bin, "solve", problem, "--init", start, "--out", out])
    return fly_directory(out, strict=True)


def case_p5(args):
    out = os.path.join(fresh(os.path.join(args.work, "p5")), "run")
    run([args.bin, "solve", "powered_descent_open_loop", "--nodes", "40", "--out", out])
    # Reported, not asserted: the open-loop plan's gap to its own NLP is a mesh
    # problem (issue 22 item 1); what the files decide is asserted.
    return fly_directory(out, strict=False)


def strip_law(src, dst):
    with open(src) as f:
        j = json.load(f)
    if "law" not in j:
        raise SystemExit("%s has no law block to strip" % src)
    del j["law"]
    with open(dst, "w") as f:
        json.dump(j, f, indent=2)


VOLATILE = ("wall_s", "function_eval_s", "ipopt_s", "solution")


def without_volatile(x):
    if isinstance(x, dict):
        return {k: without_volatile(v) for k, v in x.items() if k not in VOLATILE}
    if isinstance(x, list):
        return [without_volatile(v) for v in x]
    return x


def same_json(a, b):
    with open(a) as f, open(b) as g:
        return without_volatile(json.load(f)) == without_volatile(json.load(g))


def same_csv_but_wall(a, b):
    def rows(p):
        with open(p) as f:
            r = list(csv.reader(f))
        drop = [i for i, c in enumerate(r[0]) if c == "wall_s"]
        return [[c for i, c in enumerate(row) if i not in drop] for row in r]

    return rows(a) == rows(b)


def case_old_files(args):
    """mc, solve --init and continue --init read a new file and the same file
    without its `law` block (an earlier statlin's) alike."""
    work = fresh(os.path.join(args.work, "old-files"))
    failures = []
    new_dir = os.path.join(work, "new")
    # Problem 7 from the committed start: a solution with a deviation-form law.
    run([args.bin, "solve", "powered_descent_saturated", "--init",
         os.path.join(ROOT, "data", "p7_direct_75652.json"), "--out", new_dir])
    new = os.path.join(new_dir, "solution.json")
    with open(new) as f:
        if "law" not in json.load(f):
            return ["the new solution.json has no `law` block"]
    old = os.path.join(work, "old.json")
    strip_law(new, old)
    for tag, path in (("new", new), ("old", old)):
        run([args.bin, "mc", path, "--samples", "400", "--seed", "7", "--out",
             os.path.join(work, "mc-" + tag)])
        run([args.bin, "solve", "powered_descent_saturated", "--init", path, "--out",
             os.path.join(work, "init-" + tag)])
        run([args.bin, "continue", "powered_descent_saturated", "--method", "direct", "--init",
             path, "--param", "eps", "--from", "0.02", "--to", "0.021", "--max-steps", "1",
             "--out", os.path.join(work, "cont-" + tag)], ok=(0, 1))
        # Exit 1: the path stopped at its step limit, as asked; one step must be accepted.
        with open(os.path.join(work, "cont-" + tag, "continuation.json")) as f:
            if json.load(f).get("accepted", 0) < 1:
                failures.append("continue --init %s: no step accepted after the start" % tag)
    pairs = [("mc/mc.json", "mc-%s/mc.json"), ("solve --init", "init-%s/solution.json"),
             ("continue step 1", "cont-%s/step-1/solution.json")]
    for name, pattern in pairs:
        a, b = os.path.join(work, pattern % "new"), os.path.join(work, pattern % "old")
        if not (os.path.exists(a) and os.path.exists(b)):
            failures.append("%s: missing %s or %s" % (name, a, b))
        elif not same_json(a, b):
            failures.append("%s: new and old files give different numbers" % name)
        else:
            print("%s: the same from the new and the old file" % name)
    if not same_csv_but_wall(os.path.join(work, "cont-new/path.csv"),
                             os.path.join(work, "cont-old/path.csv")):
        failures.append("continue: path.csv differs between the new and the old file")
    return failures


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "check":
        ap = argparse.ArgumentParser(prog="fly_from_files.py check")
        ap.add_argument("dirs", nargs="+")
        ap.add_argument("--strict", action="store_true")
        a = ap.parse_args(sys.argv[2:])
        failures = []
        for d in a.dirs:
            failures += fly_directory(d, a.strict)
    else:
        ap = argparse.ArgumentParser()
        ap.add_argument("--bin", required=True)
        ap.add_argument("--work", required=True)
        ap.add_argument("case", choices=["p8", "p7", "p5", "old-files"])
        a = ap.parse_args()
        if a.case == "p8":
            failures = case_feedback(a, "powered_descent_chance", one_data_file("p8_direct_*.json"))
        elif a.case == "p7":
            failures = case_feedback(a, "powered_descent_saturated",
                                     os.path.join(ROOT, "data", "p7_direct_75652.json"))
        elif a.case == "p5":
            failures = case_p5(a)
        else:
            failures = case_old_files(a)
    for f in failures:
        print("FAIL: " + f)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
