#!/usr/bin/env python3
"""The Monte Carlo under mpirun against one process, byte for byte.

    check_mpi.py --bin STATLIN --mpiexec MPIEXEC --work DIR CASE

CASE `solve` writes the solutions the other cases sample into DIR (Problem 5,
powered_descent_open_loop, and Problem 7's feedback law,
powered_descent_saturated, on coarse grids). The others:

  mc-open-loop, mc-feedback  `mc` on 2 processes (1 and 2 threads each, with
                             --paths) writes the files of one process
  simulate                   `simulate --samples` likewise
  bad-input                  bad input: every process exits 2, one line, nothing written
  write-error                a failed write on rank 0: every process exits with its status
  other-commands             a command other than mc and simulate is refused on 2 processes

"Byte for byte" after removing the lines of mc.json that legitimately differ
between the runs: wall_s, threads and ranks.
"""
import argparse
import csv
import os
import shutil
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from mpi_run import mpi_env, run  # noqa: E402

SAMPLES = ["--samples", "600", "--seed", "11", "--steps", "2000", "--outputs", "101"]
VOLATILE = ('"wall_s":', '"threads":', '"ranks":')


def stripped(path):
    with open(path, "rb") as f:
        lines = f.read().split(b"\n")
    if path.endswith(".json"):
        lines = [l for l in lines if not l.strip().startswith(tuple(v.encode() for v in VOLATILE))]
    return b"\n".join(lines)


def same_files(one, many, names):
    for name in names:
        a, b = os.path.join(one, name), os.path.join(many, name)
        if not os.path.exists(b):
            sys.exit(f"FAIL: {b} missing")
        if stripped(a) != stripped(b):
            sys.exit(f"FAIL: {a} and {b} differ")
    print(f"same bytes: {many} {' '.join(names)}")


def fresh(path):
    shutil.rmtree(path, ignore_errors=True)
    return path


def mpirun(args, n=2):
    return [args.mpiexec, "--oversubscribe", "-n", str(n)]


def case_solve(args):
    for name, problem, nodes in (("p5", "powered_descent_open_loop", 30),
                                 ("p7", "powered_descent_saturated", 20)):
        run([args.bin, "solve", problem, "--nodes", str(nodes), "--out",
             fresh(os.path.join(args.work, name))])
    # A control file of Problem 5's solution for `simulate`.
    with open(os.path.join(args.work, "p5", "trajectory.csv")) as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(args.work, "p5_control.csv"), "w") as f:
        f.write("t,u_y,u_z\n")
        for r in rows:
            f.write(f"{r['t']},{r['u_y']},{r['u_z']}\n")


def case_mc(args, name):
    solution = os.path.join(args.work, name, "solution.json")
    base = os.path.join(args.work, "out-" + name)
    one = fresh(base + "-1")
    run([args.bin, "mc", solution] + SAMPLES + ["--paths", "25", "--out", one])
    for threads in ("1", "2"):
        many = fresh(f"{base}-2x{threads}")
        run(mpirun(args) + [args.bin, "mc", solution] + SAMPLES +
            ["--paths", "25", "--threads", threads, "--out", many])
        same_files(one, many, ["mc.json", "mc_errors.csv", "samples.csv"])
    # Without --paths (no samples.csv), and on more processes than cores.
    one = fresh(base + "-1-nopaths")
    run([args.bin, "mc", solution] + SAMPLES + ["--out", one])
    many = fresh(base + "-3-nopaths")
    run(mpirun(args, 3) + [args.bin, "mc", solution] + SAMPLES + ["--out", many])
    same_files(one, many, ["mc.json", "mc_errors.csv"])
    if os.path.exists(os.path.join(many, "samples.csv")):
        sys.exit("FAIL: samples.csv written without --paths")


