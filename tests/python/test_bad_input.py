"""Bad input found by probing every function with wrong arguments (the
py-hardening review): each is a ValueError with the command line's message,
never a crash, a stray exception type or a file left half-written."""
import json
import math
import os
import shutil

import numpy as np
import pytest

import statlin

LO = "linear_oscillator"
T = np.linspace(0.0, 2.0, 5)
U = np.zeros((5, 1))


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A solved and saved linear oscillator: (its directory, solution.json as a dict)."""
    d = tmp_path_factory.mktemp("lo") / "lo"
    statlin.solve(LO, nodes=12).save(d)
    return d, json.loads((d / "solution.json").read_text())


def cli_message(cli, *args):
    _, err = cli(*args, expect=2)
    assert err.startswith("statlin: "), err
    return err.strip()[len("statlin: "):]


def test_an_ipopt_option_ipopt_cannot_run_with_is_a_value_error_not_an_abort(cli, tmp_path):
    # linear_solver=ma27 is a registered option but HSL is not installed: IPOPT
    # returned Invalid_Option without an iterate and the collocation read
    # multipliers that did not exist (an Eigen assertion, SIGABRT).
    expected = cli_message(cli, "solve", LO, "--nodes", 10, "--ipopt-option",
                           "linear_solver=ma27", "--out", tmp_path / "cli")
    assert expected == "IPOPT cannot run with the option(s) linear_solver=ma27 (Invalid_Option)"
    with pytest.raises(ValueError) as e:
        statlin.solve(LO, nodes=10, ipopt_options={"linear_solver": "ma27"})
    assert str(e.value) == expected
    assert not (tmp_path / "cli").exists()


@pytest.mark.parametrize("call, argument", [
    (lambda d: statlin.load(str(d) + "\0junk"), "path"),
    (lambda d: statlin.solve(LO, nodes=10, init=str(d) + "\0"), "path"),
    (lambda d: statlin.problem_info(LO + "\0x"), "name"),
    (lambda d: statlin.solve(LO, nodes=10, method="direct\0"), "method"),
    (lambda d: statlin.config(LO, dispersion="full\0"), "dispersion"),
    (lambda d: statlin.config(LO, "omega=2\0"), "override"),
])
def test_a_nul_character_is_refused_naming_the_argument(saved, call, argument):
    # The library takes C++ strings: a NUL cut the path (and the message) short.
    with pytest.raises(ValueError, match=f"^{argument} must not contain a NUL character"):
        call(saved[0])


def test_saving_to_a_path_with_a_nul_writes_nothing(saved, tmp_path):
    loaded, fresh = statlin.load(saved[0]), statlin.solve(LO, nodes=12)
    for solution in (loaded, fresh):
        with pytest.raises(ValueError, match="^dir must not contain a NUL character"):
            solution.save(str(tmp_path / "x") + "\0y")
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("key, value", [
    ("converged", "yes"), ("method", None), ("scheme", 3), ("cost", None),
    ("cost", {"total": "x"}), ("summary", 3),
])
def test_a_malformed_optional_key_is_a_value_error_naming_file_and_key(saved, tmp_path, key, value):
    # The library's reader does not need these keys; the package read them
    # unchecked ("converged": "yes" loaded as True, "cost": null an AttributeError).
    j = dict(saved[1])
    j[key] = value
    (tmp_path / "solution.json").write_text(json.dumps(j))
    file = str(tmp_path / "solution.json")
    with pytest.raises(ValueError) as e:
        statlin.load(tmp_path)
    assert str(e.value) == f"{file}: missing or malformed solution key '{key}'"


def test_what_the_library_reads_the_package_loads(saved, tmp_path, cli):
    d = tmp_path / "s"
    d.mkdir()
    # Bytes after the JSON value (here not UTF-8): the library reads the first
    # value, and so does load (it raised UnicodeDecodeError).
    (d / "solution.json").write_bytes((saved[0] / "solution.json").read_bytes() + b"\n\xff\xfe")
    (d / "trajectory.csv").mkdir()  # not a file: load raised IsADirectoryError
    cli("mc", d / "solution.json", "--samples", 4, "--steps", 100, "--outputs", 11,
        "--out", tmp_path / "mc")
    s = statlin.load(d)
    assert s.converged and s.mean.shape == (12, 2)
    # save writes the file it was read from, byte for byte.
    s.save(tmp_path / "again")
    assert (tmp_path / "again" / "solution.json").read_bytes() == \
        (d / "solution.json").read_bytes()
    assert not (tmp_path / "again" / "trajectory.csv").exists()


def test_a_foreign_solution_has_the_libraries_message(saved, tmp_path, cli):
    j = dict(saved[1])
    j["config_toml"] = 'problem = "double_integrator"\n'
    (tmp_path / "solution.json").write_text(json.dumps(j))
    expected = cli_message(cli, "mc", tmp_path / "solution.json", "--samples", 10,
                           "--out", tmp_path / "mc")
    with pytest.raises(ValueError) as e:
        statlin.load(tmp_path / "solution.json")
    assert str(e.value) == expected


def test_a_loaded_solution_saves_with_the_writers_messages_and_leaves_no_temporary(saved, tmp_path):
    # A loaded solution was written by Python (its own messages, and a
    # solution.json.tmp.<pid> left when the rename failed); now by the library.
    loaded, fresh = statlin.load(saved[0]), statlin.solve(LO, nodes=12)
    (tmp_path / "afile").write_text("x")
    # A folder that cannot be made is bad input (ValueError); a file that
    # cannot be written in it (a directory in its place) an OSError.
    for target, error in [("afile", ValueError), ("afile/sub", ValueError), ("sj", OSError),
                          ("tj", OSError)]:
        (tmp_path / "sj" / "solution.json").mkdir(parents=True, exist_ok=True)
        (tmp_path / "tj" / "trajectory.csv").mkdir(parents=True, exist_ok=True)
        messages = []
        for solution in (fresh, loaded):
            with pytest.raises(error) as e:
                solution.save(tmp_path / target)
            messages.append(str(e.value))
        assert messages[0] == messages[1], target
        left = [f for _, _, fs in os.walk(tmp_path) for f in fs if ".tmp." in f]
        assert left == [], (target, left)
        shutil.rmtree(tmp_path / "sj")
        shutil.rmtree(tmp_path / "tj")


def test_a_simulations_monte_carlo_says_how_to_save_it(tmp_path):
    sim = statlin.simulate(LO, T, U, samples=4, steps=100, outputs=11)
    with pytest.raises(ValueError, match=r"Simulation\.save"):
        sim.monte_carlo.save(tmp_path / "m")  # was AttributeError: 'NoneType' ... 'write'
    assert not (tmp_path / "m").exists()
    sim.save(tmp_path / "s")
    assert (tmp_path / "s" / "mc.json").exists()


@pytest.mark.parametrize("t, u, name", [
    (T.astype(complex) + 1j, U, "t"),  # numpy dropped the imaginary part with a warning
    (T.astype(complex), U, "t"),
    (np.array([False, True]), np.zeros((2, 1)), "t"),
    ([0, "1"], np.zeros((2, 1)), "t"),  # numpy read the string '1' as 1.0
    (T, U.astype(complex), "controls"),
    (T, U.astype(bool), "controls"),
    (T, np.array([[0.0], [1.0], [2.0], [3.0], ["4"]], dtype=object), "controls"),
])
def test_simulate_takes_real_numbers_only(t, u, name):
    with pytest.raises(ValueError, match=f"^{name}: expected an array of numbers"):
        statlin.simulate(LO, t, u, steps=100, outputs=11)


def test_simulate_takes_integer_object_and_strided_arrays():
    ref = statlin.simulate(LO, [0.0, 1.0, 2.0], np.full((3, 1), 0.5), steps=100, outputs=11)
    for t, u in [(np.array([0, 1, 2]), np.full((3, 1), 0.5, dtype=object)),
                 (np.linspace(0, 2, 5)[::2], np.full((6, 2), 0.5)[::2, :1]),
                 ([0, 1, 2], [0.5, 0.5, 0.5])]:
        sim = statlin.simulate(LO, t, u, steps=100, outputs=11)
        assert np.array_equal(sim.mean, ref.mean)


@pytest.mark.parametrize("kwargs, flags", [
    (dict(start=math.nan), ["--from", "nan", "--to", "1.2"]),
    (dict(stop=math.inf), ["--from", "1", "--to", "inf"]),
    (dict(first_step=math.nan), ["--first-step", "nan"]),
    (dict(min_step=math.nan), ["--min-step", "nan"]),
    (dict(max_step=-1.0), ["--max-step", "-1"]),
    (dict(max_wall=math.nan), ["--max-wall", "nan"]),
    (dict(max_wall=0.0), ["--max-wall", "0"]),
])
def test_a_bad_continuation_number_has_the_cli_message(cli, tmp_path, kwargs, flags):
    # NaN steps and wall times were taken as "automatic" and "no limit".
    ends = {"start": kwargs.pop("start", 1.0), "stop": kwargs.pop("stop", 1.2)}
    if "--from" not in flags:
        flags = ["--from", "1", "--to", "1.2"] + flags
    expected = cli_message(cli, "continue", LO, "--param", "sigma_scale", "--method", "direct",
                           *flags, "--out", tmp_path / "cli")
    with pytest.raises(ValueError) as e:
        statlin.continue_path(LO, "sigma_scale", method="direct", out=tmp_path / "p", **ends,
                              **kwargs)
    assert str(e.value) == expected
    assert not (tmp_path / "p").exists() and not (tmp_path / "cli").exists()


def test_an_empty_out_is_refused_as_on_the_command_line(cli, tmp_path, monkeypatch):
    # out="" ran the path in the working directory.
    monkeypatch.chdir(tmp_path)
    expected = cli_message(cli, "continue", LO, "--param", "sigma_scale", "--from", 1, "--to",
                           1.2, "--out", "")
    cfg = statlin.config(statlin.config(LO).toml)  # TOML text: config.toml would be written
    for config in (LO, cfg):
        with pytest.raises(ValueError) as e:
            statlin.continue_path(config, "sigma_scale", 1.0, 1.2, method="direct", out="")
        assert str(e.value) == expected
    assert os.listdir(tmp_path) == []


def test_a_refused_path_from_toml_text_leaves_nothing_behind(tmp_path):
    # The config.toml written for the path stayed (and its new directory).
    cfg = statlin.config(statlin.config(LO).toml)
    with pytest.raises(ValueError, match="--method must be indirect or direct"):
        statlin.continue_path(cfg, "sigma_scale", 1.0, 1.2, method="bogus", out=tmp_path / "new")
    assert not (tmp_path / "new").exists()
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="--max-steps must be at least 1"):
        statlin.continue_path(cfg, "sigma_scale", 1.0, 1.2, method="direct", max_steps=0,
                              out=tmp_path / "old")
    assert os.listdir(tmp_path / "old") == ["notes.txt"]
    # A path that ran keeps its config.toml (continuation.json names it).
    path = statlin.continue_path(cfg, "sigma_scale", 1.0, 1.05, method="direct", nodes=10,
                                 max_steps=1, out=tmp_path / "ran")
    assert path.accepted >= 1 and (tmp_path / "ran" / "config.toml").exists()


def test_a_config_is_read_only_attributes_included():
    # `cfg.problem = "x"` was accepted and silently ignored by solve().
    cfg = statlin.config(LO)
    with pytest.raises(AttributeError, match=r"read-only: cannot set 'omega' \(set\(omega=\.\.\.\)"):
        cfg.omega = 2.0
    for name in ("problem", "toml", "continuable", "_spec", "anything"):
        with pytest.raises(AttributeError, match=f"read-only: cannot set '{name}'"):
            setattr(cfg, name, "x")
    with pytest.raises(AttributeError, match="read-only"):
        del cfg.problem
    assert cfg.problem == LO and cfg.set(omega=2.0)["omega"] == 2.0 and cfg["omega"] == 1.0
