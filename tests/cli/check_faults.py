#!/usr/bin/python3
"""Faults from outside the statlin program (docs/reliability.md#faults).

  check_faults.py --bin STATLIN --work DIR CASE [--seed S]

CASE:
  signals        SIGINT and SIGTERM during solve (direct, indirect), mc,
                 simulate and continue: exit 128 + signal, one line saying so
                 (continue: the --resume command), no file written (continue:
                 only complete files), within a few seconds of the signal
  resume         a short continuation run whole, then killed (SIGTERM, then
                 SIGKILL) after a random step (seeded; printed), resumed, and
                 compared with the whole run: path.csv equal byte for byte
                 apart from the wall_s column
  write-error    a file size limit (RLIMIT_FSIZE; SIGXFSZ left at its default,
                 statlin ignores it) during solve, mc and continue: exit 3, one
                 line naming the file, the folder's earlier files unchanged
  max-wall       --max-wall honoured by solve (direct, multiple shooting,
                 indirect) and continue: the stop and its reason recorded, the
                 wall time under 2 x budget + 2 s (the measured overshoot is
                 printed; docs/reliability.md)
  nan            a right-hand side that turns NaN (double_integrator's
                 fault_nan_beyond): every method exits 1 naming the time and
                 the quantity

Each case prints what it measured and exits non-zero with FAIL: on the first
failed check.
"""
import argparse
import csv
import io
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import time

P5 = "powered_descent_open_loop"
P7 = "powered_descent_saturated"


def fail(message):
    sys.exit("FAIL: " + message)


def check(condition, message):
    if not condition:
        fail(message)


def fresh(path):
    shutil.rmtree(path, ignore_errors=True)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    return path


def run(args, expect=0, limit_bytes=None, timeout=600):
    def limit():
        if limit_bytes is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    r = subprocess.run(args, capture_output=True, text=True, preexec_fn=limit, timeout=timeout)
    if expect is not None and r.returncode != expect:
        fail(f"{' '.join(args)}: exit {r.returncode}, expected {expect}\n{r.stderr}")
    return r


def files_under(d):
    out = {}
    for root, _, names in os.walk(d):
        for n in names:
            p = os.path.join(root, n)
            with open(p, "rb") as f:
                out[os.path.relpath(p, d)] = f.read()
    return out


def no_temporaries(d):
    left = [p for p in files_under(d) if ".tmp." in p] if os.path.isdir(d) else []
    check(not left, f"temporary files left in {d}: {left}")


