"""Solve strategies through the module: `strategy=` is `--strategy`, and the
stages are the solution's `strategy`, the same as solution.json's from
`statlin solve`."""
import json

import statlin

KEY = ["name", "nodes", "converged", "cost", "iterations"]


def test_the_global_strategy_records_its_stages_as_the_cli_does(cli, tmp_path):
    sol = statlin.solve("double_integrator", nodes=11, strategy="global", coarse_nodes=5)
    st = sol.strategy
    assert st["strategy"] == "global"
    assert [s["name"] for s in st["stages"][:2]] == ["coarse", "fine"]
    assert [s["nodes"] for s in st["stages"][:2]] == [5, 11]
    kept = [s for s in st["stages"] if s["name"] == st["kept"]]
    assert len(kept) == 1 and kept[0]["cost"] == sol.cost["total"]
    cli("solve", "double_integrator", "--nodes", 11, "--strategy", "global", "--coarse-nodes", 5,
        "--out", tmp_path)
    with open(tmp_path / "solution.json") as f:
        written = json.load(f)["strategy"]
    assert written["kept"] == st["kept"]
    assert [[s[k] for k in KEY] for s in written["stages"]] == [[s[k] for k in KEY]
                                                                 for s in st["stages"]]


def test_a_plain_solve_is_one_stage_and_a_loaded_solution_keeps_it(tmp_path):
    sol = statlin.solve("double_integrator", nodes=11)
    assert sol.strategy["strategy"] == "plain" and len(sol.strategy["stages"]) == 1
    sol.save(tmp_path)
    assert statlin.load(tmp_path).strategy["kept"] == "plain"


def test_the_shooting_methods_have_no_strategy():
    sol = statlin.solve("double_integrator", method="multiple-shooting", nodes=6)
    assert sol.strategy is None
