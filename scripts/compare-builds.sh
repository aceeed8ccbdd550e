#!/usr/bin/env bash
# A refactor keeps every number: runs the same commands with two statlin
# binaries and compares every file they write, byte for byte once wall times,
# paths and timing reports are taken out (scripts/normalise_outputs.py).
#
#   scripts/compare-builds.sh OLD_BIN NEW_BIN [WORKDIR]
#
# Exit 0 when every output agrees; otherwise the differing files are listed.
set -euo pipefail
old=$1 new=$2
work=${3:-$(mktemp -d)}
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3

run_all() {  # BIN OUT
  local bin=$1 out=$2
  mkdir -p "$out"
  local log="$out/commands.log"
  : > "$log"
  step() {  # NAME ARGS... (the exit code is recorded, not fatal)
    local name=$1; shift
    set +e
    "$bin" "$@" > "$out/$name.stdout" 2> "$out/$name.stderr"
    echo "$name exit $?" >> "$log"
    set -e
  }
  step di_direct solve double_integrator --out "$out/di_direct"
  step di_indirect solve double_integrator --method indirect --out "$out/di_indirect"
  step p5_direct solve powered_descent_open_loop --nodes 40 --out "$out/p5_direct"
  step p5_ms solve powered_descent_open_loop --method multiple-shooting --nodes 16 --out "$out/p5_ms"
  step p5_single solve double_integrator --method single-shooting --nodes 11 --out "$out/di_single"
  step p5_printed_indirect solve powered_descent_open_loop_as_printed --method indirect \
    --init "$out/p5_direct/solution.json" --out "$out/p5_printed_indirect"
  step p7_direct solve powered_descent_saturated --nodes 30 --max-iter 200 --out "$out/p7_direct"
  step p7_relaxed solve powered_descent_saturated --relaxed --nodes 20 --max-iter 100 \
    --init "$out/p7_direct/solution.json" --out "$out/p7_relaxed"
  step p8_direct solve powered_descent_chance --nodes 25 --max-iter 200 --out "$out/p8_direct"
  step lo_direct solve linear_oscillator --out "$out/lo_direct"
  step p5_mc mc "$out/p5_direct/solution.json" --samples 2000 --seed 7 --threads 2 --paths 3 \
    --out "$out/p5_mc"
  step p7_mc mc "$out/p7_direct/solution.json" --samples 1000 --seed 3 --out "$out/p7_mc"
  "$py" "$here/reference_control.py" "$out/control.csv" > /dev/null
  step p5_simulate simulate powered_descent_open_loop --control "$out/control.csv" \
    --samples 500 --seed 5 --out "$out/p5_simulate"
  step di_compare compare double_integrator --out "$out/di_compare"
  step lo_compare compare linear_oscillator --nodes 41 --out "$out/lo_compare"
  step di_continue continue double_integrator --param time_weight --from 1 --to 2 \
    --out "$out/di_continue"
  step di_continue_direct continue double_integrator --method direct --param time_weight \
    --from 1 --to 3 --mc-samples 0 --out "$out/di_continue_direct"
  step lo_continue continue linear_oscillator --method direct --param sigma_scale --from 1 \
    --to 2 --mc-samples 200 --out "$out/lo_continue"
  step p5_pmp pmp "$out/p5_direct/solution.json" --samples 50 --out "$out/p5_pmp"
  step p5_access accessibility powered_descent_open_loop
  step problems problems
  step bad_method solve double_integrator --method nope --out "$out/bad"
  step bad_key solve double_integrator --set nope=1 --out "$out/bad"
}

run_all "$old" "$work/old"
run_all "$new" "$work/new"
"$py" "$here/normalise_outputs.py" "$work/old" "$work/new"
