"""statlin.sweep: the table of `statlin sweep`, its files, ValueError on bad input."""
import os
import tempfile

import numpy as np
import pytest

import statlin
from conftest import same_files


def test_a_sweep_gives_the_table_and_files_of_the_cli(tmp_path, cli):
    cli("sweep", "double_integrator", "--grid", "tf=1,2", "--grid", "time_weight=0,0.5",
        "--nodes", 20, "--out", tmp_path / "cli")
    t = statlin.sweep("double_integrator", {"tf": [1, 2], "time_weight": [0, 0.5]}, nodes=20,
                      out=tmp_path / "py")
    assert list(t["point"]) == [0, 1, 2, 3]
    assert list(t["grid.tf"]) == [1.0, 1.0, 2.0, 2.0]  # the last key varies fastest
    assert list(t["grid.time_weight"]) == [0.0, 0.5, 0.0, 0.5]
    assert t["status"] == ["converged"] * 4
    assert np.all(t["converged"] == 1.0)
    # Each point solved alone gives the row's numbers.
    for k in range(4):
        sol = statlin.solve(statlin.config("double_integrator", tf=t["grid.tf"][k],
                                           time_weight=t["grid.time_weight"][k]), nodes=20)
        assert t["cost"][k] == sol.cost["total"]
        assert t["tf"][k] == sol.tf
        for i, name in enumerate(sol.state_names):
            assert t["std_" + name][k] == pytest.approx(sol.std[-1][i], abs=1e-12)
    names = [f"point-{k}/{f}" for k in range(4) for f in ("solution.json", "trajectory.csv")]
    same_files(tmp_path / "py", tmp_path / "cli", names)


def test_a_failing_point_is_a_row_and_resume_keeps_the_table(tmp_path):
    out = tmp_path / "s"
    t = statlin.sweep("double_integrator", {"nodes": [20, 2]}, out=out)
    assert t["status"][0] == "converged" and t["status"][1] == "refused"
    assert t["reason"][1] and np.isnan(t["cost"][1])
    again = statlin.sweep(resume=out)
    for key in t:
        if key != "wall_s":
            assert np.array_equal(np.asarray(again[key]), np.asarray(t[key]), equal_nan=True) \
                if key not in ("status", "reason") else again[key] == t[key]
    assert list(again["wall_s"]) == list(t["wall_s"])  # both read from the points' records


def test_without_out_the_directory_is_temporary(tmp_path, monkeypatch):
    private = tmp_path / "tmp"
    private.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    t = statlin.sweep("double_integrator", {"tf": [1]}, nodes=15)
    assert t["status"] == ["converged"]
    assert os.listdir(private) == []


@pytest.mark.parametrize("grid, kwargs, message", [
    ({}, {}, "grid"),
    ({"no_such_key": [1, 2]}, {}, "no_such_key"),
    ({"tf": []}, {}, "tf"),
    ({"tf": [1, "abc"]}, {}, "tf"),
    ({"time_weight": [0, 1]}, {"along": ("tf", 1, 2)}, "not continuable"),
    ({"tf": [1, 2]}, {"along": ("time_weight", 0)}, "along"),
    ({"tf": [1, 2]}, {"method": "nope"}, "--method"),
    ({"tf": [1, 2]}, {"no_such_option": 1}, "no_such_option"),
])
def test_bad_input_is_a_value_error_and_writes_nothing(tmp_path, grid, kwargs, message):
    out = tmp_path / "s"
    with pytest.raises(ValueError, match=message):
        statlin.sweep("double_integrator", grid, out=out, **kwargs)
    assert not out.exists()
