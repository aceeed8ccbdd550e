#!/usr/bin/python3
"""A simple feasible open-loop reference for the powered descent (not an optimum).

The mean acceleration is affine in time on each axis, chosen so that the
deterministic landing reaches r = 0, v = 0 at tf exactly; the thrust is
u = mu(t) (a(t) + (0, g0)) / T along the mean mass, which is integrated with
the same rate -q |u|. With the paper's Table 1 and tf = 35 s the thrust norm
stays within [umin, umax] = [0.2, 0.8] (checked below), so the control is
admissible for Problem 5. Usage: reference_control.py OUT.csv [tf] [points]
"""
import sys

import numpy as np

T, q, g0 = 1e6, 300.0, 9.81
r0, v0, mu0 = np.array([1000.0, 4000.0]), np.array([-75.0, -200.0]), 40000.0
umin, umax = 0.2, 0.8


def affine_acceleration(tf):
    # a(t) = a0 + a1 t with v(tf) = 0 and r(tf) = 0, per axis (gravity included in a).
    M = np.array([[tf, tf**2 / 2], [tf**2 / 2, tf**3 / 6]])
    coeffs = [np.linalg.solve(M, [-v0[i], -r0[i] - v0[i] * tf]) for i in range(2)]
    return np.array(coeffs)  # rows: axis, columns: a0, a1


def main():
    out = sys.argv[1]
    tf = float(sys.argv[2]) if len(sys.argv) > 2 else 35.0
    points = int(sys.argv[3]) if len(sys.argv) > 3 else 351
    c = affine_acceleration(tf)
    t = np.linspace(0.0, tf, points)
    a = c[:, 0][None, :] + c[:, 1][None, :] * t[:, None]
    thrust_acc = a + np.array([0.0, g0])
    # Mean mass along the way: mu' = -q |u| = -q mu |thrust_acc| / T  =>  mu = mu0 exp(-q/T int |thrust_acc|).
    norm_acc = np.linalg.norm(thrust_acc, axis=1)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (norm_acc[1:] + norm_acc[:-1]) * np.diff(t))])
    mu = mu0 * np.exp(-q / T * integral)
    u = mu[:, None] * thrust_acc / T
    norms = np.linalg.norm(u, axis=1)
    if norms.min() < umin or norms.max() > umax:
        sys.exit(f"reference_control: |u| leaves [{umin}, {umax}] for tf = {tf}")
    with open(out + ".tmp", "w") as f:
        f.write("t,u_y,u_z\n")
        for ti, ui in zip(t, u):
            f.write(f"{ti:.17g},{ui[0]:.17g},{ui[1]:.17g}\n")
    import os
    os.replace(out + ".tmp", out)
    print(f"reference control: tf = {tf} s, |u| in [{norms.min():.3f}, {norms.max():.3f}]", file=sys.stderr)


if __name__ == "__main__":
    main()
