"""statlin.problems(), statlin.config(): the mapping, overrides with the
command line's semantics and messages, and bad input as ValueError."""
import math
import os

import numpy as np
import pytest

import statlin
from conftest import SOURCE_DIR


def test_the_version_is_the_projects():
    cmake = open(os.path.join(SOURCE_DIR, "CMakeLists.txt")).read()
    assert f"project(statlin VERSION {statlin.__version__} " in cmake


def test_problems_lists_the_built_in_problems():
    names = statlin.problems()
    assert "powered_descent_open_loop" in names and "linear_oscillator" in names
    assert names == sorted(names)
    info = statlin.problem_info("powered_descent_open_loop")
    assert "sigma_scale" in info["continuable"]
    assert 'problem = "powered_descent_open_loop"' in info["default_config"]


def test_a_config_is_a_read_only_mapping_of_its_effective_values():
    cfg = statlin.config("linear_oscillator")
    assert cfg.problem == "linear_oscillator"
    assert cfg["nodes"] == 50 and cfg["sigma"] == [0.1, 0.3]
    assert "omega" in cfg and "eps" not in cfg
    assert set(cfg.keys()) >= {"omega", "zeta", "nodes", "P0"}
    assert dict(cfg.items())["tf"] == 2.0
    assert "linear_oscillator" in repr(cfg) and "omega=1.0" in repr(cfg)
    assert "omega = 1" in cfg.toml
    with pytest.raises(TypeError):
        cfg["omega"] = 2.0
    with pytest.raises(KeyError):
        cfg["eps"]


def test_overrides_apply_in_order_and_return_new_configs():
    cfg = statlin.config("linear_oscillator", omega=2, sigma=np.array([0.2, 0.4]))
    assert cfg["omega"] == 2.0 and cfg["sigma"] == [0.2, 0.4]
    changed = cfg.set(omega=3.5, P0=[0.1, 0, 0, 0.1])
    assert changed["omega"] == 3.5 and cfg["omega"] == 2.0
    assert changed.overrides == ("omega=2", "sigma=[0.2,0.4]", "omega=3.5", "P0=[0.1,0,0,0.1]")
    # A string is the text of --set: TOML, else a bare string.
    assert statlin.config("linear_oscillator", "omega=4")["omega"] == 4.0
    assert statlin.config("linear_oscillator", ["omega=4", "omega=5"])["omega"] == 5.0
    assert statlin.config("linear_oscillator", {"zeta": 0.3})["zeta"] == 0.3
    p5 = statlin.config("powered_descent_open_loop", dispersion="diagonal", thrust_up_only=False)
    assert p5["dispersion"] == "diagonal" and p5["thrust_up_only"] is False
    assert statlin.config("powered_descent_saturated", gain_max=math.inf)["gain_max"] is None \
        or math.isinf(statlin.config("powered_descent_saturated", gain_max=math.inf)["gain_max"])
    # The same config from its TOML text, from a Config, from a file.
    assert dict(statlin.config(cfg.toml)) == dict(cfg)
    assert dict(statlin.config(cfg, zeta=0.2)) == dict(cfg.set(zeta=0.2))


def test_a_toml_file_is_a_config(tmp_path):
    f = tmp_path / "lo.toml"
    f.write_text('problem = "linear_oscillator"\nomega = 3.0\n')
    assert statlin.config(f)["omega"] == 3.0
    assert statlin.config(str(f), omega=4)["omega"] == 4.0


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"bogus": 1}, "--set bogus: unknown config key 'bogus'"),
        ({"omega": "fast"}, "omega"),
        ({"omega": None}, "omega"),
        ({"omega": math.nan}, "omega: NaN"),
        ({"sigma": [0.1]}, "sigma"),
        ({"sigma": [[0.1, 0.2]]}, "sigma"),
        ({"sigma": np.zeros((2, 2))}, "sigma"),
        ({"sigma": ["a", "b"]}, "sigma"),
        ({"omega": [1.0, 2.0]}, "omega"),
        ({"omega": object()}, "omega"),
    ],
)
def test_a_bad_override_is_a_value_error_naming_the_key(overrides, message):
    with pytest.raises(ValueError, match=message):
        statlin.config("linear_oscillator", **overrides)
    with pytest.raises(ValueError, match=message):
        statlin.config("linear_oscillator").set(**overrides)


def test_the_override_messages_are_the_cli_ones(cli):
    _, err = cli("solve", "linear_oscillator", "--set", "bogus=1", "--out", "/nonexistent/x",
                 expect=2)
    with pytest.raises(ValueError) as e:
        statlin.config("linear_oscillator", bogus=1)
    assert err.strip() == "statlin: " + str(e.value)
    _, err = cli("solve", "linear_oscillator", "--set", "omega=fast", "--out", "/nonexistent/x",
                 expect=2)
    with pytest.raises(ValueError) as e:
        statlin.config("linear_oscillator", omega="fast")
    assert err.strip() == "statlin: " + str(e.value)


@pytest.mark.parametrize("bad", [None, 3, 2.5, ["linear_oscillator"], b"linear_oscillator"])
def test_a_config_argument_of_the_wrong_type_is_a_value_error(bad):
    with pytest.raises(ValueError, match="config"):
        statlin.config(bad)


def test_an_unknown_problem_or_file_is_a_value_error():
    with pytest.raises(ValueError, match="no_such_problem"):
        statlin.config("no_such_problem")
    with pytest.raises(ValueError):
        statlin.config("/nonexistent/config.toml")
    with pytest.raises(ValueError):
        statlin.config('problem = "linear_oscillator"\nomega = [')
    with pytest.raises(ValueError):
        statlin.problem_info("no_such_problem")
