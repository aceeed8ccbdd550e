#!/usr/bin/env bash
# The main job: the open-loop powered descent (paper Problem 5's dynamics and
# Table 1) under a simple feasible reference thrust (scripts/reference_control.py:
# affine mean acceleration landing at tf = 35 s, |u| in [0.54, 0.61]), with
# 1000 Monte Carlo samples of the true SDE; prints the SL and MC final
# standard deviations. Outputs go to out/demo/.
set -euo pipefail
statlin=${1:-build/bin/statlin}
out=out/demo
mkdir -p "$out"
/usr/bin/python3 scripts/reference_control.py "$out/reference_control.csv" 35
"$statlin" simulate powered_descent_open_loop --control "$out/reference_control.csv" \
  --samples 1000 --seed 1 --threads "$(nproc)" --out "$out"
echo "outputs: $out/trajectory.csv $out/mc.json $out/mc_errors.csv"
