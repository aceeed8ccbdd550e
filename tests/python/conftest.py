"""Shared helpers of the Python module's tests: the statlin program beside the
module (STATLIN_BINARY, set by ctest) and the comparison of output trees of
scripts/normalise_outputs.py (wall times and the trees' roots left out)."""
import importlib.util
import os
import subprocess
import sys

import pytest

SOURCE_DIR = os.environ.get(
    "STATLIN_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
BINARY = os.environ.get("STATLIN_BINARY", os.path.join(SOURCE_DIR, "build", "bin", "statlin"))

_spec = importlib.util.spec_from_file_location(
    "normalise_outputs", os.path.join(SOURCE_DIR, "scripts", "normalise_outputs.py"))
normalise_outputs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(normalise_outputs)


def run_cli(*args, expect=0):
    """Runs `statlin ARGS`; returns (stdout, stderr) after checking the exit code."""
    p = subprocess.run([BINARY, *map(str, args)], capture_output=True, text=True, timeout=300)
    assert p.returncode == expect, f"statlin {' '.join(map(str, args))}: {p.returncode}\n{p.stderr}"
    return p.stdout, p.stderr


def same_files(dir_a, dir_b, names):
    """Asserts that each file is the same in both trees, but for wall times and roots."""
    for name in names:
        a, b = os.path.join(dir_a, name), os.path.join(dir_b, name)
        assert os.path.exists(a), a
        assert os.path.exists(b), b
        na = normalise_outputs.normalise(a, os.path.abspath(dir_a))
        nb = normalise_outputs.normalise(b, os.path.abspath(dir_b))
        assert na == nb, f"{name} differs between {dir_a} and {dir_b}"


@pytest.fixture
def cli():
    assert os.path.exists(BINARY), f"the statlin program is not built: {BINARY}"
    return run_cli