def case_simulate(args):
    control = os.path.join(args.work, "p5_control.csv")
    base = os.path.join(args.work, "out-simulate")
    one = fresh(base + "-1")
    run([args.bin, "simulate", "powered_descent_open_loop", "--control", control] + SAMPLES +
        ["--out", one])
    for threads in ("1", "2"):
        many = fresh(f"{base}-2x{threads}")
        run(mpirun(args) + [args.bin, "simulate", "powered_descent_open_loop", "--control", control]
            + SAMPLES + ["--threads", threads, "--out", many])
        same_files(one, many, ["trajectory.csv", "mc.json", "mc_errors.csv"])


def every_rank(args, command, expect):
    """Runs `command` on 2 processes, each recording its exit status; checks
    that both exit `expect` and that statlin printed exactly one line."""
    status = fresh(os.path.join(args.work, "status"))
    os.makedirs(status)
    script = ('"$@"; echo $? > "' + status + '/rank-$OMPI_COMM_WORLD_RANK"')
    p = run(mpirun(args) + ["/bin/sh", "-c", script, "sh"] + command, expect=None)
    codes = []
    for r in range(2):
        with open(os.path.join(status, f"rank-{r}")) as f:
            codes.append(int(f.read()))
    if codes != [expect, expect]:
        sys.exit(f"FAIL: {' '.join(command)}: ranks exited {codes}, expected {expect}\n{p.stderr}")
    ours = [l for l in p.stderr.splitlines() if l.startswith("statlin:")]
    if len(ours) != 1:
        sys.exit(f"FAIL: {' '.join(command)}: {len(ours)} lines from statlin, expected 1:\n{p.stderr}")
    print(f"every rank exited {expect}: {ours[0]}")


def case_bad_input(args):
    solution = os.path.join(args.work, "p5", "solution.json")
    control = os.path.join(args.work, "p5_control.csv")
    out = fresh(os.path.join(args.work, "out-bad"))
    for command in (
        [args.bin, "mc", solution, "--samples", "1", "--out", out],
        [args.bin, "mc", solution, "--samples", "100", "--steps", "7", "--outputs", "3", "--out", out],
        [args.bin, "mc", os.path.join(args.work, "missing.json"), "--samples", "100", "--out", out],
        [args.bin, "mc", solution, "--samples", "100", "--no-such-flag", "--out", out],
        [args.bin, "simulate", "powered_descent_open_loop", "--control", control, "--samples", "100",
         "--threads", "0", "--out", out],
    ):
        every_rank(args, command, 2)
        if os.path.exists(out):
            sys.exit(f"FAIL: {out} written after bad input")


def case_write_error(args):
    # --out names a file: only rank 0 writes, so only rank 0 fails, and the
    # others learn it from the exit status they agree on.
    solution = os.path.join(args.work, "p5", "solution.json")
    blocker = os.path.join(args.work, "a-file")
    with open(blocker, "w") as f:
        f.write("not a directory\n")
    one = run([args.bin, "mc", solution, "--samples", "100", "--out", blocker], expect=None)
    if one.returncode == 0:
        sys.exit("FAIL: writing into a file succeeded")
    every_rank(args, [args.bin, "mc", solution, "--samples", "100", "--out", blocker],
               one.returncode)


def case_other_commands(args):
    out = fresh(os.path.join(args.work, "out-solve"))
    every_rank(args, [args.bin, "solve", "powered_descent_open_loop", "--nodes", "20", "--out", out], 2)
    if os.path.exists(out):
        sys.exit(f"FAIL: {out} written by a refused command")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--mpiexec", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("case")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    cases = {
        "solve": case_solve,
        "mc-open-loop": lambda a: case_mc(a, "p5"),
        "mc-feedback": lambda a: case_mc(a, "p7"),
        "simulate": case_simulate,
        "bad-input": case_bad_input,
        "write-error": case_write_error,
        "other-commands": case_other_commands,
    }
    cases[args.case](args)
    print("PASS")


if __name__ == "__main__":
    main()
