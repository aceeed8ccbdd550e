#!/usr/bin/env bash
# The main job, on the paper's powered descent (Table 1 parameters). Outputs in out/demo/.
#  1. simulate: the open-loop SL moments under a simple feasible reference thrust
#     (scripts/reference_control.py: an affine mean acceleration landing at
#     tf = 35 s, |u| in [0.54, 0.61]; not an optimum), checked against 1000
#     Monte Carlo samples of the true SDE;
#  2. solve: paper Problems 5 and 7 (saturated, the paper's eps) by direct collocation
#     (150 nodes, IPOPT; Problem 7 by its config's global strategy, past its poor
#     local minima: docs/methods.md), each control validated by 1000 Monte Carlo samples
#     (the feedback law with the exact saturation), beside the paper's numbers
#     (data/paper_values.json).
set -euo pipefail
statlin=${1:-build/bin/statlin}
out=out/demo
values=data/paper_values.json
mkdir -p "$out/reference"
threads=$(nproc)

# paper_value KEY...: the number at KEY... of $values, as %g; a one-line error (exit 2).
paper_value() {
  /usr/bin/python3 - "$values" "$@" <<'PY'
import json, sys
try:
    v = json.load(open(sys.argv[1]))
    for k in sys.argv[2:]:
        v = v[k]
    print("%g" % v)
except (OSError, ValueError, KeyError, TypeError) as e:
    print("demo.sh: %s: no number at %s (%s: %s)" % (sys.argv[1], ".".join(sys.argv[2:]),
                                                     type(e).__name__, e), file=sys.stderr)
    sys.exit(2)
PY
}
eps=$(paper_value parameters saturation_eps)

echo "== 1. SL versus Monte Carlo under a reference thrust"
/usr/bin/python3 scripts/reference_control.py "$out/reference/control.csv" 35
"$statlin" simulate powered_descent_open_loop --control "$out/reference/control.csv" \
  --samples 1000 --seed 1 --threads "$threads" --out "$out/reference"

echo
echo "== 2. Problems 5 (open loop) and 7 (saturated feedback, eps = $eps) by direct"
echo "      collocation (150 nodes, IPOPT), each validated by 1000 Monte Carlo samples"
for problem in powered_descent_open_loop powered_descent_saturated; do
  "$statlin" solve "$problem" --method direct --out "$out/$problem" \
    > "$out/$problem.log" 2>&1 || { tail -3 "$out/$problem.log"; }
  "$statlin" mc "$out/$problem/solution.json" --samples 1000 --seed 1 --threads "$threads" \
    --out "$out/$problem" > /dev/null
done
/usr/bin/python3 - "$out" "$values" <<'PY'
import json, sys
out, values = sys.argv[1:]
labels = {"powered_descent_open_loop": "Problem 5", "powered_descent_saturated": "Problem 7"}
try:
    results = json.load(open(values))["results"]
    paper = {p: (label, float(results[p]["tf"]),
                 [float(results[p]["final_std"][x]) for x in ("y", "z", "vy", "vz")])
             for p, label in labels.items()}
except (OSError, ValueError, KeyError, TypeError) as e:
    print("demo.sh: %s: no paper result (%s: %s)" % (values, type(e).__name__, e), file=sys.stderr)
    sys.exit(2)
for problem, (label, tf, std) in paper.items():
    sol = json.load(open(f"{out}/{problem}/solution.json"))
    mc = json.load(open(f"{out}/{problem}/mc.json"))
    print(f"\n{label} ({problem}): converged {sol['converged']}, {sol['iterations']} IPOPT "
          f"iterations, {sol['wall_s']:.1f} s, final mass {sol['final_mean'][4]:.0f} kg")
    print(f"{'':12s}{'statlin SL':>14s}{'statlin MC (95% CI)':>24s}{'paper':>10s}")
    print(f"{'tf [s]':12s}{sol['tf']:14.2f}{'':>24s}{tf:10.1f}")
    for i, name in enumerate(["std y [m]", "std z [m]", "std vy [m/s]", "std vz [m/s]"]):
        mcs = f"{mc['final_std'][i]:.2f} +- {mc['final_std_ci'][i]:.2f}"
        print(f"{name:12s}{sol['final_std'][i]:14.2f}{mcs:>24s}{std[i]:10.1f}")
print("\nThe readings behind the default configs: docs/studies/paper-readings.md.")
PY
echo "outputs: $out/"
