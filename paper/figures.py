#!/usr/bin/python3
"""The paper's figures from statlin's output files.

    /usr/bin/python3 paper/figures.py trajectories SOLUTION_DIR MC_DIR --out FILE.png [--title T]
    /usr/bin/python3 paper/figures.py moments MC_DIR --out FILE.png [--title T]

`trajectories` is the equivalent of Figs. 2-4: on the left, Monte Carlo sample
paths in the (y, z) plane (MC_DIR/samples.csv, from `statlin mc ... --paths K`),
the SL mean (SOLUTION_DIR/trajectory.csv) and its 3-sigma ellipses of the
(y, z) covariance block at ten times; on the right, the thrust norm of the mean
(trajectory.csv u_norm, a fraction of T) between the actuator bounds umin,
umax (solution.json config), and for the feedback problems the min-max band of
the norm the samples realised (mc_errors.csv u_norm_min, u_norm_max) with a few
sample curves.

`moments` is the equivalent of Fig. 5: the relative errors of the SL mean and
covariance against Monte Carlo over time (mc_errors.csv rel_err_mean,
rel_err_cov).

The PNG files carry no time stamp or version: the same inputs give the same bytes.
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# Paper figure and problem of each built-in problem.
PAPER = {
    "powered_descent_open_loop": "paper Fig. 2, Problem 5: open-loop thrust",
    "powered_descent_chance": "paper Fig. 3, Problem 8: partial feedback, chance constraints",
    "powered_descent_saturated": "paper Fig. 4, Problem 7: partial feedback, smooth saturation",
}
ELLIPSES = 10
SAMPLE_CURVES = 5  # realised-norm curves drawn on the right panel of feedback problems
DPI = 150

plt.rcParams.update({
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "legend.fontsize": 8.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
})


class InputError(Exception):
    pass


def read_csv(path):
    """A statlin CSV (a header row, then numbers) as {column: array}."""
    if not os.path.exists(path):
        raise InputError("%s: no such file" % path)
    with open(path) as f:
        header = f.readline().strip().split(",")
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as e:
        raise InputError("%s: %s" % (path, e))
    if data.shape[0] == 0 or data.shape[1] != len(header):
        raise InputError("%s: expected rows of %d numbers" % (path, len(header)))
    return {name: data[:, i] for i, name in enumerate(header)}


def read_json(path):
    if not os.path.exists(path):
        raise InputError("%s: no such file" % path)
    with open(path) as f:
        return json.load(f)


def column(table, name, path):
    if name not in table:
        raise InputError("%s: no column '%s'" % (path, name))
    return table[name]


def save(fig, out):
    """Writes the PNG atomically and without metadata that changes from run to run."""
    d = os.path.dirname(os.path.abspath(out))
    os.makedirs(d, exist_ok=True)
    tmp = out + ".tmp"
    fig.savefig(tmp, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    os.replace(tmp, out)


def ellipse(m, P, k=3.0, n=121):
    """Points of {m + k L w : |w| = 1}, L L^T = P (2 x 2)."""
    w, V = np.linalg.eigh(P)
    L = V * np.sqrt(np.maximum(w, 0.0))
    a = np.linspace(0.0, 2.0 * np.pi, n)
    return m[:, None] + k * L @ np.vstack([np.cos(a), np.sin(a)])


# Candidate places of the landing zoom, in axes coordinates: right above the
# final-std box, left below the legend, bottom centre.
INSET_SPOTS = ([0.665, 0.25, 0.315, 0.29], [0.05, 0.27, 0.315, 0.29], [0.33, 0.05, 0.315, 0.29])


def free_spot(ax, x, y):
    """The candidate inset rectangle that covers the fewest of the points (x, y)."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    u, v = (x - x0) / (x1 - x0), (y - y0) / (y1 - y0)
    pad = 0.03  # the tick labels around the inset

    def covered(r):
        return np.count_nonzero((u > r[0] - 2 * pad) & (u < r[0] + r[2] + pad)
                                & (v > r[1] - pad) & (v < r[1] + r[3] + pad))
    return min(INSET_SPOTS, key=covered)


def is_feedback(problem):
    return "saturated" in problem or "chance" in problem


def samples_by_index(samples):
    """{sample index: row indices}, in index order."""
    idx = samples["sample"].astype(int)
    return {i: np.flatnonzero(idx == i) for i in np.unique(idx)}


