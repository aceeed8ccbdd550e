"""Mesh refinement through the module: the passes are the solution's `mesh`,
the same as solution.json's from `statlin solve --mesh-tol`."""
import json

import statlin


def test_a_refined_solve_records_its_passes_as_the_cli_does(cli, tmp_path):
    sol = statlin.solve("double_integrator", nodes=5, mesh_tol=1e-7)
    assert sol.mesh["converged"] and sol.mesh["reason"] == ""
    passes = sol.mesh["passes"]
    assert passes[0]["nodes"] == 5 and len(passes) >= 2
    assert passes[-1]["max_interval_error"] <= 1e-7 < passes[0]["max_interval_error"]
    assert passes[-1]["nodes"] == len(sol.t)
    cli("solve", "double_integrator", "--nodes", 5, "--mesh-tol", 1e-7, "--out", tmp_path)
    with open(tmp_path / "solution.json") as f:
        written = json.load(f)["mesh"]
    key = ["nodes", "max_interval_error", "cost", "iterations"]
    assert [[p[k] for k in key] for p in written["passes"]] == [[p[k] for k in key] for p in passes]


def test_without_mesh_tol_there_is_no_mesh():
    assert statlin.solve("double_integrator", nodes=5).mesh is None
