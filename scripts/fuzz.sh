#!/bin/bash
# Builds the libFuzzer harnesses of tests/fuzz/ (clang-14, AddressSanitizer and
# UndefinedBehaviorSanitizer, in build-fuzz/) and runs each for SECONDS
# (default 60), one after the other on one core, from its seed corpus
# tests/fuzz/corpus/<harness>/. New inputs go to build-fuzz/corpus/<harness>/,
# findings (crash-*, leak-*, timeout-*, oom-*) to build-fuzz/findings/<harness>/.
# Prints executions, exec/s and findings per harness; exits 1 on any finding.
#
#   scripts/fuzz.sh [SECONDS] [HARNESS...]     HARNESS: config control_csv solution continuation
#   FUZZ_RUNS=1000000 scripts/fuzz.sh 3600     stop each at 10^6 executions (or the time)
#
# A finding is fixed in the reader and its input kept in
# tests/fuzz/crashers/<harness>/, which `make test` replays (FuzzReplay.*).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-60}
shift || true
HARNESSES=("$@")
[ ${#HARNESSES[@]} -gt 0 ] || HARNESSES=(config control_csv solution continuation)
BUILD=${FUZZ_BUILD:-build-fuzz}
JOBS=${JOBS:-2}
# Longest input per harness: enough for the real files of the corpus.
declare -A MAX_LEN=([config]=8192 [control_csv]=8192 [solution]=8192 [continuation]=4096)

command -v clang++-14 >/dev/null || { echo "fuzz.sh: clang++-14 is needed (apt-get install clang-14)" >&2; exit 2; }
CC=clang-14 CXX=clang++-14 cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DSTATLIN_FUZZ=ON \
  -DSTATLIN_BUILD_PYTHON=OFF -DSTATLIN_BUILD_BENCHMARKS=OFF -DSTATLIN_MPI=OFF \
  ${CMAKE_CXX_COMPILER_LAUNCHER:+-DCMAKE_CXX_COMPILER_LAUNCHER=$CMAKE_CXX_COMPILER_LAUNCHER} >/dev/null
targets=()
for h in "${HARNESSES[@]}"; do targets+=("fuzz_$h"); done
cmake --build "$BUILD" -j "$JOBS" --target "${targets[@]}" 2>&1 | grep -E "error|warning: unused" || true
for t in "${targets[@]}"; do
  [ -x "$BUILD/bin/$t" ] || { echo "fuzz.sh: $BUILD/bin/$t was not built" >&2; exit 2; }
done

# The harnesses' scratch files (readers that take a path) in memory when possible.
[ -n "${TMPDIR:-}" ] || { [ -d /dev/shm ] && export TMPDIR=/dev/shm; }

status=0
printf '%-14s %12s %8s %8s %s\n' harness executions seconds exec/s findings
for h in "${HARNESSES[@]}"; do
  corpus="$BUILD/corpus/$h"
  findings="$BUILD/findings/$h"
  rm -rf "$findings"
  mkdir -p "$corpus" "$findings"
  log="$BUILD/fuzz-$h.log"
  start=$(date +%s)
  # -fork/-jobs unset: one process. A finding stops the run (its input is
  # written to $findings); a hang is an input that takes over 10 s.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    "$BUILD/bin/fuzz_$h" -max_total_time="$SECONDS_EACH" -max_len="${MAX_LEN[$h]}" -timeout=10 \
    -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$findings/" ${FUZZ_RUNS:+-runs=$FUZZ_RUNS} \
    "$corpus" "tests/fuzz/corpus/$h" >"$log" 2>&1 || true
  end=$(date +%s)
  execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}' | tail -1)
  rate=$(grep -E '^stat::average_exec_per_sec' "$log" | awk '{print $2}' | tail -1)
  n=$(find "$findings" -type f | wc -l)
  printf '%-14s %12s %8s %8s %s\n' "$h" "${execs:-?}" "$((end - start))" "${rate:-?}" "$n"
  if [ "$n" -gt 0 ] || grep -qE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|FUZZ FINDING' "$log"; then
    status=1
    echo "  findings of $h: $findings/ (log: $log)"
  fi
done
exit $status
