#!/usr/bin/env bash
# The main job, on the paper's powered descent (Table 1 parameters). Outputs in out/demo/.
#  1. simulate: the open-loop SL moments under a simple feasible reference thrust
#     (scripts/reference_control.py: an affine mean acceleration landing at
#     tf = 35 s, |u| in [0.54, 0.61]; not an optimum), checked against 1000
#     Monte Carlo samples of the true SDE;
#  2. solve: paper Problem 5 by direct collocation (150 nodes, IPOPT), and its
#     control validated by 1000 Monte Carlo samples, beside the paper's numbers.
set -euo pipefail
statlin=${1:-build/bin/statlin}
out=out/demo
mkdir -p "$out/reference" "$out/open_loop"
threads=$(nproc)

echo "== 1. SL versus Monte Carlo under a reference thrust"
/usr/bin/python3 scripts/reference_control.py "$out/reference/control.csv" 35
"$statlin" simulate powered_descent_open_loop --control "$out/reference/control.csv" \
  --samples 1000 --seed 1 --threads "$threads" --out "$out/reference"

echo
echo "== 2. Problem 5 (open loop) by direct collocation, validated by Monte Carlo"
"$statlin" solve powered_descent_open_loop --method direct --out "$out/open_loop"
"$statlin" mc "$out/open_loop/solution.json" --samples 1000 --seed 1 --threads "$threads" \
  --out "$out/open_loop" > /dev/null
/usr/bin/python3 - "$out/open_loop" <<'PY'
import json, sys
d = sys.argv[1]
sol = json.load(open(f"{d}/solution.json"))
mc = json.load(open(f"{d}/mc.json"))
paper = {"tf": 26.4, "std": [29.7, 58.6, 1.3, 5.2]}
print(f"{'':12s}{'statlin SL':>14s}{'statlin MC (95% CI)':>24s}{'paper':>10s}")
print(f"{'tf [s]':12s}{sol['tf']:14.2f}{'':>24s}{paper['tf']:10.1f}")
for i, name in enumerate(["std y [m]", "std z [m]", "std vy [m/s]", "std vz [m/s]"]):
    mcs = f"{mc['final_std'][i]:.2f} +- {mc['final_std_ci'][i]:.2f}"
    print(f"{name:12s}{sol['final_std'][i]:14.2f}{mcs:>24s}{paper['std'][i]:10.1f}")
print(f"final mass {sol['final_mean'][4]:.0f} kg; converged: {sol['converged']}; "
      f"{sol['iterations']} IPOPT iterations, {sol['wall_s']:.1f} s")
print("The printed Table 1 gives the minimum-time landing (see README: 'The paper's numbers').")
PY
echo "outputs: $out/"
