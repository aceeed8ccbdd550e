#!/usr/bin/python3
"""A continuation study: Problem 5 (the paper's open-loop rocket descent) as
the initial dispersion grows, and how far the statistical linearization can
be trusted along the way.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/continuation_study.py [--out DIR]

Follows the collocation solution along a continuable key (default P0_scale,
which scales the initial covariance: the mass standard deviation goes from
400 kg to 3 x 400 kg) from 1 to --stop, checks every accepted plan by Monte
Carlo on the true SDE, and plots the final time, the cost, the final standard
deviations and the SL's error against the Monte Carlo (the paper's Fig. 5
maxima) along the path into DIR/continuation_study.png. Exits 1 when the path
stops early or an SL final standard deviation of the last plan falls outside
the Monte Carlo's 99% confidence interval.
"""
import argparse
import os
import sys

import numpy as np
import statlin


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/continuation_study")
    ap.add_argument("--key", default="P0_scale", help="the continuable key, followed from 1")
    ap.add_argument("--stop", type=float, default=9.0, help="its last value")
    ap.add_argument("--nodes", type=int, default=30)
    ap.add_argument("--samples", type=int, default=1000, help="Monte Carlo samples per plan")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)

    cfg = statlin.config("powered_descent_open_loop")
    path = statlin.continue_path(cfg, a.key, 1.0, a.stop, method="direct", nodes=a.nodes,
                                 out=os.path.join(a.out, "path"))
    print(path)
    if not path.completed:
        sys.exit("the path stopped at %s = %g: %s" % (a.key, path.table["value"][-1], path.reason))

    # path.solutions: the start (step 0) and each accepted step, in order.
    value = np.array([s.config[a.key] for s in path.solutions])
    names = path.solutions[0].state_names
    rows = []
    print("%10s %9s %14s %9s %9s %9s  (SL final std; MC errors, %d samples)"
          % (a.key, "tf (s)", "cost", "std z", "err mean", "err cov", a.samples))
    for v, s in zip(value, path.solutions):
        mc = statlin.monte_carlo(s, samples=a.samples, seed=1, threads=2)
        rows.append((s.tf, s.cost["total"], s.std[-1], mc.max_rel_err_mean, mc.max_rel_err_cov))
        print("%10.4g %9.4f %14.8g %9.4g %9.3g %9.3g"
              % (v, s.tf, s.cost["total"], s.std[-1][names.index("z")], mc.max_rel_err_mean,
                 mc.max_rel_err_cov))
    # The last plan: each SL final std inside the MC's 99% interval (95% half-width scaled).
    inside = np.abs(mc.sl_std[-1] - mc.final_std) <= 2.576 / 1.960 * mc.final_std_ci

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tf, cost, std, err_mean, err_cov = (np.array(c) for c in zip(*rows))
    fig, ax = plt.subplots(1, 4, figsize=(18, 4))
    ax[0].plot(value, tf, "o-")
    ax[0].set(xlabel=a.key, ylabel="tf (s)", title="final time")
    ax[0].ticklabel_format(useOffset=False)
    ax[1].plot(value, cost, "o-")
    ax[1].set(xlabel=a.key, ylabel="cost", title="cost")
    for i, name in enumerate(names):
        ax[2].plot(value, std[:, i] / std[0, i], "o-", label=name)
    ax[2].set(xlabel=a.key, ylabel="final std / its value at the start", title="final dispersion")
    ax[2].legend()
    ax[3].semilogy(value, err_mean, "o-", label="mean")
    ax[3].semilogy(value, err_cov, "s-", label="covariance")
    ax[3].set(xlabel=a.key, ylabel="max relative error", title="SL against Monte Carlo")
    ax[3].legend()
    fig.tight_layout()
    figure = os.path.join(a.out, "continuation_study.png")
    fig.savefig(figure, dpi=110)
    print("wrote", figure)
    if not inside.all():
        sys.exit("the SL's final std is outside the Monte Carlo's 99%% interval for %s"
                 % [n for n, ok in zip(names, inside) if not ok])


if __name__ == "__main__":
    main()
