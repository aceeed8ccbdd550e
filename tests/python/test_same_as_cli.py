"""The module's solve, Monte Carlo and simulate write the same files as the
statlin program, bit for bit (wall times aside), on the double integrator,
the linear oscillator and Problem 5 at reduced settings."""
import os

import numpy as np
import pytest

import statlin
from conftest import same_files

MC = dict(samples=200, seed=7, steps=2000, outputs=101)
MC_FLAGS = ["--samples", 200, "--seed", 7, "--steps", 2000, "--outputs", 101]


@pytest.mark.parametrize(
    "problem, method, nodes, sets",
    [
        ("double_integrator", "direct", 20, {"tf_free": True, "time_weight": 1.0}),
        ("linear_oscillator", "direct", 20, {"sigma_scale": 2.0}),
        ("linear_oscillator", "indirect", 21, {}),
        ("linear_oscillator", "multiple-shooting", 11, {}),
        ("powered_descent_open_loop", "direct", 30, {}),
    ],
)
def test_solve_and_monte_carlo_write_what_the_cli_writes(tmp_path, cli, problem, method, nodes,
                                                         sets):
    py_dir, cli_dir = tmp_path / "py", tmp_path / "cli"
    flags = []
    for key, value in sets.items():
        flags += ["--set", f"{key}={str(value).lower() if isinstance(value, bool) else value}"]
    cli("solve", problem, "--method", method, "--nodes", nodes, *flags, "--out", cli_dir)
    cli("mc", cli_dir / "solution.json", *MC_FLAGS, "--out", cli_dir)

    solution = statlin.solve(statlin.config(problem, **sets), method=method, nodes=nodes)
    solution.save(py_dir)
    mc = statlin.monte_carlo(solution, **MC)
    mc.save(py_dir)
    same_files(py_dir, cli_dir, ["solution.json", "trajectory.csv", "mc.json", "mc_errors.csv"])

    # The arrays are the files' numbers.
    stored = statlin.load(cli_dir)
    assert solution.converged and stored.converged
    for name in ("t", "mean", "cov", "controls", "z"):
        assert np.array_equal(getattr(solution, name), getattr(stored, name)), name
    assert solution.cost == stored.cost
    assert solution.tf == stored.tf
    assert mc.json["final_std"] == pytest.approx(list(mc.final_std), rel=0, abs=0)
    assert mc.mean.shape == (101, len(solution.state_names))
    assert mc.rel_err_mean.shape == (101,)


def test_a_loaded_solution_saves_the_same_files_and_runs_the_same_monte_carlo(tmp_path, cli):
    cli("solve", "linear_oscillator", "--nodes", 15, "--out", tmp_path / "cli")
    cli("mc", tmp_path / "cli" / "solution.json", *MC_FLAGS, "--threads", 2, "--out",
        tmp_path / "cli")
    loaded = statlin.load(tmp_path / "cli" / "solution.json")
    loaded.save(tmp_path / "py")
    statlin.monte_carlo(tmp_path / "py", threads=2, **MC).save(tmp_path / "py")
    same_files(tmp_path / "py", tmp_path / "cli",
               ["solution.json", "trajectory.csv", "mc.json", "mc_errors.csv"])


def test_init_from_a_solution_is_the_cli_init(tmp_path, cli):
    cli("solve", "linear_oscillator", "--nodes", 12, "--out", tmp_path / "start")
    cli("solve", "linear_oscillator", "--nodes", 25, "--init", tmp_path / "start" / "solution.json",
        "--out", tmp_path / "cli")
    start = statlin.load(tmp_path / "start")
    statlin.solve("linear_oscillator", nodes=25, init=start).save(tmp_path / "py")
    same_files(tmp_path / "py", tmp_path / "cli", ["solution.json", "trajectory.csv"])
    # An unsaved solution goes through a temporary file: the same numbers.
    fresh = statlin.solve("linear_oscillator", nodes=12)
    again = statlin.solve("linear_oscillator", nodes=25, init=fresh)
    assert np.array_equal(again.z, statlin.load(tmp_path / "cli").z)


def test_simulate_writes_what_the_cli_writes(tmp_path, cli):
    t = np.linspace(0.0, 2.0, 9)
    u = np.sin(t)[:, None]
    control = tmp_path / "control.csv"
    control.write_text("t,u_force\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t, u[:, 0])))
    cli("simulate", "linear_oscillator", "--control", control, *MC_FLAGS, "--out", tmp_path / "cli")
    sim = statlin.simulate("linear_oscillator", t, u, **MC)
    sim.save(tmp_path / "py")
    same_files(tmp_path / "py", tmp_path / "cli", ["trajectory.csv", "mc.json", "mc_errors.csv"])
    assert sim.mean.shape == (101, 2) and sim.cov.shape == (101, 2, 2)
    assert sim.monte_carlo is not None and sim.monte_carlo.samples == 200
    # 1-D controls for a problem with one control.
    moments_only = statlin.simulate("linear_oscillator", t, u[:, 0], outputs=101)
    assert np.array_equal(moments_only.mean, sim.mean)
    assert moments_only.monte_carlo is None


def test_a_solution_whose_file_was_replaced_is_sampled_from_itself(tmp_path):
    small = dict(samples=50, steps=200, outputs=11)
    a = statlin.solve("linear_oscillator", nodes=12)
    b = statlin.solve(statlin.config("linear_oscillator", sigma_scale=3.0), nodes=12)
    a.save(tmp_path / "shared")
    b.save(tmp_path / "shared")  # a's file is now b's
    from_a = statlin.monte_carlo(a, **small)
    assert from_a.json["solution"] is None  # a temporary copy of a
    a.save(tmp_path / "a")
    expected = statlin.monte_carlo(tmp_path / "a", **small)
    assert np.array_equal(from_a.std, expected.std)
    assert not np.array_equal(statlin.monte_carlo(b, **small).std, expected.std)
