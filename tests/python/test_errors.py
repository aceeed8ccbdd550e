"""Every bad argument is a ValueError with the command line's message (never
a crash); non-convergence is ConvergenceError with the last iterate."""
import math

import numpy as np
import pytest

import statlin

LO = "linear_oscillator"


@pytest.fixture(scope="module")
def solution():
    return statlin.solve(LO, nodes=12)


def cli_message(cli, *args):
    _, err = cli(*args, expect=2)
    assert err.startswith("statlin: ")
    return err.strip()[len("statlin: "):]


def test_an_unknown_solve_option_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match="unknown solve option 'max_iterations'"):
        statlin.solve(LO, max_iterations=3)
    with pytest.raises(ValueError, match="unknown Monte Carlo option 'sample'"):
        statlin.monte_carlo("/nonexistent", samples=10, sample=3)
    with pytest.raises(ValueError, match="unknown continue option 'bogus'"):
        statlin.continue_path(LO, "sigma_scale", 1.0, 2.0, bogus=1)


@pytest.mark.parametrize(
    "kwargs, flags",
    [
        (dict(method="bogus"), ["--method", "bogus"]),
        (dict(max_iter=-1), ["--max-iter", "-1"]),
        (dict(tol=math.nan), ["--tol", "nan"]),
        (dict(tol=0.0), ["--tol", "0"]),
        (dict(max_wall=-1.0), ["--max-wall", "-1"]),
        (dict(threads=0), ["--threads", "0"]),
        (dict(scheme="simpson"), ["--scheme", "simpson"]),
        (dict(lbfgs_history=0), ["--lbfgs-history", "0"]),
        (dict(ipopt_options=["no_such_option=1"]), ["--ipopt-option", "no_such_option=1"]),
        (dict(mesh_tol=0.0), ["--mesh-tol", "0"]),
        (dict(mesh_tol=-1e-6), ["--mesh-tol", "-1e-6"]),
        (dict(mesh_tol=math.nan), ["--mesh-tol", "nan"]),
        (dict(mesh_tol=1e-6, max_nodes=5), ["--mesh-tol", "1e-6", "--max-nodes", "5"]),
        (dict(mesh_tol=1e-6, scheme="hermite-simpson"),
         ["--mesh-tol", "1e-6", "--scheme", "hermite-simpson"]),
        (dict(method="indirect", mesh_tol=1e-6), ["--method", "indirect", "--mesh-tol", "1e-6"]),
        (dict(strategy="best"), ["--strategy", "best"]),
        (dict(strategy="global", method="multiple-shooting"),
         ["--strategy", "global", "--method", "multiple-shooting"]),
        (dict(strategy="global", relaxed=True), ["--strategy", "global", "--relaxed"]),
        (dict(strategy="plain", mesh_tol=1e-6), ["--strategy", "plain", "--mesh-tol", "1e-6"]),
        (dict(coarse_nodes=2), ["--coarse-nodes", "2"]),
    ],
)
def test_a_bad_solve_value_has_the_cli_message(cli, kwargs, flags):
    expected = cli_message(cli, "solve", LO, "--nodes", 10, *flags, "--out", "/nonexistent/x")
    with pytest.raises(ValueError) as e:
        statlin.solve(LO, nodes=10, **kwargs)
    assert str(e.value) == expected


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(nodes="20"),
        dict(nodes=20.0),
        dict(nodes=None, max_iter="10"),
        dict(nodes=math.nan),
        dict(nodes=0),
        dict(nodes=2**40),
        dict(threads=None),
        dict(threads=True),
        dict(tol="small"),
        dict(tol=None),
        dict(tol=np.array([1e-8, 1e-9])),
        dict(lbfgs=1),
        dict(method=None),
        dict(scheme=3),
        dict(ipopt_options="tol=1"),
        dict(ipopt_options=[1, 2]),
        dict(init=3.5),
    ],
)
def test_a_solve_argument_of_the_wrong_type_is_a_value_error(kwargs):
    with pytest.raises(ValueError):
        statlin.solve(LO, **kwargs)


def test_a_bad_configured_strategy_has_the_cli_message(cli):
    expected = cli_message(cli, "solve", "powered_descent_saturated", "--set", "strategy=best",
                           "--out", "/nonexistent/x")
    assert expected == "strategy: 'best' is not plain, refine, global"
    with pytest.raises(ValueError) as e:
        statlin.solve(statlin.config("powered_descent_saturated", strategy="best"))
    assert str(e.value) == expected


def test_a_wrong_config_argument_to_solve_is_a_value_error():
    with pytest.raises(ValueError):
        statlin.solve(None)
    with pytest.raises(ValueError, match="nodes' must be an integer"):
        statlin.solve(statlin.config(LO, nodes=2.5))


