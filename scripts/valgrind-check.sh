#!/usr/bin/env bash
# Valgrind memcheck of Problem 7's direct and indirect solves at reduced
# settings (issue 23): any invalid read or write, use of uninitialised memory
# or definite leak makes the script exit 1. Too slow for CI (each run is
# about fifty times slower than natively); run it by hand:
#
#   scripts/valgrind-check.sh [BUILD_DIR]      (default: build)
#
# The program is the Release build itself (what users run), not a debug build:
# memcheck needs no debug information to find errors, only to name lines.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
statlin="$build/bin/statlin"
[[ -x "$statlin" ]] || { echo "valgrind-check.sh: no program at $statlin (build first)" >&2; exit 2; }
command -v valgrind >/dev/null || { echo "valgrind-check.sh: valgrind is not installed" >&2; exit 2; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failed=0

# Runs one solve under memcheck; its own exit code (0, or 1 for a solver that
# stops early, which is fine here) is kept apart from memcheck's (99).
check() {
  local name=$1
  shift
  local log="$work/$name.log"
  local start=$SECONDS
  local code=0
  valgrind --tool=memcheck --error-exitcode=99 --track-origins=yes --leak-check=full \
    --errors-for-leak-kinds=definite --show-leak-kinds=definite --num-callers=30 \
    --log-file="$log" "$statlin" "$@" --out "$work/$name" >"$work/$name.stdout" 2>&1 || code=$?
  local errors
  errors=$(grep -E "ERROR SUMMARY" "$log" | tail -1 | sed 's/^==[0-9]*== //')
  printf '%-9s exit %-3s %5d s  %s\n' "$name" "$code" $((SECONDS - start)) "$errors"
  echo "  the program's last line: $(tail -1 "$work/$name.stdout")"
  if [[ $code -eq 99 ]] || ! grep -q "ERROR SUMMARY: 0 errors" "$log"; then
    failed=1
    cp "$log" "./valgrind-$name.log"
    echo "  memcheck's report: ./valgrind-$name.log" >&2
  fi
}

# Direct collocation on 20 nodes, 10 IPOPT iterations: every evaluation of the
# NLP (AD Jacobian and Hessian), IPOPT and MUMPS, the export and re-integration.
check direct solve powered_descent_saturated --nodes 20 --max-iter 10

# Indirect shooting from make paper's extremal at eps = 0.02: the shooting
# function, its CVODES sensitivities, the maximisation of H and KINSOL.
check indirect solve powered_descent_saturated --method indirect \
  --init data/p7_extremal_eps002.json --max-wall 3000

exit $failed
