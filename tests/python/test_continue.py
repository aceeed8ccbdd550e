"""statlin.continue_path: the table of path.csv and the accepted steps'
solutions, the files of `statlin continue`, a temporary directory removed."""
import os
import tempfile

import numpy as np

import statlin
from conftest import same_files

ARGS = dict(method="direct", nodes=15, steps="linear", first_step=0.5, max_step=0.5)
FLAGS = ["--method", "direct", "--nodes", 15, "--steps", "linear", "--first-step", 0.5,
         "--max-step", 0.5]


def test_a_path_gives_its_table_and_solutions_as_the_cli_writes_them(tmp_path, cli):
    cli("continue", "linear_oscillator", "--param", "sigma_scale", "--from", 1, "--to", 2,
        "--set", "omega=1.5", *FLAGS, "--out", tmp_path / "cli")
    cfg = statlin.config("linear_oscillator", omega=1.5)
    path = statlin.continue_path(cfg, "sigma_scale", 1.0, 2.0, out=tmp_path / "py", **ARGS)
    assert path.completed and path.dir == str(tmp_path / "py")
    # One row per attempted step; the start and the accepted ones have solutions.
    assert len(path.solutions) == path.accepted + 1 == len(path.steps)
    assert len(path.table["step"]) == path.accepted + path.rejected + 1
    assert path.steps == [int(s) for s, a in zip(path.table["step"], path.table["accepted"]) if a]
    assert path.table["value"][0] == 1.0 and path.table["value"][-1] == 2.0
    names = ["path.csv"] + [f"step-{k}/{f}" for k in path.steps
                            for f in ("solution.json", "trajectory.csv")]
    same_files(tmp_path / "py", tmp_path / "cli", names)
    accepted = path.table["accepted"] == 1.0
    assert [s.config["sigma_scale"] for s in path.solutions] == list(path.table["value"][accepted])
    assert [s.cost["total"] for s in path.solutions] == list(path.table["cost"][accepted])


def test_without_out_the_directory_is_temporary(tmp_path, monkeypatch):
    # A temporary folder of this test's own: other tests running at the same
    # time create and remove theirs in the system's.
    private = tmp_path / "tmp"
    private.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    path = statlin.continue_path("linear_oscillator", "sigma_scale", 1.0, 1.5, **ARGS)
    assert path.dir is None and path.completed and len(path.solutions) == path.accepted + 1
    table, solutions = path
    assert table is path.table and solutions is path.solutions
    assert os.listdir(private) == []
    # Its solutions outlive the directory.
    path.solutions[-1].save(tmp_path / "last")
    assert statlin.load(tmp_path / "last").config["sigma_scale"] == 1.5
    # A config from TOML text goes to the path as a file.
    text_path = statlin.continue_path(statlin.config("linear_oscillator").toml, "sigma_scale",
                                      1.0, 1.5, **ARGS)
    assert np.array_equal(text_path.table["cost"], path.table["cost"], equal_nan=True)
