"""What the study scripts beside make_paper.py share: running statlin with a log, and
writing a study's markdown table and CSV atomically (a temporary name, then rename)."""
import csv
import json
import os
import subprocess
import sys
import time


def run_statlin(binary, args, log, allow_failure=False):
    """Runs `binary args`, appends the command and its output to `log`, returns (exit
    code, wall s); exits the script on bad input (2), and on any failure unless
    allow_failure."""
    t0 = time.time()
    r = subprocess.run([binary] + [str(a) for a in args], capture_output=True, text=True)
    wall = time.time() - t0
    with open(log, "a") as f:
        f.write("$ statlin %s\n%s%s(exit %d, %.2f s)\n\n" % (
            " ".join(map(str, args)), r.stdout, r.stderr, r.returncode, wall))
    script = os.path.splitext(os.path.basename(sys.argv[0]))[0]
    if r.returncode == 2:
        sys.exit("%s: statlin %s: bad input:\n%s" % (script, " ".join(map(str, args)), r.stderr))
    if r.returncode != 0 and not allow_failure:
        sys.exit("%s: statlin %s failed (exit %d); see %s" % (
            script, " ".join(map(str, args)), r.returncode, log))
    return r.returncode, wall


def load(path):
    with open(path) as f:
        return json.load(f)


def write_study(results_dir, name, lines, rows):
    """results_dir/name.md from `lines`, results_dir/name.csv from the dicts `rows`."""
    os.makedirs(results_dir, exist_ok=True)
    md = os.path.join(results_dir, name + ".md")
    with open(md + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(md + ".tmp", md)
    out = os.path.join(results_dir, name + ".csv")
    with open(out + ".tmp", "w") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    os.replace(out + ".tmp", out)
