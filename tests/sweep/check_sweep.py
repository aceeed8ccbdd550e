#!/usr/bin/env python3
"""`statlin sweep` on the double integrator, against independent runs.

    check_sweep.py --bin STATLIN [--mpiexec MPIEXEC] --work DIR CASE

  same-as-solve   a 2x2 sweep equals four separate `statlin solve` runs (the
                  solution files byte for byte apart from wall times; each
                  sweep.csv row against its solution.json), in the documented
                  point order
  along           --along: each point's solve and path are those of `statlin
                  solve` and `statlin continue --init` from it
  failing-point   a point the solve options refuse (nodes = 2) is recorded and
                  the others complete; solves stopped short (no iteration
                  allowed) are recorded as not converged, a solver error as failed
  resume          a sweep killed after its first points resumes to the
                  sweep.csv of an uninterrupted one (wall_s aside)
  bad-input       bad arguments: exit 2, one line, nothing written
  mpi-same        2 ranks write the sweep.csv (wall_s aside) and point files of 1
  mpi-bad-input   bad arguments on 2 ranks: every rank exits 2, one line, nothing written
  mpi-rank-dies   a rank killed mid-sweep stops the job (mpirun names it) and
                  --resume completes it to the uninterrupted sweep.csv

"Apart from wall times": the lines of solution.json and mc.json holding
`wall_s`, `function_eval_s` or `ipopt_s` (and mc.json's `solution`, the path of the file
it sampled), and sweep.csv's `wall_s` column.
"""
import argparse
import csv
import io
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
from mpi_run import mpi_env, run  # noqa: E402
import time

# mc.json's `solution` is the path of the file sampled, in its own sweep's folder.
VOLATILE = ('"wall_s":', '"function_eval_s":', '"ipopt_s":', '"solution":')
PROBLEM = "double_integrator"
# tf fixed at 1 and 2, the time weight 0 and 0.5: four different optima.
GRID = ["--grid", "tf=1,2", "--grid", "time_weight=0,0.5"]
POINTS = [("1", "0"), ("1", "0.5"), ("2", "0"), ("2", "0.5")]  # the last --grid fastest
NODES = ["--nodes", "30"]


def fresh(path):
    shutil.rmtree(path, ignore_errors=True)
    return path


def stripped(path):
    with open(path, "rb") as f:
        lines = f.read().split(b"\n")
    if path.endswith(".json"):
        lines = [l for l in lines if not l.strip().startswith(tuple(v.encode() for v in VOLATILE))]
    return b"\n".join(lines)


def same_files(a_dir, b_dir, names):
    for name in names:
        a, b = os.path.join(a_dir, name), os.path.join(b_dir, name)
        if not os.path.exists(b):
            sys.exit(f"FAIL: {b} missing")
        if stripped(a) != stripped(b):
            sys.exit(f"FAIL: {a} and {b} differ")