def test_a_nonexistent_or_foreign_file_is_a_value_error(tmp_path, solution):
    with pytest.raises(ValueError, match="cannot read solution file"):
        statlin.load(tmp_path / "missing")
    with pytest.raises(ValueError, match="cannot read solution file"):
        statlin.solve(LO, init=tmp_path / "missing.json")
    with pytest.raises(ValueError, match="cannot read solution file"):
        statlin.monte_carlo(tmp_path / "missing", samples=10)
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a JSON solution file"):
        statlin.load(tmp_path / "bad.json")
    # A solution of another problem as a start.
    with pytest.raises(ValueError, match="a solution of 'linear_oscillator'"):
        statlin.solve("double_integrator", init=solution)
    with pytest.raises(ValueError):
        statlin.load(None)


def test_non_convergence_raises_with_the_last_iterate(tmp_path):
    with pytest.raises(statlin.ConvergenceError) as e:
        statlin.solve(LO, nodes=15, max_iter=1)
    assert isinstance(e.value, RuntimeError) and isinstance(e.value, statlin.SolverError)
    assert "did not converge (Maximum_Iterations_Exceeded)" in str(e.value)
    last = e.value.solution
    assert isinstance(last, statlin.Solution) and not last.converged
    assert last.summary["iterations"] == 1
    assert last.mean.shape == (15, 2) and np.all(np.isfinite(last.mean))
    # The last iterate writes its diagnostics as the CLI does.
    last.save(tmp_path / "last")
    assert statlin.load(tmp_path / "last").converged is False


def test_bad_monte_carlo_arguments_are_value_errors(cli, solution, tmp_path):
    path = solution.save(tmp_path / "s")
    for kwargs, flags in [
        (dict(samples=1), ["--samples", 1]),
        (dict(samples=0), ["--samples", 0]),
        (dict(samples=10, seed=-1), ["--samples", 10, "--seed", -1]),
        (dict(samples=10, threads=0), ["--samples", 10, "--threads", 0]),
        (dict(samples=10, steps=1000, outputs=7), ["--samples", 10, "--steps", 1000,
                                                   "--outputs", 7]),
        (dict(samples=10, paths=11), ["--samples", 10, "--paths", 11]),
    ]:
        expected = cli_message(cli, "mc", path, *flags, "--out", tmp_path / "never")
        with pytest.raises(ValueError) as e:
            statlin.monte_carlo(solution, **kwargs)
        assert str(e.value) == expected
    assert not (tmp_path / "never").exists()
    for bad in [dict(samples=None), dict(samples="100"), dict(samples=1e3),
                dict(samples=10, seed=1.5), dict(samples=10, threads=None)]:
        with pytest.raises(ValueError):
            statlin.monte_carlo(solution, **bad)
    with pytest.raises(ValueError):
        statlin.monte_carlo(42, samples=10)


@pytest.mark.parametrize(
    "t, u, message",
    [
        (np.linspace(0, 2, 5), np.zeros((5, 2)), "expected 1 controls at each of 5 times"),
        (np.linspace(0, 2, 5), np.zeros((4, 1)), "expected 1 controls at each of 5 times"),
        (np.linspace(0, 2, 5), np.zeros((5, 1, 1)), "3-D|2-D"),
        (np.linspace(1, 2, 5), np.zeros((5, 1)), "the first time must be 0"),
        (np.array([0.0, 1.0, 1.0]), np.zeros((3, 1)), "time grid is not increasing"),
        (np.array([0.0, math.nan, 1.0]), np.zeros((3, 1)), "time grid is not increasing"),
        (np.array([0.0, 1.0]), np.array([[0.0], [math.nan]]), "not finite"),
        (np.array([0.0]), np.zeros((1, 1)), "at least two rows"),
        (np.zeros((2, 2)), np.zeros((2, 1)), "1-D"),
        ("0,1,2", np.zeros((3, 1)), "t"),
        (None, np.zeros((3, 1)), "t"),
        ([0, 1, 2], [["a"], ["b"], ["c"]], "controls"),
        ([0, 1, 2], None, "controls"),
        ([0, 1, 2], [[1j], [1], [2]], "controls"),
    ],
)
def test_bad_simulate_samples_are_value_errors(t, u, message):
    with pytest.raises(ValueError, match=message):
        statlin.simulate(LO, t, u)


def test_bad_continuation_arguments_are_value_errors(tmp_path):
    with pytest.raises(ValueError, match="finite"):
        statlin.continue_path(LO, "sigma_scale", math.nan, 2.0)
    with pytest.raises(ValueError):
        statlin.continue_path(LO, "sigma_scale", "1", 2.0)
    with pytest.raises(ValueError):
        statlin.continue_path(LO, None, 1.0, 2.0)
    with pytest.raises(ValueError, match="--method must be indirect or direct"):
        statlin.continue_path(LO, "sigma_scale", 1.0, 2.0, method="bogus", out=tmp_path / "p")
    with pytest.raises(ValueError, match="omega"):
        statlin.continue_path(LO, "omega", 1.0, 2.0, out=tmp_path / "q")


def test_an_unwritable_directory_is_a_value_error(tmp_path, solution):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(ValueError, match="cannot"):
        solution.save(blocker / "sub")
    solution.save(tmp_path / "ok")
    with pytest.raises(ValueError, match="cannot"):
        statlin.load(tmp_path / "ok").save(blocker / "sub")
    with pytest.raises(ValueError):
        solution.save(None)