def one_line(stderr):
    lines = [l for l in stderr.splitlines() if l.strip()]
    check(len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{stderr}")
    return lines[0]


# ---- signals ---------------------------------------------------------------------------------

def interrupt(args, sig, after_s, ready=None):
    """Starts args, sends sig after after_s seconds (or once ready() is true),
    returns (process, stderr, seconds from the signal to the exit)."""
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while time.monotonic() - t0 < after_s or (ready is not None and not ready()):
        if p.poll() is not None:
            fail(f"{' '.join(args)} ended (exit {p.returncode}) before the signal:\n"
                 + p.stderr.read())
        time.sleep(0.02)
    p.send_signal(sig)
    t_sig = time.monotonic()
    _, err = p.communicate(timeout=120)
    return p, err, time.monotonic() - t_sig


# IPOPT options under which only a wall limit or a signal stops a solve: tol
# 1e-300 cannot be met, acceptable_iter=0 turns off IPOPT's "acceptable level"
# exit and tiny_step_tol=0 its "search direction too small" one (a machine 1.2x
# faster than this one reached the first within a 2 s budget, one 2x faster
# would reach the second; with both off Problem 5's 100-node collocation ran
# 1244 iterations in 20 s here).
NEVER = ["--tol", "1e-300", "--max-iter", "1000000", "--ipopt-option", "acceptable_iter=0",
         "--ipopt-option", "tiny_step_tol=0"]


def case_signals(a):
    work = a.work
    start = fresh(os.path.join(work, "p5-start"))
    run([a.bin, "solve", P5, "--nodes", "20", "--out", start])
    osc = fresh(os.path.join(work, "osc"))
    run([a.bin, "solve", "linear_oscillator", "--nodes", "10", "--out", osc])
    control = os.path.join(work, "di_control.csv")
    with open(control, "w") as f:
        f.write("t,u_a\n0,6\n1,-6\n")
    long_runs = {
        # tol = 1e-300 is never reached and IPOPT's other exits are off (NEVER):
        # IPOPT iterates until stopped.
        "solve direct": ["solve", P5, "--nodes", "100"] + NEVER,
        # From a 20-node collocation the shooting of Problem 5 runs for minutes.
        "solve indirect": ["solve", P5, "--method", "indirect", "--init",
                           os.path.join(start, "solution.json")],
        "solve multiple-shooting": ["solve", P5, "--method", "multiple-shooting", "--init",
                                    os.path.join(start, "solution.json")] + NEVER,
        "mc": ["mc", os.path.join(osc, "solution.json"), "--samples", "50000000"],
        "simulate": ["simulate", "double_integrator", "--control", control, "--samples",
                     "50000000"],
    }
    worst = 0.0
    # Each command under one signal, the two alternating (--all: both for each).
    kinds = (signal.SIGINT, signal.SIGTERM)
    for i, (name, args) in enumerate(long_runs.items()):
        for sig in (kinds if a.all else (kinds[i % 2],)):
            out = fresh(os.path.join(work, "sig-" + name.replace(" ", "-")))
            p, err, latency = interrupt([a.bin] + args + ["--out", out], sig, 1.0)
            worst = max(worst, latency)
            print(f"{name:24s} {signal.Signals(sig).name:8s} exit {p.returncode} "
                  f"{latency:.2f} s after the signal")
            check(p.returncode == 128 + sig, f"{name}: exit {p.returncode} after {sig}")
            line = one_line(err)
            check(f"interrupted by {signal.Signals(sig).name}" in line and "nothing was written"
                  in line, f"{name}: {line}")
            check(not os.path.exists(out) or not files_under(out),
                  f"{name}: files written: {list(files_under(out))}")
            check(latency < 10, f"{name}: {latency:.1f} s from the signal to the exit")
    # continue: stopped inside a step; the accepted steps stay, complete, and
    # the line says how to resume.
    for sig in (signal.SIGINT, signal.SIGTERM):
        out = fresh(os.path.join(work, "sig-continue"))
        args = [a.bin, "continue", P7, "--param", "eps", "--from", "0.5", "--to", "0.005",
                "--method", "direct", "--nodes", "30", "--out", out]
        path_csv = os.path.join(out, "path.csv")
        p, err, latency = interrupt(args, sig, 0.5, ready=lambda: rows(path_csv) >= 2)
        worst = max(worst, latency)
        print(f"{'continue':24s} {signal.Signals(sig).name:8s} exit {p.returncode} "
              f"{latency:.2f} s after the signal")
        check(p.returncode == 128 + sig, f"continue: exit {p.returncode}")
        line = one_line(err)
        check(f"resume with: statlin continue --resume {out}" in line, f"continue: {line}")
        check(latency < 10, f"continue: {latency:.1f} s from the signal to the exit")
        no_temporaries(out)
        status = json.load(open(os.path.join(out, "continuation.json")))["status"]
        check(status == "interrupted", f"continuation.json status {status}")
    print(f"worst latency {worst:.2f} s")


# ---- resume ----------------------------------------------------------------------------------

def rows(path):
    try:
        with open(path) as f:
            return max(0, sum(1 for l in f if l.strip()) - 1)
    except FileNotFoundError:
        return 0


def without_wall(path):
    """path.csv without its wall_s column, as text."""
    with open(path, newline="") as f:
        table = list(csv.reader(f))
    k = table[0].index("wall_s")
    out = io.StringIO()
    for r in table:
        out.write(",".join(r[:k] + r[k + 1:]) + "\n")
    return out.getvalue()


def resume_case(a, name, args, seed):
    work = a.work
    whole = fresh(os.path.join(work, name + "-whole"))
    t0 = time.monotonic()
    run([a.bin] + args + ["--out", whole])
    whole_s = time.monotonic() - t0
    n = rows(os.path.join(whole, "path.csv"))
    reference = without_wall(os.path.join(whole, "path.csv"))
    print(f"{name}: {n} rows uninterrupted in {whole_s:.1f} s")
    check(n >= 4, f"{name}: the path is too short to kill inside it ({n} rows)")
    rng = random.Random(seed)
    for sig in (signal.SIGTERM, signal.SIGKILL):
        k = rng.randint(1, n - 2)  # killed after row k is on disk, in a later step
        out = fresh(os.path.join(work, f"{name}-{signal.Signals(sig).name}"))
        path_csv = os.path.join(out, "path.csv")
        p, err, _ = interrupt([a.bin] + args + ["--out", out], sig, 0.0,
                              ready=lambda: rows(path_csv) >= k)
        at = rows(path_csv)
        print(f"{name}: {signal.Signals(sig).name} after row {k} (seed {seed}): path.csv had "
              f"{at} rows, exit {p.returncode}")
        check(p.returncode == (128 + sig if sig != signal.SIGKILL else -sig),
              f"{name}: exit {p.returncode}\n{err}")
        r = run([a.bin, "continue", "--resume", out])
        got = without_wall(path_csv)
        if got != reference:
            for i, (x, y) in enumerate(zip(got.splitlines(), reference.splitlines())):
                if x != y:
                    fail(f"{name}: resumed path.csv differs from the whole run at line {i}:\n"
                         f"  resumed {x}\n  whole   {y}")
            fail(f"{name}: resumed path.csv has {rows(path_csv)} rows, the whole run {n}")
        print(f"{name}: resumed after {signal.Signals(sig).name}: path.csv identical "
              f"(apart from wall_s)")
        no_temporaries(out)


def case_resume(a):
    seed = a.seed if a.seed is not None else int(time.time()) % 1000
    print(f"seed {seed} (--seed {seed} repeats the choice of steps)")
    resume_case(a, "p7-direct",
                ["continue", P7, "--param", "eps", "--from", "0.5", "--to", "0.005", "--method",
                 "direct", "--nodes", "15", "--first-step", "0.3"], seed)
    resume_case(a, "di-indirect",
                ["continue", "double_integrator", "--param", "time_weight", "--from", "1",
                 "--to", "100", "--set", "tf_free=true", "--first-step", "0.3", "--max-step",
                 "0.6"], seed)


# ---- write errors ----------------------------------------------------------------------------

def case_write_error(a):
    work = a.work
    # An earlier run's files in the folder, then the same command under a file
    # size limit smaller than its first file.
    out = fresh(os.path.join(work, "we-solve"))
    run([a.bin, "solve", "linear_oscillator", "--nodes", "10", "--out", out])
    before = files_under(out)
    r = run([a.bin, "solve", "linear_oscillator", "--nodes", "12", "--out", out], expect=3,
            limit_bytes=2048)
    line = one_line(r.stderr)
    print("solve:", line)
    check(os.path.join(out, "solution.json") in line and "File too large" in line, line)
    check(files_under(out) == before, "solve: the earlier files changed")

    mc_out = os.path.join(out, "mc")
    run([a.bin, "mc", os.path.join(out, "solution.json"), "--samples", "200", "--out", mc_out])
    before = files_under(out)
    r = run([a.bin, "mc", os.path.join(out, "solution.json"), "--samples", "300", "--out", mc_out],
            expect=3, limit_bytes=1024)
    line = one_line(r.stderr)
    print("mc:", line)
    check(mc_out in line and "File too large" in line, line)
    check(files_under(out) == before, "mc: the earlier files changed")

    path = fresh(os.path.join(work, "we-continue"))
    run([a.bin, "continue", "double_integrator", "--param", "time_weight", "--from", "1", "--to",
         "100", "--set", "tf_free=true", "--max-steps", "2", "--out", path], expect=1)
    before = files_under(path)
    # A limit just above path.csv: the next step's first file (larger) fails,
    # and every file already there stays as it was (path.csv is rewritten
    # after the step's files, so it never names the failed step).
    size = len(before["path.csv"]) + 1
    r = run([a.bin, "continue", "--resume", path], expect=3, limit_bytes=size)
    line = one_line(r.stderr)
    print("continue:", line)
    check(path in line and "File too large" in line, line)
    after = files_under(path)
    for name, data in before.items():
        if after.get(name) != data and name != "continuation.json":
            fail(f"continue: {name} changed")
    no_temporaries(path)
    # The path resumes from there once the limit is gone.
    run([a.bin, "continue", "--resume", path])


# ---- max-wall --------------------------------------------------------------------------------

def timed(args, expect):
    t0 = time.monotonic()
    r = run(args, expect=expect)
    return r, time.monotonic() - t0


def case_max_wall(a):
    work = a.work
    start = fresh(os.path.join(work, "mw-start"))
    run([a.bin, "solve", P5, "--nodes", "20", "--out", start])
    budget = 2.0
    cases = {
        "direct": ["solve", P5, "--nodes", "100"] + NEVER,
        "multiple-shooting": ["solve", P5, "--method", "multiple-shooting", "--init",
                              os.path.join(start, "solution.json")] + NEVER,
        "indirect": ["solve", P5, "--method", "indirect", "--init",
                     os.path.join(start, "solution.json")],
    }
    for name, args in cases.items():
        out = fresh(os.path.join(work, "mw-" + name))
        _, wall = timed([a.bin] + args + ["--max-wall", str(budget), "--out", out], expect=1)
        solution = json.load(open(os.path.join(out, "solution.json")))
        summary = solution["summary"]
        print(f"solve {name:18s} --max-wall {budget:g}: {wall:.2f} s "
              f"({100 * (wall / budget - 1):+.0f}%), {summary['termination']}, solver "
              f"{summary['wall_s']:.2f} s")
        check(not solution["converged"], f"{name}: converged under the limit?")
        check("Wall" in summary["termination"] or "wall" in summary["termination"],
              f"{name}: termination {summary['termination']}")
        check(wall < 2 * budget + 2, f"{name}: {wall:.1f} s for a {budget:g} s budget")
    # The start from a solution at eps = 0.5 (a few warm iterations, within
    # the budget), then steps of at most 0.05 in log(eps) over a factor 1000:
    # 140 steps or more.
    p7 = fresh(os.path.join(work, "mw-p7"))
    run([a.bin, "solve", P7, "--nodes", "30", "--set", "eps=0.5", "--out", p7])
    out = fresh(os.path.join(work, "mw-continue"))
    budget = 2 * budget
    r, wall = timed([a.bin, "continue", P7, "--param", "eps", "--from", "0.5", "--to", "0.0005",
                     "--method", "direct", "--nodes", "30", "--init",
                     os.path.join(p7, "solution.json"), "--max-step", "0.05", "--max-wall",
                     str(budget), "--out", out], expect=1)
    reason = json.load(open(os.path.join(out, "continuation.json")))["reason"]
    print(f"continue direct          --max-wall {budget:g}: {wall:.2f} s "
          f"({100 * (wall / budget - 1):+.0f}%), {reason}")
    check("wall-time limit" in reason, f"continue: {reason}")
    check(wall < 2 * budget + 2, f"continue: {wall:.1f} s for a {budget:g} s budget")


# ---- NaN in the right-hand side --------------------------------------------------------------

def case_nan(a):
    work = a.work
    control = os.path.join(work, "nan_control.csv")
    with open(control, "w") as f:
        f.write("t,u_a\n0,6\n1,-6\n")
    fault = ["--set", "fault_nan_beyond=0.5"]
    good = fresh(os.path.join(work, "nan-good"))
    run([a.bin, "solve", "double_integrator", "--out", good])
    runs = {
        "simulate": ["simulate", "double_integrator", "--control", control] + fault,
        "solve direct": ["solve", "double_integrator"] + fault,
        # Each failed interval integration runs CVODES to its step limit
        # against the NaN: seconds per IPOPT iteration, so a small grid and
        # --max-wall (the message is the same).
        "solve multiple-shooting": ["solve", "double_integrator", "--method",
                                    "multiple-shooting", "--nodes", "6", "--max-wall", "2",
                                    "--init", os.path.join(good, "solution.json")] + fault,
        # Without --init, from the held collocation, which meets the NaN first.
        "solve multiple-shooting cold": ["solve", "double_integrator", "--method",
                                         "multiple-shooting", "--nodes", "6"] + fault,
        "solve indirect": ["solve", "double_integrator", "--method", "indirect"] + fault,
    }
    # The same solution flown with the fault switched on in its config.
    solution = json.load(open(os.path.join(good, "solution.json")))
    solution["config_toml"] = solution["config_toml"].replace("fault_nan_beyond = 0.0",
                                                              "fault_nan_beyond = 0.5")
    check("fault_nan_beyond = 0.5" in solution["config_toml"], "no fault key in the config")
    faulty = os.path.join(work, "nan-solution.json")
    json.dump(solution, open(faulty, "w"))
    runs["mc"] = ["mc", faulty, "--samples", "100"]
    if a.all:
        # The shooting itself from a good start (12 s: the flow crawls
        # against the NaN until the wall-time limit, which it overshoots).
        runs["solve indirect --init"] = ["solve", "double_integrator", "--method", "indirect",
                                         "--init", os.path.join(good, "solution.json"),
                                         "--max-wall", "2"] + fault
    for name, args in runs.items():
        out = fresh(os.path.join(work, "nan-" + name.replace(" ", "-")))
        r = run([a.bin] + args + ["--out", out], expect=1)
        line = one_line(r.stderr)
        print(f"{name:24s} {line}")
        # The quantity: v's derivative (m_v, the mean of v, in the SL
        # moments; v itself in the Monte Carlo), and the time.
        check("not finite" in line and " t = " in line, f"{name}: {line}")
        check("derivative of m_v" in line or "state v is not finite" in line
              or "H is not finite" in line, f"{name}: {line}")


def main():
    sys.stdout.reconfigure(line_buffering=True)
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--all", action="store_true",
                    help="signals: both signals for every command; nan: also the shooting from "
                    "a good start (12 s)")
    ap.add_argument("case", choices=["signals", "resume", "write-error", "max-wall", "nan"])
    a = ap.parse_args()
    a.work = os.path.abspath(os.path.join(a.work, a.case))
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    {"signals": case_signals, "resume": case_resume, "write-error": case_write_error,
     "max-wall": case_max_wall, "nan": case_nan}[a.case](a)
    shutil.rmtree(a.work, ignore_errors=True)
    print("OK")


if __name__ == "__main__":
    main()
