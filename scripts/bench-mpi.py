#!/usr/bin/env python3
"""Monte Carlo throughput of `statlin mc` on 1 and 2 MPI processes (1 thread
each), in one run: sample-steps per second from the sampling's wall time
(mc.json `wall_s`, on rank 0: the simulation and the exchange of the blocks)
and the 2 / 1 ratio. Also checks that both runs wrote the same bytes.

    /usr/bin/python3 scripts/bench-mpi.py BUILD_DIR [--samples N] [--steps S] [--repetitions R]

Solves Problem 5 (powered_descent_open_loop, 30 nodes) into BUILD_DIR/bench-mpi/
first. Speed is reported, never asserted. The machine's load average is printed
before and after: on a shared machine the figures move with it.
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--samples", type=int, default=4000)
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--repetitions", type=int, default=5)
    ap.add_argument("--mpiexec", default=shutil.which("mpiexec") or "mpiexec")
    args = ap.parse_args()
    statlin = os.path.join(args.build, "bin", "statlin")
    work = os.path.join(args.build, "bench-mpi")
    os.makedirs(work, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    solution = os.path.join(work, "p5", "solution.json")
    if not os.path.exists(solution):
        subprocess.run([statlin, "solve", "powered_descent_open_loop", "--nodes", "30", "--out",
                        os.path.dirname(solution)], check=True, capture_output=True)
    print(f"nproc {os.cpu_count()}, load average before {os.getloadavg()}")
    print(f"statlin mc: {args.samples} samples x {args.steps} steps, 1 thread per process, "
          f"{args.repetitions} repetitions, alternating 1 and 2 processes")
    rates = {1: [], 2: []}
    outputs = {}
    for rep in range(args.repetitions):
        for ranks in (1, 2):
            out = os.path.join(work, f"out-{ranks}")
            shutil.rmtree(out, ignore_errors=True)
            cmd = [args.mpiexec, "--oversubscribe", "-n", str(ranks), statlin, "mc", solution,
                   "--samples", str(args.samples), "--steps", str(args.steps), "--threads", "1",
                   "--seed", "1", "--out", out]
            subprocess.run(cmd, check=True, capture_output=True, env=env)
            with open(os.path.join(out, "mc.json")) as f:
                mc = json.load(f)
            rates[ranks].append(args.samples * args.steps / mc["wall_s"])
            for k in ("wall_s", "threads", "ranks"):
                mc.pop(k)
            outputs[ranks] = mc
    print(f"load average after {os.getloadavg()}")
    for ranks in (1, 2):
        r = rates[ranks]
        print(f"{ranks} process(es): median {statistics.median(r):.4g} sample-steps/s "
              f"(min {min(r):.4g}, max {max(r):.4g})")
    ratio = statistics.median(rates[2]) / statistics.median(rates[1])
    print(f"ratio 2 / 1 processes: {ratio:.3f} (medians)")
    if outputs[1] != outputs[2]:
        sys.exit("the two runs' mc.json differ")


if __name__ == "__main__":
    main()
