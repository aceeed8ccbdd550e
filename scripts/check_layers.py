#!/usr/bin/env python3
"""Fails when a file includes a header of a layer it may not depend on.

The allowed dependencies are the table of docs/architecture.md (between the
`layers:begin` and `layers:end` markers), so the rule is written once. Every
quoted include must name its folder ("ocp/ocp.hpp", "direct/collocation.hpp");
tests/ and bench/ may also include their own support headers by file name, and
an example (examples/<name>/) its own headers and generated ones.

    /usr/bin/python3 scripts/check_layers.py [ROOT]
"""
import os
import re
import sys

ROOT = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else
                       os.path.join(os.path.dirname(__file__), ".."))
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
SOURCES = (".hpp", ".cpp", ".h", ".in")


def read_layers():
    """{layer: set of layers it may include} and {first include folder: layer}."""
    path = os.path.join(ROOT, "docs", "architecture.md")
    text = open(path).read()
    try:
        block = text.split("<!-- layers:begin -->")[1].split("<!-- layers:end -->")[0]
    except IndexError:
        sys.exit(f"{path}: no layers table between layers:begin and layers:end")
    allowed, folders = {}, {}
    for row in block.splitlines():
        cells = [c.strip().strip("`") for c in row.strip().strip("|").split("|")]
        if len(cells) != 3 or cells[0] in ("layer", "") or set(cells[0]) <= set("-: "):
            continue
        layer, include_folders, may_use = cells
        for f in include_folders.replace("`", "").split():
            folders[f.rstrip("/,")] = layer
        allowed[layer] = {layer} | {u.strip("`,") for u in may_use.split() if u != "—"}
    return allowed, folders


def layer_of_file(rel, folders):
    """The layer a source file belongs to (by its path), or None."""
    parts = rel.split(os.sep)
    if parts[0] == "src" and len(parts) > 2:
        return folders.get(parts[1])
    return folders.get(parts[0])


def main():
    allowed, folders = read_layers()
    errors = []
    for top in sorted(set(folders) | {"src"}):
        base = os.path.join(ROOT, top)
        if not os.path.isdir(base) or top in ("tests", "bench"):
            continue
        for dirpath, _, files in os.walk(base):
            for name in sorted(files):
                if not name.endswith(SOURCES):
                    continue
                path = os.path.join(dirpath, name)
                rel = os.path.relpath(path, ROOT)
                layer = layer_of_file(rel, folders)
                if layer is None:
                    errors.append(f"{rel}: in no layer of docs/architecture.md")
                    continue
                for inc in INCLUDE.findall(open(path, errors="replace").read()):
                    folder = inc.split("/")[0] if "/" in inc else None
                    target = folders.get(folder)
                    if folder is None and layer == "examples":
                        continue
                    if target is None:
                        errors.append(f"{rel}: #include \"{inc}\" does not name a layer's folder")
                    elif target not in allowed[layer]:
                        errors.append(f"{rel}: #include \"{inc}\": {layer} may not depend on {target}")
    for e in errors:
        print(e)
    if errors:
        sys.exit(1)
    print(f"check_layers: {len(allowed)} layers, no include against the direction")


if __name__ == "__main__":
    main()
