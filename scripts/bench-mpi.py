#!/usr/bin/env python3
"""Monte Carlo throughput of `statlin mc` on 1 and 2 MPI processes (1 thread
each), in one run: sample-steps per second from the sampling's wall time
(mc.json `wall_s`, on rank 0: the simulation and the exchange of the blocks)
and the 2 / 1 ratio; beside them 1 process of 2 threads, the same two cores
without MPI. Also checks that every run wrote the same mc.json.

Then (unless --no-sweep) a sweep of 8 points, `statlin sweep` on 1 and 2
processes in turn: the wall time of the whole command (start-up, every
point, sweep.csv) and the 1 / 2 ratio of the medians (the speed-up), and a
check that both wrote the same sweep.csv but for its wall_s column.

    /usr/bin/python3 scripts/bench-mpi.py BUILD_DIR [--samples N] [--steps S] [--repetitions R]
                                         [--no-sweep] [--no-mc]

Solves Problem 5 (powered_descent_open_loop, 30 nodes) into BUILD_DIR/bench-mpi/
first. Speed is reported, never asserted. The machine's load average is printed
before and after: on a shared machine the figures move with it.
"""
import argparse
import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import time

# The sweep: the double integrator with a free final time on 800 nodes, 8
# values of the time weight (the optimal tf = (18/c)^(1/4) moves with it, and
# the points take different IPOPT iteration counts).
SWEEP = ["double_integrator", "--set", "tf_free=true", "--set", "time_weight=1", "--nodes", "800",
         "--grid", "time_weight=0.25,0.5,1,2,4,8,16,32"]


def without_wall(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    i = rows[0].index("wall_s")
    return [r[:i] + r[i + 1:] for r in rows]


def bench_sweep(args, statlin, work, env):
    print(f"statlin sweep {' '.join(SWEEP)}: {args.repetitions} repetitions, 1 and 2 processes "
          "in turn")
    walls = {1: [], 2: []}
    points = {1: [], 2: []}  # the sum of the points' own wall times
    tables = {}
    for rep in range(args.repetitions):
        for ranks in (1, 2):
            out = os.path.join(work, f"sweep-{ranks}")
            shutil.rmtree(out, ignore_errors=True)
            cmd = [args.mpiexec, "--oversubscribe", "-n", str(ranks), statlin, "sweep"] + SWEEP + \
                ["--out", out]
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=env)
            walls[ranks].append(time.perf_counter() - t0)
            tables[ranks] = without_wall(os.path.join(out, "sweep.csv"))
            ran = []
            for k in range(8):
                with open(os.path.join(out, f"point-{k}", "point.json")) as f:
                    ran.append(json.load(f))
            points[ranks].append(sum(p["wall_s"] for p in ran))
            if rep == 0:
                print(f"  {ranks} process(es): points run by ranks {[p['rank'] for p in ran]}")
    print(f"load average after {os.getloadavg()}")
    median = {r: statistics.median(w) for r, w in walls.items()}
    for r, w in walls.items():
        print(f"sweep of 8 points on {r} process(es): median {median[r]:.3g} s "
              f"(min {min(w):.3g}, max {max(w):.3g}); the points' own wall times add up to "
              f"{statistics.median(points[r]):.3g} s (median)")
    print(f"speed-up 1 / 2 processes (wall of the sweep): {median[1] / median[2]:.3f} (medians)")
    if tables[1] != tables[2]:
        sys.exit("the sweeps' sweep.csv differ")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--samples", type=int, default=40000)
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--repetitions", type=int, default=3)
    ap.add_argument("--mpiexec", default=shutil.which("mpiexec") or "mpiexec")
    ap.add_argument("--no-sweep", action="store_true")
    ap.add_argument("--no-mc", action="store_true")
    args = ap.parse_args()
    statlin = os.path.join(args.build, "bin", "statlin")
    work = os.path.join(args.build, "bench-mpi")
    os.makedirs(work, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    print(f"nproc {os.cpu_count()}, load average before {os.getloadavg()}")
    if not args.no_mc:
        bench_mc(args, statlin, work, env)
    if not args.no_sweep:
        bench_sweep(args, statlin, work, env)


def bench_mc(args, statlin, work, env):
    solution = os.path.join(work, "p5", "solution.json")
    if not os.path.exists(solution):
        subprocess.run([statlin, "solve", "powered_descent_open_loop", "--nodes", "30", "--out",
                        os.path.dirname(solution)], check=True, capture_output=True)
    layouts = [(1, 1), (2, 1), (1, 2)]  # (processes, threads each)
    print(f"statlin mc: {args.samples} samples x {args.steps} steps, {args.repetitions} "
          f"repetitions, the layouts {layouts} (processes, threads) in turn")
    rates = {layout: [] for layout in layouts}
    outputs = {}
    for rep in range(args.repetitions):
        for ranks, threads in layouts:
            out = os.path.join(work, f"out-{ranks}x{threads}")
            shutil.rmtree(out, ignore_errors=True)
            # --bind-to none: for one process Open MPI binds it to one core by
            # default, and its threads would share that core.
            cmd = [args.mpiexec, "--oversubscribe", "--bind-to", "none", "-n", str(ranks), statlin,
                   "mc", solution,
                   "--samples", str(args.samples), "--steps", str(args.steps), "--threads",
                   str(threads), "--seed", "1", "--out", out]
            subprocess.run(cmd, check=True, capture_output=True, env=env)
            with open(os.path.join(out, "mc.json")) as f:
                mc = json.load(f)
            rates[(ranks, threads)].append(args.samples * args.steps / mc["wall_s"])
            for k in ("wall_s", "threads", "ranks"):
                mc.pop(k)
            outputs[(ranks, threads)] = mc
    print(f"load average after {os.getloadavg()}")
    median = {layout: statistics.median(r) for layout, r in rates.items()}
    for (ranks, threads), r in rates.items():
        print(f"{ranks} process(es) x {threads} thread(s): median {median[(ranks, threads)]:.4g} "
              f"sample-steps/s (min {min(r):.4g}, max {max(r):.4g})")
    print(f"ratio 2 / 1 processes (1 thread each): {median[(2, 1)] / median[(1, 1)]:.3f} (medians)")
    print(f"ratio 2 / 1 threads (1 process): {median[(1, 2)] / median[(1, 1)]:.3f} (medians)")
    if any(outputs[layout] != outputs[(1, 1)] for layout in layouts):
        sys.exit("the runs' mc.json differ")


if __name__ == "__main__":
    main()
