"""Ctrl-C (SIGINT) interrupts a long solve, Monte Carlo or continuation with
KeyboardInterrupt, leaves no file half-written and gives Python its handler
back; the GIL is released while the library computes."""
import glob
import json
import os
import signal
import threading
import time

import pytest

import statlin

P5 = "powered_descent_open_loop"


def interrupt_after(seconds):
    timer = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    return timer


def python_has_its_handler_back():
    """A SIGINT now reaches Python's own handler (KeyboardInterrupt in Python code)."""
    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)
    except KeyboardInterrupt:
        return True
    return False


def test_ctrl_c_interrupts_a_long_solve():
    # tol = 1e-300 is never reached: IPOPT would run its 3000 iterations.
    interrupt_after(1.0)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        statlin.solve(P5, nodes=100, tol=1e-300, max_iter=100000, max_wall=300)
    assert time.monotonic() - t0 < 10
    assert python_has_its_handler_back()
    # The next solve runs as usual.
    assert statlin.solve("linear_oscillator", nodes=10).converged


def test_ctrl_c_interrupts_the_newton_loop_of_the_indirect_method():
    # From a 20-node collocation the shooting of Problem 5 runs for minutes
    # (KINSOL, then NLopt, then KINSOL again).
    start = statlin.solve(P5, nodes=20)
    interrupt_after(1.0)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        statlin.solve(P5, method="indirect", init=start, max_wall=300)
    assert time.monotonic() - t0 < 10
    assert python_has_its_handler_back()


def test_ctrl_c_interrupts_a_monte_carlo_and_nothing_is_written(tmp_path):
    solution = statlin.solve("linear_oscillator", nodes=10)
    solution.save(tmp_path)
    before = sorted(os.listdir(tmp_path))
    interrupt_after(0.5)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        statlin.monte_carlo(solution, samples=10**6, threads=2)  # minutes
    assert time.monotonic() - t0 < 10
    assert sorted(os.listdir(tmp_path)) == before
    assert python_has_its_handler_back()


def test_ctrl_c_interrupts_a_continuation_and_leaves_its_files_whole(tmp_path):
    out = tmp_path / "path"
    interrupt_after(3.0)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        statlin.continue_path("linear_oscillator", "sigma_scale", 1.0, 1000.0, method="direct",
                              out=out, steps="linear", first_step=1e-4, max_step=1e-4,
                              max_steps=10**6, nodes=30)
    assert time.monotonic() - t0 < 15
    assert not glob.glob(str(out / "**" / "*.tmp.*"), recursive=True)
    assert json.loads((out / "continuation.json").read_text())["status"] == "interrupted"
    rows = (out / "path.csv").read_text().splitlines()
    assert len(rows) >= 3  # header, the start and at least one step
    steps = sorted(out.glob("step-*"))
    assert steps
    for step in steps:
        statlin.load(step)  # each complete and readable
        assert (step / "trajectory.csv").read_text().endswith("\n")
    assert python_has_its_handler_back()


def test_the_gil_is_released_during_a_solve():
    done = threading.Event()
    result = {}

    def run():
        result["solution"] = statlin.solve(P5, nodes=60)
        done.set()

    worker = threading.Thread(target=run)
    worker.start()
    count = 0
    while not done.is_set():
        count += 1
        time.sleep(0.001)
    worker.join()
    assert result["solution"].converged
    assert count > 100  # the main thread ran throughout the solve
