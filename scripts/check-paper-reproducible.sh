#!/usr/bin/env bash
# Two full `make paper` runs, each from its own clean clone of a commit, and a
# comparison of everything they wrote (issue 23, item 3): every table, path,
# solution, trajectory and Monte Carlo file must agree byte for byte once wall
# times and the clones' own paths are taken out (scripts/normalise_outputs.py;
# iteration counts are compared, not taken out). Exit 0 when they agree.
#
#   scripts/check-paper-reproducible.sh [COMMIT] [WORKDIR]   (default: HEAD, a new temporary folder)
#
# The two runs go one after the other, so that neither slows the other's
# solves past a wall-time limit (a limit reached is the one legitimate source
# of a difference: the tables report such a row without numbers). Takes about
# twice a build plus twice `make paper` (10 minutes each on 2 idle cores).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
commit=${1:-HEAD}
work=${2:-$(mktemp -d)}
sha=$(git -C "$here" rev-parse --verify "$commit^{commit}")
mkdir -p "$work"
echo "commit $sha, work folder $work"
for run in a b; do
  clone="$work/$run"
  rm -rf "$clone"
  git clone --quiet "$here" "$clone"
  git -C "$clone" checkout --quiet "$sha"
  start=$SECONDS
  # make paper builds first (build/), then writes paper/out/.
  make -C "$clone" paper > "$work/$run.log" 2>&1 || {
    echo "run $run failed: see $work/$run.log" >&2
    exit 1
  }
  echo "run $run: $((SECONDS - start)) s (build and make paper)"
done
/usr/bin/python3 "$here/scripts/normalise_outputs.py" "$work/a/paper/out" "$work/b/paper/out" \
  --roots "$work/a" "$work/b"
