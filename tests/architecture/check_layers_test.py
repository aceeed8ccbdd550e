#!/usr/bin/env python3
"""The layer check accepts the repository and rejects an include against the
direction or without a folder (a copy of docs/architecture.md in a scratch tree)."""
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.abspath(sys.argv[1])
CHECK = os.path.join(ROOT, "scripts", "check_layers.py")


def run(root):
    return subprocess.run([sys.executable, CHECK, root], capture_output=True, text=True)


def scratch_tree(files):
    d = tempfile.mkdtemp()
    os.makedirs(os.path.join(d, "docs"))
    shutil.copy(os.path.join(ROOT, "docs", "architecture.md"), os.path.join(d, "docs"))
    for rel, text in files.items():
        os.makedirs(os.path.dirname(os.path.join(d, rel)), exist_ok=True)
        open(os.path.join(d, rel), "w").write(text)
    return d


def main():
    real = run(ROOT)
    assert real.returncode == 0, real.stdout + real.stderr

    ok = scratch_tree({"src/core/a.hpp": '#include "ocp/ocp.hpp"\n',
                       "direct/b.cpp": '#include "core/a.hpp"\n',
                       "examples/e/main.cpp": '#include "studies/solve.hpp"\n#include "e.hpp"\n'})
    assert run(ok).returncode == 0

    cases = {
        "src/core/a.hpp": ('#include "direct/collocation.hpp"\n', "base may not depend on direct"),
        "shooting/s.cpp": ('#include "direct/nlp.hpp"\n', "shooting may not depend on direct"),
        "direct/d.cpp": ('#include "nlp.hpp"\n', "does not name a layer's folder"),
        "problems/p.hpp": ('#include "cli/commands.hpp"\n', "problems may not depend on cli"),
        "examples/e/main.cpp": ('#include "cli/commands.hpp"\n', "examples may not depend on cli"),
    }
    for rel, (text, message) in cases.items():
        result = run(scratch_tree({rel: text}))
        assert result.returncode == 1, (rel, result.stdout)
        assert message in result.stdout, (rel, result.stdout)
    print("check_layers_test: passed")


if __name__ == "__main__":
    main()