def trajectories(solution_dir, mc_dir, out, title=None):
    sol_path = os.path.join(solution_dir, "solution.json")
    traj_path = os.path.join(solution_dir, "trajectory.csv")
    samples_path = os.path.join(mc_dir, "samples.csv")
    errors_path = os.path.join(mc_dir, "mc_errors.csv")
    sol = read_json(sol_path)
    mc = read_json(os.path.join(mc_dir, "mc.json"))
    traj = read_csv(traj_path)
    if not os.path.exists(samples_path):
        raise InputError("%s: no such file (run `statlin mc ... --paths K`)" % samples_path)
    samples = read_csv(samples_path)
    errors = read_csv(errors_path)
    problem = sol.get("problem", "")
    config = sol.get("config", {})
    for key in ("T", "umin", "umax"):
        if key not in config:
            raise InputError("%s: config has no '%s' (not a powered-descent solution?)"
                             % (sol_path, key))
    T, umin, umax = config["T"], config["umin"], config["umax"]
    feedback = is_feedback(problem)

    t = column(traj, "t", traj_path)
    my, mz = column(traj, "m_y", traj_path), column(traj, "m_z", traj_path)
    Pyy, Pyz, Pzz = (column(traj, c, traj_path) for c in ("P_y_y", "P_y_z", "P_z_z"))
    u_norm = column(traj, "u_norm", traj_path)
    for c in ("sample", "t", "y", "z", "u_norm"):
        column(samples, c, samples_path)
    paths = samples_by_index(samples)

    fig, (ax, au) = plt.subplots(1, 2, figsize=(12.5, 5.4),
                                 gridspec_kw={"width_ratios": [1.0, 1.0]})

    # ---- left: the (y, z) plane ------------------------------------------------
    for n, (i, rows) in enumerate(paths.items()):
        ax.plot(samples["y"][rows], samples["z"][rows], color="0.45", lw=0.5, alpha=0.45,
                label="MC samples (%d of %d)" % (len(paths), mc["samples"]) if n == 0 else None,
                zorder=1)
    ax.plot(my, mz, color="C0", lw=2.0, label="SL mean (solution)", zorder=3)
    # The SL mean under the same control re-integrated by CVODES on the MC grid: where
    # it leaves the solution's mean, the solver's grid is too coarse for its control.
    sy = column(errors, "sl_mean_y", errors_path)
    sz = column(errors, "sl_mean_z", errors_path)
    ax.plot(sy, sz, color="C2", lw=1.2, ls="--", zorder=3,
            label="SL mean re-integrated (CVODES)")
    te = np.linspace(t[0], t[-1], ELLIPSES)
    rows = sorted(set(int(np.argmin(np.abs(t - x))) for x in te))
    for n, k in enumerate(rows):
        e = ellipse(np.array([my[k], mz[k]]), np.array([[Pyy[k], Pyz[k]], [Pyz[k], Pzz[k]]]))
        ax.plot(e[0], e[1], color="C3", lw=1.2, zorder=4,
                label="SL 3σ ellipse of (y, z), %d times" % len(rows) if n == 0 else None)
    ax.plot(my[0], mz[0], "o", color="C0", ms=6, zorder=5, label="start (mean)")
    ax.plot(0.0, 0.0, marker="*", color="k", ms=11, ls="none", zorder=5, label="target r = 0")
    ax.set_xlabel("y (m)")
    ax.set_ylabel("z (m)")
    ax.set_title("Trajectories in the (y, z) plane")
    ax.legend(loc="upper left")
    std = lambda v: ", ".join("%.1f" % x for x in v[:4])  # noqa: E731
    ax.text(0.98, 0.02,
            "final std (y, z, vy, vz) in m, m/s\nsolution: %s\nSL re-integrated: %s\n"
            "MC: %s\ntf = %.2f s" % (std(sol["final_std"]), std(mc["sl_final_std"]),
                                     std(mc["final_std"]), sol["tf"]),
            transform=ax.transAxes, ha="right", va="bottom", fontsize=8.5,
            bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))

    # Zoom on the landing, where the spread is visible: the last fifth of the path,
    # in whichever free spot of the panel hides the fewest points of the paths.
    last = t >= t[-1] - 0.2 * (t[-1] - t[0])
    inset = ax.inset_axes(free_spot(ax, np.concatenate([samples["y"], my]),
                                    np.concatenate([samples["z"], mz])))
    for rows_i in paths.values():
        ts = samples["t"][rows_i]
        sel = rows_i[ts >= t[-1] - 0.2 * (t[-1] - t[0])]
        inset.plot(samples["y"][sel], samples["z"][sel], color="0.45", lw=0.5, alpha=0.45)
    inset.plot(my[last], mz[last], color="C0", lw=1.6)
    et = column(errors, "t", errors_path)
    elast = et >= t[-1] - 0.2 * (t[-1] - t[0])
    inset.plot(sy[elast], sz[elast], color="C2", lw=1.0, ls="--")
    for k in rows:
        if last[k]:
            e = ellipse(np.array([my[k], mz[k]]), np.array([[Pyy[k], Pyz[k]], [Pyz[k], Pzz[k]]]))
            inset.plot(e[0], e[1], color="C3", lw=1.0)
    inset.plot(0.0, 0.0, marker="*", color="k", ms=9)
    inset.text(0.03, 0.96, "landing: last 20% of tf", transform=inset.transAxes, ha="left",
               va="top", fontsize=7.5, bbox=dict(fc="white", ec="none", alpha=0.8, pad=1))
    inset.tick_params(labelsize=7)
    inset.grid(True, alpha=0.3)

    # ---- right: the thrust norm ------------------------------------------------
    if feedback:
        # The recorded norm is what the true SDE applies (Ocp::applied_control_norm:
        # the exact saturation of the command at the sample's state).
        realised = lambda v: np.asarray(v)  # noqa: E731
        lo = realised(column(errors, "u_norm_min", errors_path))
        hi = realised(column(errors, "u_norm_max", errors_path))
        au.fill_between(et, lo, hi, color="C1", alpha=0.3, lw=0,
                        label="samples' ‖u‖: min–max over all %d" % mc["samples"])
        for n, rows_i in enumerate(list(paths.values())[:SAMPLE_CURVES]):
            au.plot(samples["t"][rows_i], realised(samples["u_norm"][rows_i]), color="C1", lw=0.7,
                    alpha=0.9, label="samples' ‖u‖ (%d of them)" % min(SAMPLE_CURVES, len(paths))
                    if n == 0 else None)
    au.plot(t, u_norm, color="C0", lw=2.0,
            label="‖u‖ at the SL mean (solution)" if feedback else
            "‖u‖ (open loop: the same for every sample)")
    au.axhline(umax, color="k", ls="--", lw=1.0)
    au.axhline(umin, color="k", ls="--", lw=1.0)
    au.text(t[0] + 0.01 * (t[-1] - t[0]), umax + 0.012, "umax = %g T" % umax, va="bottom",
            ha="left", fontsize=8.5)
    au.text(t[0] + 0.01 * (t[-1] - t[0]), umin - 0.012, "umin = %g T" % umin, va="top",
            ha="left", fontsize=8.5)
    au.set_ylim(0.0, 1.0)
    au.set_xlim(t[0], t[-1])
    au.set_xlabel("t (s)")
    au.set_ylabel("‖u‖ (fraction of T)")
    au.set_title("Thrust norm" + (" (samples: with the exact saturation the SDE applies)"
                                  if feedback else ""))
    sec = au.secondary_yaxis("right", functions=(lambda x: x * T / 1e3, lambda x: x * 1e3 / T))
    sec.set_ylabel("thrust (kN), T = %g kN" % (T / 1e3))
    au.legend(loc="lower center")

    fig.suptitle(title or ("%s — %s" % (problem, PAPER.get(problem, ""))).rstrip(" —"))
    fig.tight_layout()
    save(fig, out)


