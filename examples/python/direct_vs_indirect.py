#!/usr/bin/python3
"""Direct against indirect: collocation on a refining grid and Pontryagin's
method on Problem 5 (the paper's open-loop descent, downward thrust allowed,
where the shooting converges).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/direct_vs_indirect.py [--out DIR]

Solves by collocation on each grid of --nodes, starts the indirect method
from the finest, and prints the cost, the final time and the largest gap of
the mean trajectory to the indirect extremal for each grid: the collocation
error, which shrinks as the grid is refined (the trapezoid is second order).
Plots both thrusts into DIR/direct_vs_indirect.png. Exits 1 when the
indirect method does not converge or the gap does not shrink.
"""
import argparse
import os
import sys

import numpy as np
import statlin


def mean_gap(direct, indirect):
    """max over the direct nodes and the states of |m_direct - m_indirect|,
    relative to each state's range along the extremal (the indirect mean is
    interpolated linearly on its finer grid, in normalised time)."""
    s_dir, s_ind = direct.t / direct.tf, indirect.t / indirect.tf
    gaps = []
    for i in range(indirect.mean.shape[1]):
        m = np.interp(s_dir, s_ind, indirect.mean[:, i])
        scale = np.ptp(indirect.mean[:, i]) or 1.0
        gaps.append(np.max(np.abs(direct.mean[:, i] - m)) / scale)
    return max(gaps)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/direct_vs_indirect")
    ap.add_argument("--nodes", type=int, nargs="+", default=[20, 40, 80])
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)

    cfg = statlin.config("powered_descent_open_loop", thrust_up_only=False)
    directs = {}
    start = None
    for n in sorted(a.nodes):
        directs[n] = statlin.solve(cfg, nodes=n, init=start)  # each grid from the previous
        start = directs[n]
    finest = directs[max(directs)]
    try:
        indirect = statlin.solve(cfg, method="indirect", init=finest, max_wall=60)
    except statlin.ConvergenceError as e:
        e.solution.save(os.path.join(a.out, "indirect-failed"))
        sys.exit("the indirect method did not converge: %s" % e)
    indirect.save(os.path.join(a.out, "indirect"))

    print("%-22s %14s %10s %12s %10s" % ("method", "cost", "tf (s)", "cost gap", "mean gap"))
    gaps = []
    for n, d in directs.items():
        gaps.append(mean_gap(d, indirect))
        d.save(os.path.join(a.out, "direct-%d" % n))
        print("%-22s %14.10g %10.5f %12.3e %10.3e" % (
            "collocation, %d nodes" % n, d.cost["total"], d.tf,
            (d.cost["total"] - indirect.cost["total"]) / abs(indirect.cost["total"]), gaps[-1]))
    print("%-22s %14.10g %10.5f" % ("indirect", indirect.cost["total"], indirect.tf))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, len(indirect.control_names), figsize=(12, 4), squeeze=False)
    for j, name in enumerate(indirect.control_names):
        ax[0, j].plot(indirect.t, indirect.controls[:, j], "k-", label="indirect")
        ax[0, j].plot(finest.t, finest.controls[:, j], ".", label="collocation, %d nodes"
                      % len(finest.t))
        ax[0, j].set(xlabel="t (s)", title=name)
        ax[0, j].legend()
    fig.tight_layout()
    figure = os.path.join(a.out, "direct_vs_indirect.png")
    fig.savefig(figure, dpi=110)
    print("wrote", figure)
    if len(gaps) > 1 and not all(g1 < g0 for g0, g1 in zip(gaps, gaps[1:])):
        sys.exit("the collocation's gap to the extremal does not shrink with the grid: %s" % gaps)


if __name__ == "__main__":
    main()
