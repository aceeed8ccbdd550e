#!/usr/bin/env python3
"""Compares two output trees file by file, byte for byte after removing what
legitimately differs between runs: wall and evaluation times, timing reports,
absolute paths (the trees' own roots, and with --roots two further folders
each tree's files may name, e.g. the clones that wrote them).

    /usr/bin/python3 scripts/normalise_outputs.py OLD_DIR NEW_DIR [--roots OLD_ROOT NEW_ROOT]
"""
import csv
import io
import json
import os
import re
import sys

TIME_KEYS = {"wall_s", "function_eval_s", "ipopt_s", "evaluation_s", "report"}
TIME_COLUMNS = {"wall_s", "wall (s)"}


def strip_json(value):
    if isinstance(value, dict):
        return {k: strip_json(v) for k, v in value.items() if k not in TIME_KEYS}
    if isinstance(value, list):
        return [strip_json(v) for v in value]
    return value


def normalise(path, root, extra_root=None):
    text = open(path, errors="replace").read().replace(root, "ROOT")
    if extra_root:
        text = text.replace(extra_root, "ROOT")
    if path.endswith(".json") or text.lstrip().startswith("{"):
        try:
            return json.dumps(strip_json(json.loads(text)), sort_keys=True, indent=1)
        except ValueError:
            return text
    if path.endswith(".csv"):
        rows = list(csv.reader(io.StringIO(text)))
        if rows:
            drop = {i for i, h in enumerate(rows[0]) if h in TIME_COLUMNS}
            rows = [[c for i, c in enumerate(r) if i not in drop] for r in rows]
        return "\n".join(",".join(r) for r in rows)
    # stdout/stderr/logs: times printed by the solvers' reports
    text = re.sub(r"\d+(\.\d+)?(e[-+]?\d+)? s\b", "T s", text)
    text = re.sub(r"~\d+ s left", "", text)
    return text


def files(root):
    out = set()
    for d, _, names in os.walk(root):
        for n in names:
            out.add(os.path.relpath(os.path.join(d, n), root))
    return out


def main():
    args = sys.argv[1:]
    roots = [None, None]
    if "--roots" in args:
        i = args.index("--roots")
        roots = [os.path.abspath(p) for p in args[i + 1 : i + 3]]
        del args[i : i + 3]
    old, new = (os.path.abspath(p) for p in args[:2])
    a, b = files(old), files(new)
    bad = [f"only in old: {f}" for f in sorted(a - b)] + [f"only in new: {f}" for f in sorted(b - a)]
    same = 0
    for f in sorted(a & b):
        if normalise(os.path.join(old, f), old, roots[0]) != normalise(
            os.path.join(new, f), new, roots[1]
        ):
            bad.append(f"differs: {f}")
        else:
            same += 1
    for line in bad:
        print(line)
    print(f"{same} files identical, {len(bad)} differences")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
