"""What the study scripts beside make_paper.py share: the statlin Python module of
this tree's build and its calls with a log, running the statlin program with a log,
writing a study's markdown table and CSV atomically (a temporary name, then rename),
the paper's printed values (data/paper_values.json) and the prose templates
(paper/templates/)."""
import csv
import json
import os
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TEMPLATES = os.path.join(ROOT, "paper", "templates")
PAPER_VALUES = os.path.join(ROOT, "data", "paper_values.json")
PLACEHOLDER = re.compile(r"\{\{(\w+)\}\}")
PART = re.compile(r"^<!-- (\w+) -->$", re.M)


def fail(message):
    """A one-line error on stderr, prefixed by the script's name; exit 2 (bad input)."""
    script = os.path.splitext(os.path.basename(sys.argv[0]))[0]
    print("%s: %s" % (script, message), file=sys.stderr)
    sys.exit(2)


def import_statlin():
    """The statlin Python module of this tree's build (build/python), or of the
    directory $STATLIN_PYTHONPATH names; exit 2 when it is not built."""
    where = os.environ.get("STATLIN_PYTHONPATH", os.path.join(ROOT, "build", "python"))
    if not os.path.isdir(os.path.join(where, "statlin")):
        fail("%s has no statlin module: build first (make build)" % where)
    sys.path.insert(0, where)
    import statlin
    return statlin


def log_call(log, call, outcome, wall):
    """Appends one line to `log`: a module call, what it gave and its wall time."""
    with open(log, "a") as f:
        f.write("statlin.%s -> %s (%.2f s)\n" % (call, outcome, wall))


def solve_into(statlin, out_dir, log, config, method, **options):
    """statlin.solve(config, method, **options) written into out_dir as `statlin solve
    --out` writes it. Returns (the Solution, its last iterate when it did not converge,
    or None when the method failed before one; wall s). Bad input exits 2, like the
    program's exit code 2."""
    call = "solve(%s, method=%r%s)" % (config.problem, method, "".join(
        ", %s=%r" % kv for kv in sorted(options.items())))
    t0 = time.time()
    try:
        solution = statlin.solve(config, method=method, **options)
        outcome = "converged"
    except statlin.ConvergenceError as e:
        solution, outcome = e.solution, "not converged: %s" % e
    except statlin.SolverError as e:
        solution, outcome = None, "failed: %s" % e
    except ValueError as e:
        fail("%s: bad input: %s" % (call, e))
    wall = time.time() - t0
    if config.overrides:
        call += " with " + ", ".join(config.overrides)
    log_call(log, call, outcome, wall)
    if solution is not None:
        solution.save(out_dir)
    return solution, wall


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


def fill(text, values, where):
    """`text` with each {{name}} replaced by the string values[name]. A placeholder
    without a value, a value without a placeholder or a value that is not a string is
    an error naming `where`. The values are inserted as they are (not filled again)."""
    names = set(PLACEHOLDER.findall(text))
    for name in sorted(names - values.keys()):
        fail("%s: no value for the placeholder {{%s}}" % (where, name))
    for name in sorted(values.keys() - names):
        fail("%s: no placeholder {{%s}} for the value given" % (where, name))
    for name, v in values.items():
        if not isinstance(v, str):
            fail("%s: the value of {{%s}} is %s, not a string" % (where, name, type(v).__name__))
    return PLACEHOLDER.sub(lambda m: values[m.group(1)], text)


def read_template(name):
    """paper/templates/NAME: its text exactly as stored."""
    path = os.path.join(TEMPLATES, name)
    try:
        with open(path) as f:
            return f.read()
    except OSError as e:
        fail("%s: %s" % (path, e.strerror))


class Parts:
    """The named pieces of a template file: each is the lines after a line
    `<!-- name -->` up to the next such line, without the newlines that end it (blank
    lines may separate the pieces). Text before the first marker describes the file.
    part(name, **values) is that piece filled."""

    def __init__(self, name):
        self.file = name
        text = read_template(name)
        marks = list(PART.finditer(text))
        self.parts = {}
        for m, nxt in zip(marks, marks[1:] + [None]):
            body = text[m.end() + 1:nxt.start() if nxt else len(text)].rstrip("\n")
            if m.group(1) in self.parts:
                fail("%s: the part %s is defined twice" % (name, m.group(1)))
            self.parts[m.group(1)] = body

    def __call__(self, part, /, **values):
        if part not in self.parts:
            fail("%s: no part %s" % (self.file, part))
        return fill(self.parts[part], values, "%s, part %s" % (self.file, part))


def paper_values():
    """data/paper_values.json: the values the paper prints (see its "about")."""
    try:
        with open(PAPER_VALUES) as f:
            return json.load(f)
    except OSError as e:
        fail("%s: %s" % (PAPER_VALUES, e.strerror))
    except ValueError as e:
        fail("%s: not JSON: %s" % (PAPER_VALUES, e))


def _at(values, keys):
    for i, k in enumerate(keys):
        if not isinstance(values, dict) or k not in values:
            fail("%s: no key %s" % (PAPER_VALUES, ".".join(keys[:i + 1])))
        values = values[k]
    return values


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def number(values, *keys):
    """The number at values[keys[0]][keys[1]]... of paper_values(), as a float; a missing
    key or a value that is not a number is an error naming the key."""
    v = _at(values, keys)
    if not _is_number(v):
        fail("%s: %s is not a number" % (PAPER_VALUES, ".".join(keys)))
    return float(v)


def numbers(values, count, *keys):
    """The list of `count` numbers at keys of paper_values(), as floats."""
    v = _at(values, keys)
    if not (isinstance(v, list) and len(v) == count and all(map(_is_number, v))):
        fail("%s: %s is not a list of %d numbers" % (PAPER_VALUES, ".".join(keys), count))
    return [float(x) for x in v]