def moments(mc_dir, out, title=None):
    errors_path = os.path.join(mc_dir, "mc_errors.csv")
    mc = read_json(os.path.join(mc_dir, "mc.json"))
    errors = read_csv(errors_path)
    t = column(errors, "t", errors_path)
    N = mc["samples"]
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 4.3), sharex=True)
    panels = [
        ("rel_err_mean", "mean", "|m_SL − m_MC| / |m_MC|", "C0"),
        ("rel_err_cov", "covariance", "‖P_SL − P_MC‖_F / ‖P_MC‖_F", "C3"),
    ]
    for a, (name, what, formula, color) in zip(axes, panels):
        e = column(errors, name, errors_path)
        e = np.where(e > 0.0, e, np.nan)  # a log axis: an exact zero is not drawn
        a.semilogy(t, e, color=color, lw=1.6, label=formula)
        finite = e[np.isfinite(e)]
        if finite.size:  # whole decades, at least two, so that the ticks are 10^k
            lo = np.floor(np.log10(finite.min()))
            hi = max(np.ceil(np.log10(finite.max())), lo + 2)
            if name == "rel_err_cov":
                hi = max(hi, np.ceil(np.log10(np.sqrt(2.0 / N))))
            a.set_ylim(10.0 ** lo, 10.0 ** hi)
        a.set_title("Relative error of the SL %s" % what)
        a.set_xlabel("t (s)")
        a.set_xlim(t[0], t[-1])
        a.grid(True, which="both", alpha=0.25)
    # The sampling error of a Monte Carlo variance, a scale for the covariance panel.
    axes[1].axhline(np.sqrt(2.0 / N), color="0.4", ls=":", lw=1.2,
                    label="√(2/N): MC sampling error of a variance")
    axes[0].set_ylabel("relative error")
    for a in axes:
        a.legend(loc="best")
    fig.suptitle(title or "%s — SL against Monte Carlo (N = %d, seed %d; paper Fig. 5)"
                 % (mc.get("problem", ""), N, mc.get("seed", 0)))
    fig.tight_layout()
    save(fig, out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="figure", required=True)
    p = sub.add_parser("trajectories", help="paper Figs. 2-4: sample paths and thrust norm")
    p.add_argument("solution_dir")
    p.add_argument("mc_dir")
    p.add_argument("--out", required=True)
    p.add_argument("--title")
    p = sub.add_parser("moments", help="paper Fig. 5: relative errors of the SL moments")
    p.add_argument("mc_dir")
    p.add_argument("--out", required=True)
    p.add_argument("--title")
    a = ap.parse_args(argv)
    try:
        if a.figure == "trajectories":
            trajectories(a.solution_dir, a.mc_dir, a.out, a.title)
        else:
            moments(a.mc_dir, a.out, a.title)
    except (InputError, KeyError) as e:
        print("figures.py: %s" % e, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