def table(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def without_wall(path):
    """sweep.csv's text without its wall_s column."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    col = rows[0].index("wall_s")
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([r[:col] + r[col + 1:] for r in rows])
    return out.getvalue()


def sweep(args, out, extra=(), prefix=(), expect=0):
    return run(list(prefix) + [args.bin, "sweep", PROBLEM] + GRID + NODES + list(extra) +
               ["--out", out], expect)


def mpirun(args, n=2):
    return [args.mpiexec, "--oversubscribe", "-n", str(n)]


def case_same_as_solve(args):
    out = fresh(os.path.join(args.work, "sweep-2x2"))
    sweep(args, out)
    rows = table(os.path.join(out, "sweep.csv"))
    if [(r["point"], r["grid.tf"], r["grid.time_weight"]) for r in rows] != \
            [(str(k), tf, tw) for k, (tf, tw) in enumerate(POINTS)]:
        sys.exit(f"FAIL: the points are not in the documented order: {rows}")
    with open(os.path.join(out, "sweep.json")) as f:
        stored = json.load(f)["arguments"]
    if stored["grid"] != [{"key": "tf", "values": ["1", "2"]},
                          {"key": "time_weight", "values": ["0", "0.5"]}]:
        sys.exit(f"FAIL: sweep.json's grid is {stored['grid']}")
    for k, (tf, tw) in enumerate(POINTS):
        one = fresh(os.path.join(args.work, f"solve-{k}"))
        run([args.bin, "solve", PROBLEM] + NODES + ["--set", f"tf={tf}", "--set",
                                                    f"time_weight={tw}", "--out", one])
        point = os.path.join(out, f"point-{k}")
        same_files(one, point, ["solution.json", "trajectory.csv"])
        with open(os.path.join(one, "solution.json")) as f:
            sol = json.load(f)
        r = rows[k]
        if r["status"] != "converged" or float(r["converged"]) != 1.0:
            sys.exit(f"FAIL: point {k} did not converge: {r}")
        # The row's numbers are those of the point's solution.json (17 digits).
        for column, value in (("cost", sol["cost"]["total"]), ("fuel", sol["cost"]["fuel"]),
                              ("iterations", sol["iterations"])):
            if float(r[column]) != float(value):
                sys.exit(f"FAIL: point {k}: {column} {r[column]} in sweep.csv, {value} in "
                         "solution.json")
        if [float(r["std_" + s]) for s in sol["states"]] != sol["final_std"]:
            sys.exit(f"FAIL: point {k}: final std differs from solution.json")
        if not os.path.exists(os.path.join(point, "point.json")):
            sys.exit(f"FAIL: {point}/point.json missing")
    print(f"same files as 4 solves: {out}")


def case_failing_point(args):
    out = fresh(os.path.join(args.work, "sweep-failing"))
    # nodes = 2: the config takes it, the collocation refuses it (a run-time refusal).
    p = run([args.bin, "sweep", PROBLEM, "--grid", "nodes=20,2,25", "--out", out], expect=1)
    rows = table(os.path.join(out, "sweep.csv"))
    status = [r["status"] for r in rows]
    if status != ["converged", "refused", "converged"] or not rows[1]["reason"]:
        sys.exit(f"FAIL: statuses {status}, reason {rows[1]['reason']!r}\n{p.stdout}")
    for k in (0, 2):
        if not os.path.exists(os.path.join(out, f"point-{k}", "solution.json")):
            sys.exit(f"FAIL: point {k}'s solution missing")
    # A solver that stops short: no IPOPT iteration allowed.
    out2 = fresh(os.path.join(args.work, "sweep-not-converged"))
    run([args.bin, "sweep", PROBLEM, "--grid", "tf=1,2", "--max-iter", "0", "--out", out2],
        expect=1)
    rows2 = table(os.path.join(out2, "sweep.csv"))
    if any(r["status"] != "not_converged" or float(r["converged"]) != 0.0 for r in rows2):
        sys.exit(f"FAIL: a one-iteration solve recorded as {rows2}")
    # A solver error: the collocation that starts the indirect method stops short.
    out3 = fresh(os.path.join(args.work, "sweep-failed"))
    run([args.bin, "sweep", PROBLEM, "--grid", "tf=1,2", "--method", "indirect", "--max-iter", "0",
         "--out", out3], expect=1)
    rows3 = table(os.path.join(out3, "sweep.csv"))
    if any(r["status"] != "failed" or "did not converge" not in r["reason"] for r in rows3):
        sys.exit(f"FAIL: a solver error recorded as {rows3}")
    print(f"recorded: {rows[1]['reason']}; {rows2[0]['reason']}; {rows3[0]['reason']}")


def case_along(args):
    out = fresh(os.path.join(args.work, "sweep-along"))
    run([args.bin, "sweep", PROBLEM, "--grid", "tf=1,2", "--along", "time_weight:0:0.5"] + NODES +
        ["--out", out])
    rows = table(os.path.join(out, "sweep.csv"))
    for k, tf in enumerate(("1", "2")):
        # The same by hand: a solve at time_weight = 0, then `statlin continue` from it.
        one = fresh(os.path.join(args.work, f"along-solve-{k}"))
        run([args.bin, "solve", PROBLEM] + NODES + ["--set", f"tf={tf}", "--set", "time_weight=0",
                                                    "--out", one])
        same_files(one, os.path.join(out, f"point-{k}"), ["solution.json", "trajectory.csv"])
        path = fresh(os.path.join(args.work, f"along-path-{k}"))
        run([args.bin, "continue", PROBLEM, "--param", "time_weight", "--from", "0", "--to", "0.5",
             "--method", "direct"] + NODES + ["--init", os.path.join(one, "solution.json"),
                                              "--set", f"tf={tf}", "--out", path])
        steps = [r for r in table(os.path.join(path, "path.csv")) if r["accepted"] == "1"]
        last = f"step-{steps[-1]['step']}"
        same_files(os.path.join(path, last), os.path.join(out, f"point-{k}", "path", last),
                   ["solution.json", "trajectory.csv"])
        with open(os.path.join(path, last, "solution.json")) as f:
            sol = json.load(f)
        if rows[k]["status"] != "converged" or float(rows[k]["cost"]) != sol["cost"]["total"]:
            sys.exit(f"FAIL: point {k}'s row {rows[k]} is not the path's end ({last})")
        if sol["config"]["time_weight"] != 0.5:
            sys.exit(f"FAIL: the path ended at time_weight {sol['config']['time_weight']}")
    print(f"--along: the paths of `statlin continue`: {out}")


# Slow enough points to kill a sweep between two: a Monte Carlo of each.
SLOW = ["--mc-samples", "1000", "--mc-seed", "5"]
SLOW_GRID = ["--grid", "tf=1,1.5,2", "--grid", "time_weight=0,0.5"]


def kill_after(cmd, marker, count):
    """Starts `cmd`, kills it (SIGKILL) once `count` of the `marker` files exist."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=mpi_env(),
                            text=True)
    deadline = time.time() + 120
    while sum(os.path.exists(m) for m in marker) < count:
        if proc.poll() is not None:
            sys.exit(f"FAIL: {' '.join(cmd)} ended before it could be killed\n"
                     f"{proc.stdout.read()}{proc.stderr.read()}")
        if time.time() > deadline:
            proc.kill()
            sys.exit("FAIL: no point completed in 120 s")
        time.sleep(0.02)
    proc.kill()
    proc.wait()


