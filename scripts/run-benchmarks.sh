#!/bin/bash
# Runs every benchmark binary of a build (BUILD_DIR/bin/bench_*) with
# repetitions and writes, into BUILD_DIR/bench-results/:
#   <bench>.json     Google Benchmark JSON (aggregates: mean, median, stddev, cv)
#   <bench>.txt      the console output
#   machine.txt      nproc, CPU model, date, load average before and after
#   summary.txt      the figures of bench/README.md against their targets, with
#                    the ratios (AD / difference-quotient sensitivities,
#                    2 / 1 Monte Carlo threads) computed from the medians
# Usage: scripts/run-benchmarks.sh BUILD_DIR [extra Google Benchmark flags...]
# Environment: REPETITIONS (default 5).
# Speed is reported, never asserted: the exit code only says whether the
# benchmarks ran.
set -euo pipefail

if [ $# -lt 1 ]; then
  echo "usage: $0 BUILD_DIR [benchmark flags...]" >&2
  exit 2
fi
build=$1
shift
repetitions=${REPETITIONS:-5}
out="$build/bench-results"

shopt -s nullglob
benches=("$build"/bin/bench_*)
if [ ${#benches[@]} -eq 0 ]; then
  echo "run-benchmarks: no bench_* binaries in $build/bin (configure with -DSTATLIN_BUILD_BENCHMARKS=ON and build)" >&2
  exit 2
fi
mkdir -p "$out"
rm -f "$out"/bench_*.json "$out"/bench_*.txt "$out"/summary.txt  # no stale results in the summary

{
  echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "nproc: $(nproc)"
  echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')" \
    "(family $(grep -m1 'cpu family' /proc/cpuinfo | cut -d: -f2 | tr -d ' ')," \
    "model $(grep -m1 '^model\s' /proc/cpuinfo | cut -d: -f2 | tr -d ' '))"
  echo "kernel: $(uname -sr)"
  echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
} >"$out/machine.txt"

for bin in "${benches[@]}"; do
  [ -x "$bin" ] || continue
  name=$(basename "$bin")
  echo "== $name (repetitions: $repetitions)"
  "$bin" --benchmark_repetitions="$repetitions" --benchmark_report_aggregates_only=true \
    --benchmark_out="$out/$name.json" --benchmark_out_format=json "$@" 2>&1 | tee "$out/$name.txt"
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)" >>"$out/machine.txt"

# Ratios and targets from the medians (stdlib only; Debian's python3).
python=/usr/bin/python3
[ -x "$python" ] || python=$(command -v python3 || true)
if [ -z "$python" ]; then
  echo "run-benchmarks: no python3, skipping summary.txt" >&2
  exit 0
fi
"$python" - "$out" <<'EOF' | tee "$out/summary.txt"
import glob, json, os, sys

out = sys.argv[1]
median = {}
for path in sorted(glob.glob(os.path.join(out, "bench_*.json"))):
    try:
        with open(path) as f:
            results = json.load(f)
    except ValueError:  # empty when a filter matched nothing
        continue
    for b in results.get("benchmarks", []):
        if b.get("aggregate_name", "median") == "median":
            median[b.get("run_name", b["name"])] = b

def ns(b_name):
    b = median.get(b_name)
    if b is None:
        return None
    scale = {"ns": 1.0, "us": 1e3, "ms": 1e6, "s": 1e9}[b.get("time_unit", "ns")]
    # CPU time of the (single) benchmark thread: less sensitive to a loaded machine.
    return b["cpu_time"] * scale

with open(os.path.join(out, "machine.txt")) as f:
    print(f.read().rstrip())
load = float(open("/proc/loadavg").read().split()[0])
cores = os.cpu_count() or 1
print()
if load > 0.5 * cores:
    print(f"WARNING: load average {load:.2f} on {cores} cores: the wall-clock Monte Carlo rates\n"
          "and the 2/1 thread ratio are understated (the per-CPU-second rates are not).")
print("Medians of the repetitions; single-thread figures are CPU times.")
print("SL right-hand side (target < 1 us):")
for p in ("open_loop", "saturated"):
    t = ns(f"BM_SlRhs/{p}")
    if t is not None:
        print(f"  {p:10s} F(z,u): {t:8.1f} ns  {'met' if t < 1000 else 'MISSED'}")
    t = ns(f"BM_SlRhsDerivatives/{p}")
    if t is not None:
        print(f"  {p:10s} F, Fz, Fu by AD: {t / 1e3:8.2f} us")
none, ad, dq = (ns(f"BM_SlIntegration/{k}") for k in ("no_sensitivities", "sens21_ad", "sens21_dq"))
if none is not None:
    print(f"SL integration 30 s, no sensitivities: {none / 1e6:.2f} ms")
if ad is not None and dq is not None:
    print(f"  with 21 sensitivities: AD {ad / 1e6:.2f} ms, DQ {dq / 1e6:.2f} ms, AD/DQ time ratio {ad / dq:.2f}")
    print(f"  sensitivity overhead over the plain integration: AD x{ad / none:.1f}, DQ x{dq / none:.1f}")
print("Monte Carlo (1 thread: target >= 60 M sample-steps/s open loop, >= 45 M saturated;\n"
      "2 threads >= 1.8 x 1 thread; against the scalar engine of the same run):")
targets = {"open_loop": 60, "saturated": 45}
for p in ("open_loop", "saturated"):
    one = median.get(f"BM_MonteCarlo/{p}/threads:1/real_time")
    two = median.get(f"BM_MonteCarlo/{p}/threads:2/real_time")
    scalar = median.get(f"BM_MonteCarloScalar/{p}/threads:1/real_time")
    if one is None:
        continue
    r1 = one["sample_steps/s"] / 1e6
    c1 = one["sample_steps/cpu_s"] / 1e6
    line = f"  {p:10s} 1 thread: {r1:6.2f} M/s wall ({c1:6.2f} M/s per CPU second)"
    line += f"  {'met' if c1 >= targets[p] else 'MISSED'}"
    if scalar is not None:
        cs = scalar["sample_steps/cpu_s"] / 1e6
        line += f"; scalar engine {cs:6.2f} M/s per CPU second, x{c1 / cs:.2f}"
    print(line)
    if two is not None:
        r2 = two["sample_steps/s"] / 1e6
        c2 = two["sample_steps/cpu_s"] / 1e6
        ratio = r2 / r1
        line = (f"  {p:10s} 2 threads: {r2:6.2f} M/s wall, {r2 / 2:6.2f} M/s/thread "
                f"({c2:6.2f} M/s per CPU second); 2/1 ratio {ratio:.2f}")
        if p == "open_loop":
            line += f"  {'met' if ratio >= 1.8 else 'MISSED'}"
        print(line)
EOF
