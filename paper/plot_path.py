#!/usr/bin/python3
"""One PNG per continuation path, read from the files `statlin continue` writes.

    /usr/bin/python3 paper/plot_path.py PATH_DIR --out FILE.png [--title T]
    /usr/bin/python3 paper/plot_path.py PATH_DIR --summary     # path facts as JSON on stdout

Panels: tf, cost (split), final standard deviations of the SL (and of the Monte
Carlo check when the path ran one per step) against the continued parameter,
plus a problem-specific panel computed from each step's trajectory.csv:
  - feedback problems: the fraction of the horizon on which the mean command
    rho + Kn.m lies outside [umin, umax] (the saturation is active in the mean),
    and the smallest thrust margins (umax - s, s - umin);
  - the open-loop problem: the fraction of the horizon on which |u| is within
    1e-3 of a bound, and the switching times of |u| (crossings of the midpoint).
Rejected steps are marked on the tf panel.
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PNG_METADATA = {"Software": None}  # no version stamp: identical bytes run to run


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header = rows[0]
    data = np.array([[float(x) for x in r] for r in rows[1:]], dtype=float)
    if data.size == 0:
        data = np.zeros((0, len(header)))
    return header, data


def column(header, data, name):
    return data[:, header.index(name)]


def step_facts(step_dir):
    """Facts of one accepted step from its solution.json and trajectory.csv."""
    sol = json.load(open(os.path.join(step_dir, "solution.json")))
    cfg = sol["config"]
    h, tr = read_csv(os.path.join(step_dir, "trajectory.csv"))
    t = column(h, tr, "t")
    facts = {"tf": sol["tf"]}
    umin, umax = cfg.get("umin"), cfg.get("umax")
    if umin is None or umax is None:
        return facts
    if "nu_rho" in h:
        s = column(h, tr, "nu_rho").copy()
        for x in ("y", "z", "vy", "vz"):
            s += column(h, tr, "nu_Kn_" + x) * column(h, tr, "m_" + x)
        outside = (s > umax) | (s < umin)
        facts["saturated_fraction"] = float(np.trapz(outside.astype(float), t) / t[-1])
        facts["min_margin_up"] = float(np.min(umax - s))
        facts["min_margin_down"] = float(np.min(s - umin))
    else:
        u = column(h, tr, "u_norm")
        scale = cfg.get("T", 1.0) if np.max(u) > 10 * umax else 1.0
        u = u / scale
        near = (np.abs(u - umax) <= 1e-3 * umax) | (np.abs(u - umin) <= 1e-3 * umax)
        facts["near_bound_fraction"] = float(np.trapz(near.astype(float), t) / t[-1])
        mid = 0.5 * (umin + umax)
        above = u > mid
        switches = []
        for k in range(1, len(t)):
            if above[k] != above[k - 1]:
                a, b = u[k - 1] - mid, u[k] - mid
                switches.append(float(t[k - 1] + (t[k] - t[k - 1]) * a / (a - b)))
        facts["switching_times"] = switches
        facts["structure"] = "".join("Max " if a else "Min " for a in
                                     [above[0]] + [above[k] for k in range(1, len(t))
                                                   if above[k] != above[k - 1]]).strip()
    return facts


def load(path_dir):
    header, data = read_csv(os.path.join(path_dir, "path.csv"))
    info = json.load(open(os.path.join(path_dir, "continuation.json")))
    accepted = data[column(header, data, "accepted") == 1]
    facts = []
    for row in accepted:
        d = os.path.join(path_dir, "step-%d" % int(row[header.index("step")]))
        facts.append(step_facts(d) if os.path.exists(os.path.join(d, "solution.json")) else {})
    return header, data, accepted, facts, info


def summary(path_dir):
    header, data, accepted, facts, info = load(path_dir)
    out = {"param": info["arguments"]["param"], "status": info.get("status"),
           "reason": info.get("reason"), "events": info.get("events", []),
           "accepted": int(len(accepted)), "rejected": int(len(data) - len(accepted)),
           "wall_s": info.get("wall_s"), "steps": []}
    stds = [h for h in header if h.startswith("std_")]
    for row, f in zip(accepted, facts):
        s = {"value": row[header.index("value")], "tf": row[header.index("tf")],
             "cost": row[header.index("cost")],
             "final_std": {h[4:]: row[header.index(h)] for h in stds},
             "iterations": int(row[header.index("iterations")]),
             "error_indicator": row[header.index("error_indicator")]}
        for k in ("mc_max_rel_err_mean", "mc_max_rel_err_cov"):
            if not math.isnan(row[header.index(k)]):
                s[k] = row[header.index(k)]
        s.update({k: v for k, v in f.items() if k != "tf"})
        out["steps"].append(s)
    return out


def plot(path_dir, out, title=None):
    header, data, accepted, facts, info = load(path_dir)
    param = info["arguments"]["param"]
    v = column(header, accepted, "value")
    order = np.argsort(v)
    geometric = np.all(v > 0) and v.max() >= 10 * v.min()
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    ax = ax.ravel()

    ax[0].plot(v[order], column(header, accepted, "tf")[order], "o-", ms=3)
    rej = data[column(header, data, "accepted") == 0]
    if len(rej):
        y0 = np.interp(column(header, rej, "value"), v[order],
                       column(header, accepted, "tf")[order])
        ax[0].plot(column(header, rej, "value"), y0, "x", color="tab:red", label="rejected step")
        ax[0].legend(fontsize=8)
    ax[0].set_ylabel("tf (s)")

    for name in ("cost", "fuel", "terminal_cov", "running_cov", "regularization"):
        y = column(header, accepted, name)[order]
        if np.any(np.abs(y) > 0):
            ax[1].plot(v[order], np.abs(y), "o-", ms=3, label=name if name != "cost" else "total")
    ax[1].set_yscale("log")
    ax[1].set_ylabel("|cost term|")
    ax[1].legend(fontsize=8)

    stds = [h for h in header if h.startswith("std_")]
    for k, h in enumerate(stds):
        y = column(header, accepted, h)[order]
        if np.any(y > 0):
            ax[2].plot(v[order], y, "o-", ms=3, color="C%d" % k, label=h[4:] + " (SL)")
    ax[2].set_yscale("log")
    ax[2].set_ylabel("final std (SI units)")
    ax[2].legend(fontsize=8, ncol=2)

    keys = set().union(*[f.keys() for f in facts]) if facts else set()
    f_sorted = [facts[i] for i in order]
    if "saturated_fraction" in keys:
        ax[3].plot(v[order], [f.get("saturated_fraction", np.nan) for f in f_sorted], "o-", ms=3,
                   label="saturation active in the mean (fraction of horizon)")
        ax[3].plot(v[order], [f.get("min_margin_up", np.nan) for f in f_sorted], "s--", ms=3,
                   label="min umax - s")
        ax[3].plot(v[order], [f.get("min_margin_down", np.nan) for f in f_sorted], "^--", ms=3,
                   label="min s - umin")
        ax[3].legend(fontsize=8)
    elif "near_bound_fraction" in keys:
        ax[3].plot(v[order], [f.get("near_bound_fraction", np.nan) for f in f_sorted], "o-",
                   ms=3, label="|u| within 1e-3 of a bound (fraction)")
        for i, f in zip(order, f_sorted):
            for ts in f.get("switching_times", []):
                ax[3].plot(v[i], ts / f["tf"], "k.", ms=4)
        ax[3].plot([], [], "k.", label="switching time / tf")
        ax[3].legend(fontsize=8)
    else:
        ind = column(header, accepted, "error_indicator")[order]
        ax[3].plot(v[order], ind, "o-", ms=3, label="error indicator")
        ax[3].legend(fontsize=8)
    for a in ax:
        a.set_xlabel(param)
        if geometric:
            a.set_xscale("log")
        a.grid(alpha=0.3)
    fig.suptitle(title or "%s: %s from %g to %g (%s)" % (
        os.path.basename(os.path.normpath(path_dir)), param, info["arguments"]["from"],
        info["arguments"]["to"], info.get("status")))
    fig.tight_layout()
    tmp = out + ".tmp.png"
    fig.savefig(tmp, dpi=110, metadata=PNG_METADATA)
    os.replace(tmp, out)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("path_dir")
    ap.add_argument("--out")
    ap.add_argument("--title")
    ap.add_argument("--summary", action="store_true")
    a = ap.parse_args()
    if not os.path.exists(os.path.join(a.path_dir, "path.csv")):
        sys.exit("plot_path.py: %s has no path.csv" % a.path_dir)
    if a.summary:
        json.dump(summary(a.path_dir), sys.stdout, indent=1)
        print()
    if a.out:
        plot(a.path_dir, a.out, a.title)


if __name__ == "__main__":
    main()