def case_resume(args):
    whole = fresh(os.path.join(args.work, "sweep-whole"))
    run([args.bin, "sweep", PROBLEM] + SLOW_GRID + NODES + SLOW + ["--out", whole])
    cut = fresh(os.path.join(args.work, "sweep-cut"))
    markers = [os.path.join(cut, f"point-{k}", "point.json") for k in range(6)]
    kill_after([args.bin, "sweep", PROBLEM] + SLOW_GRID + NODES + SLOW + ["--out", cut],
               markers, 2)
    done = sum(os.path.exists(m) for m in markers)
    if done >= 6 or os.path.exists(os.path.join(cut, "sweep.csv")):
        sys.exit(f"FAIL: the killed sweep had finished ({done} points)")
    p = run([args.bin, "sweep", "--resume", cut])
    if without_wall(os.path.join(cut, "sweep.csv")) != without_wall(
            os.path.join(whole, "sweep.csv")):
        sys.exit("FAIL: the resumed sweep.csv differs from the uninterrupted one")
    for k in range(6):
        same_files(os.path.join(whole, f"point-{k}"), os.path.join(cut, f"point-{k}"),
                   ["solution.json", "trajectory.csv", "mc_errors.csv"])
    print(f"killed after {done} points, resumed: {p.stdout.strip()}")


def bad_commands(args, out):
    base = [args.bin, "sweep", PROBLEM]
    return [
        base + ["--out", out],                                   # no --grid
        base + ["--grid", "tf=", "--out", out],                  # no values
        base + ["--grid", "=1,2", "--out", out],                 # no key
        base + ["--grid", "tf", "--out", out],                   # no '='
        base + ["--grid", "tf=1,,2", "--out", out],              # an empty value
        base + ["--grid", "no_such_key=1,2", "--out", out],      # an unknown key
        base + ["--grid", "tf=1,abc", "--out", out],             # a value the config refuses
        base + ["--grid", "time_weight=0,1", "--along", "tf:1:2", "--out", out],  # not continuable
        base + ["--grid", "time_weight=0,1", "--along", "time_weight:0:1", "--out", out],  # both
        base + ["--grid", "tf=1,2", "--along", "time_weight:0", "--out", out],  # malformed
        base + ["--grid", "tf=1,2", "--method", "nope", "--out", out],
        [args.bin, "sweep", "--resume", os.path.join(args.work, "not-a-sweep")],
    ]


def case_bad_input(args):
    out = fresh(os.path.join(args.work, "sweep-bad"))
    for cmd in bad_commands(args, out):
        p = run(cmd, expect=2)
        lines = [l for l in p.stderr.splitlines() if l.strip()]
        if len(lines) != 1 or not lines[0].startswith("statlin: "):
            sys.exit(f"FAIL: {' '.join(cmd)}: expected one line, got:\n{p.stderr}")
        if os.path.exists(out) or os.path.exists(os.path.join(args.work, "not-a-sweep")):
            sys.exit(f"FAIL: {' '.join(cmd)} wrote {out}")
        print(lines[0])


