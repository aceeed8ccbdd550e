#!/usr/bin/python3
"""The reduced paper run against its stored reference (SUNDIALS-style regression).

    /usr/bin/python3 paper/check_reduced.py [--bin build/bin/statlin] [--update]

Runs `make_paper.py --reduced` into a temporary folder and compares its table.csv
with data/paper_reduced_reference.csv. Tolerances (relative, with an absolute floor
of 1e-9 times the column's largest magnitude):
  solver outputs (tf, final mass, cost split, SL and re-integrated std): 1e-6, the
    NLP tolerance (1e-8) amplified by conditioning; a changed transcription or model
    moves them by far more;
  Monte Carlo std and half-widths: 1e-6 (seeded streams, bitwise reproducible for any
    thread count; what is left is the solver outputs' tolerance propagated);
  converged and flies flags, problem and method names: exactly; the numbers of a row that did
    not converge are not compared (where a failed solve stops is not a result).
Iteration counts are printed, not compared. --update rewrites the reference.
Exit 0 when everything agrees, 1 otherwise (naming each differing cell).
"""
import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REFERENCE = os.path.join(ROOT, "data", "paper_reduced_reference.csv")
TEXT = ("problem", "method", "converged", "flies")
SKIP = ("iterations",)
RTOL = 1e-6


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "build", "bin", "statlin"))
    ap.add_argument("--update", action="store_true")
    ap.add_argument("--keep", help="write the run here instead of a temporary folder")
    a = ap.parse_args()
    out = a.keep or tempfile.mkdtemp(prefix="statlin-paper-")
    env = dict(os.environ, STATLIN_BIN=a.bin)
    r = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "paper", "make_paper.py"),
                        "--reduced", "--out", out], env=env, capture_output=True, text=True)
    if r.returncode != 0:
        print(r.stdout + r.stderr)
        sys.exit("check_reduced: make_paper.py --reduced failed")
    table = os.path.join(out, "table.csv")
    if a.update:
        os.makedirs(os.path.dirname(REFERENCE), exist_ok=True)
        shutil.copyfile(table, REFERENCE)
        print("check_reduced: reference updated from", table)
        return
    got, ref = read(table), read(REFERENCE)
    bad = []
    if [(x["problem"], x["method"]) for x in got] != [(x["problem"], x["method"]) for x in ref]:
        sys.exit("check_reduced: the rows differ from the reference")
    columns = list(ref[0].keys())
    scale = {}
    for c in columns:
        vals = [abs(float(x[c])) for x in ref if x[c] not in ("", "True", "False")
                and c not in TEXT]
        scale[c] = max(vals) if vals else 0.0
    for g, e in zip(got, ref):
        where = "%s/%s" % (e["problem"], e["method"])
        for c in columns:
            if c in SKIP or (c not in TEXT and e["converged"] != "True"):
                continue
            if c in TEXT or e[c] == "" or g[c] == "":
                if g[c] != e[c]:
                    bad.append("%s %s: %r, reference %r" % (where, c, g[c], e[c]))
                continue
            x, y = float(g[c]), float(e[c])
            if abs(x - y) > RTOL * abs(y) + 1e-9 * scale[c]:
                bad.append("%s %s: %.10g, reference %.10g (rel. %.2g)" % (
                    where, c, x, y, abs(x - y) / max(abs(y), 1e-300)))
        print("%s: iterations %s (reference %s)" % (where, g["iterations"], e["iterations"]))
    if not a.keep:
        shutil.rmtree(out, ignore_errors=True)
    if bad:
        print("\n".join(bad))
        sys.exit("check_reduced: %d cells differ from %s" % (len(bad), REFERENCE))
    print("check_reduced: table.csv agrees with the reference (%d rows)" % len(got))


if __name__ == "__main__":
    main()