def case_mpi_same(args):
    one = fresh(os.path.join(args.work, "sweep-1rank"))
    many = fresh(os.path.join(args.work, "sweep-2ranks"))
    grid = ["--grid", "tf=1,1.5,2", "--grid", "time_weight=0,0.5"]
    cmd = [args.bin, "sweep", PROBLEM] + grid + NODES + ["--mc-samples", "200"]
    run(cmd + ["--out", one])
    p = run(mpirun(args) + cmd + ["--out", many])
    if without_wall(os.path.join(one, "sweep.csv")) != without_wall(
            os.path.join(many, "sweep.csv")):
        sys.exit("FAIL: sweep.csv on 2 ranks differs from 1")
    for k in range(6):
        same_files(os.path.join(one, f"point-{k}"), os.path.join(many, f"point-{k}"),
                   ["solution.json", "trajectory.csv", "mc.json", "mc_errors.csv"])
    if p.stdout.count(" points: ") != 1:
        sys.exit(f"FAIL: 2 ranks printed the summary {p.stdout.count(' points: ')} times")
    ranks = []
    for k in range(6):
        with open(os.path.join(many, f"point-{k}", "point.json")) as f:
            ranks.append(json.load(f)["rank"])
    print(f"2 ranks wrote the files of 1 (points run by ranks {ranks})")


def every_rank(args, command, expect):
    status = fresh(os.path.join(args.work, "status"))
    os.makedirs(status)
    script = '"$@"; echo $? > "' + status + '/rank-$OMPI_COMM_WORLD_RANK"'
    p = run(mpirun(args) + ["/bin/sh", "-c", script, "sh"] + command, expect=None)
    codes = []
    for r in range(2):
        with open(os.path.join(status, f"rank-{r}")) as f:
            codes.append(int(f.read()))
    if codes != [expect, expect]:
        sys.exit(f"FAIL: {' '.join(command)}: ranks exited {codes}, expected {expect}\n{p.stderr}")
    ours = [l for l in p.stderr.splitlines() if l.startswith("statlin:")]
    if len(ours) != 1:
        sys.exit(f"FAIL: {' '.join(command)}: {len(ours)} lines from statlin:\n{p.stderr}")
    return ours[0]


def case_mpi_bad_input(args):
    out = fresh(os.path.join(args.work, "sweep-bad-2"))
    cmds = bad_commands(args, out)
    # One of each kind (a launch of 2 processes is a second on a loaded machine).
    for cmd in (cmds[0], cmds[5], cmds[7], cmds[-1]):
        line = every_rank(args, cmd, 2)
        if os.path.exists(out):
            sys.exit(f"FAIL: {' '.join(cmd)} wrote {out} on 2 ranks")
        print(f"every rank exited 2: {line}")


def case_mpi_rank_dies(args):
    whole = fresh(os.path.join(args.work, "sweep-die-whole"))
    cmd = [args.bin, "sweep", PROBLEM] + SLOW_GRID + NODES + SLOW
    run(cmd + ["--out", whole])
    cut = fresh(os.path.join(args.work, "sweep-die"))
    markers = [os.path.join(cut, f"point-{k}", "point.json") for k in range(6)]
    # Rank 1 kills itself (SIGKILL) once two points are complete.
    script = ('if [ "$OMPI_COMM_WORLD_RANK" = 1 ]; then (while [ $(ls ' + cut +
              '/point-*/point.json 2>/dev/null | wc -l) -lt 2 ]; do sleep 0.02; done; '
              'kill -9 $$) & fi; exec "$@"')
    p = run(mpirun(args) + ["/bin/sh", "-c", script, "sh"] + cmd + ["--out", cut], expect=None)
    if p.returncode == 0 or os.path.exists(os.path.join(cut, "sweep.csv")):
        sys.exit(f"FAIL: the job went on without rank 1 (exit {p.returncode})\n{p.stderr}")
    if "rank 1" not in p.stderr:
        sys.exit(f"FAIL: the job's error does not name rank 1:\n{p.stderr}")
    named = [l for l in p.stderr.splitlines() if "rank 1" in l][0].strip()
    done = sum(os.path.exists(m) for m in markers)
    run(mpirun(args) + [args.bin, "sweep", "--resume", cut])
    if without_wall(os.path.join(cut, "sweep.csv")) != without_wall(
            os.path.join(whole, "sweep.csv")):
        sys.exit("FAIL: the resumed sweep.csv differs from the uninterrupted one")
    print(f"rank 1 killed after {done} points ({named}); resumed on 2 ranks")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--mpiexec")
    ap.add_argument("--work", required=True)
    ap.add_argument("case")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    cases = {
        "same-as-solve": case_same_as_solve,
        "failing-point": case_failing_point,
        "along": case_along,
        "resume": case_resume,
        "bad-input": case_bad_input,
        "mpi-same": case_mpi_same,
        "mpi-bad-input": case_mpi_bad_input,
        "mpi-rank-dies": case_mpi_rank_dies,
    }
    if args.case.startswith("mpi") and not args.mpiexec:
        sys.exit("FAIL: an mpi case needs --mpiexec")
    cases[args.case](args)
    print("PASS")


if __name__ == "__main__":
    main()
