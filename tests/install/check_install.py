#!/usr/bin/python3
"""The installed package, as a user gets it: install the build into a fresh
prefix, check its layout and its version, build examples/dubins_obstacles
against it alone (find_package(statlin), statlin::statlin) and run it; the
example's own checks (re-integration, Monte Carlo, continuation) decide.

  check_install.py --cmake CMAKE --source-dir SRC --build-dir BUILD
                   [--cxx CXX] [--launcher LAUNCHER] [--generator G]

Everything is written under BUILD/install-test/, removed first. Exit 0 when
every check passes, 1 with a one-line reason otherwise, 2 for bad arguments.
"""
import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path


class Failed(Exception):
    pass


def run(cmd, cwd=None, expect_ok=True, quiet=False):
    """Runs cmd; returns (returncode, stdout, stderr). Raises Failed when
    expect_ok and the command fails (its output printed first)."""
    print("+ " + " ".join(shlex.quote(str(c)) for c in cmd), flush=True)
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True)
    if not quiet or (expect_ok and p.returncode != 0):
        sys.stdout.write(p.stdout)
        sys.stdout.write(p.stderr)
    if expect_ok and p.returncode != 0:
        raise Failed(f"{Path(str(cmd[0])).name} exited with {p.returncode}: "
                     + " ".join(str(c) for c in cmd[1:4]) + " ...")
    return p.returncode, p.stdout, p.stderr


def check_layout(prefix):
    expected = [
        "include/statlin/studies/solve.hpp",
        "include/statlin/problems/registry.hpp",
        "include/statlin/ocp/ocp.hpp",
        "include/statlin/core/version.hpp",  # generated in the build tree
        "include/statlin/direct/collocation.hpp",
        "include/statlin/shooting/indirect_solver.hpp",
        "include/statlin/continuation/continuation.hpp",
        "lib/cmake/statlin/statlinConfig.cmake",
        "lib/cmake/statlin/statlinConfigVersion.cmake",
        "lib/cmake/statlin/statlinTargets.cmake",
        "lib/cmake/statlin/statlinDependencies.cmake",
        "share/statlin/configs/noisy_unicycle.toml",
        "bin/statlin",
    ]
    libdir = next((d for d in ("lib", "lib64") if (prefix / d / "libstatlin_core.a").exists()), None)
    if libdir is None:
        raise Failed(f"{prefix}: no lib/libstatlin_core.a")
    for lib in ("problems", "direct", "shooting", "continuation", "studies"):
        expected.append(f"{libdir}/libstatlin_{lib}.a")
    missing = [e for e in expected if not (prefix / e).exists()]
    if missing:
        raise Failed(f"the install lacks {', '.join(missing)}")
    # The installed headers are self-contained: every include of one names a
    # header that is installed too, or a system / dependency header.
    include = prefix / "include" / "statlin"
    folders = {p.name for p in include.iterdir() if p.is_dir()}
    for header in include.rglob("*.hpp"):
        for line in header.read_text().splitlines():
            line = line.strip()
            if line.startswith('#include "'):
                name = line.split('"')[1]
                if name.split("/")[0] in folders and not (include / name).exists():
                    raise Failed(f"{header.relative_to(prefix)} includes {name}, not installed")


def check_version(args, work, prefix):
    """find_package(statlin 0.1) works and sets statlin_VERSION; 9.0 fails."""
    project = work / "version-project"
    project.mkdir(parents=True)
    (project / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.20)\n"
        "project(statlin_version_check LANGUAGES CXX)\n"
        "find_package(statlin ${WANT} REQUIRED)\n"
        "# Again: the dependencies' targets (statlin::SUNDIALS, PkgConfig::STATLIN_IPOPT)\n"
        "# are not created twice.\n"
        "find_package(statlin ${WANT} REQUIRED)\n"
        'message(STATUS "statlin_VERSION=${statlin_VERSION}")\n'
        "if(NOT TARGET statlin::statlin OR NOT TARGET statlin::cli)\n"
        '  message(FATAL_ERROR "no statlin::statlin or statlin::cli")\n'
        "endif()\n")
    common = [f"-DCMAKE_PREFIX_PATH={prefix}", "-DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF"]
    if args.cxx:
        common.append(f"-DCMAKE_CXX_COMPILER={args.cxx}")
    _, out, _ = run([args.cmake, "-S", project, "-B", work / "version-0.1", "-DWANT=0.1"] + common,
                    quiet=True)
    if "statlin_VERSION=0.1" not in out:
        raise Failed("find_package(statlin 0.1) does not set statlin_VERSION to 0.1")
    rc, out, err = run([args.cmake, "-S", project, "-B", work / "version-9.0", "-DWANT=9.0"] + common,
                       expect_ok=False, quiet=True)
    if rc == 0:
        raise Failed("find_package(statlin 9.0 REQUIRED) succeeded against statlin 0.1")
    if "compatible with requested version" not in err:
        raise Failed("find_package(statlin 9.0) failed for another reason than the version: "
                     + " ".join(err.split())[:200])
    print("find_package(statlin 0.1): found 0.1; find_package(statlin 9.0): refused", flush=True)


def check_compile_commands(example_build, source_dir, build_dir, work):
    """No include path of the example's compile points into statlin's source
    tree (but the example's own folder) or into its build tree (but
    install-test/): the headers come from the install."""
    commands = json.loads((example_build / "compile_commands.json").read_text())
    if not commands:
        raise Failed("compile_commands.json of the example is empty")
    own = (source_dir / "examples").resolve()
    for c in commands:
        words = shlex.split(c["command"]) if "command" in c else c["arguments"]
        for i, w in enumerate(words):
            path = None
            for flag in ("-I", "-isystem", "-iquote", "-idirafter"):
                if w == flag and i + 1 < len(words):
                    path = words[i + 1]
                elif w.startswith(flag) and len(w) > len(flag) and flag == "-I":
                    path = w[2:]
            if path is None:
                continue
            p = Path(path).resolve()
            inside_build = p == build_dir or build_dir in p.parents
            if inside_build and not (p == work or work in p.parents):
                raise Failed(f"the example compiles with the build tree's {p} on its include path")
            inside_source = p == source_dir or source_dir in p.parents
            if inside_source and not (p == own or own in p.parents or inside_build):
                raise Failed(f"the example compiles with the source tree's {p} on its include path")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cmake", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--build-dir", required=True)
    parser.add_argument("--cxx", default="")
    parser.add_argument("--launcher", default="")
    parser.add_argument("--generator", default="")
    try:
        args = parser.parse_args()
    except SystemExit as e:
        return 2 if e.code else 0
    source_dir = Path(args.source_dir).resolve()
    build_dir = Path(args.build_dir).resolve()
    work = build_dir / "install-test"
    prefix = work / "prefix"
    start = time.monotonic()
    try:
        if work.exists():
            shutil.rmtree(work)
        work.mkdir(parents=True)
        run([args.cmake, "--install", build_dir, "--prefix", prefix], quiet=True)
        check_layout(prefix)
        _, out, _ = run([prefix / "bin" / "statlin", "problems"], quiet=True)
        if "noisy_unicycle" not in out:
            raise Failed("the installed statlin does not list the built-in problems")
        check_version(args, work, prefix)

        example_build = work / "example"
        configure = [args.cmake, "-S", source_dir / "examples" / "dubins_obstacles",
                     "-B", example_build, f"-DCMAKE_PREFIX_PATH={prefix}",
                     "-DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF", "-DCMAKE_BUILD_TYPE=Release"]
        if args.cxx:
            configure.append(f"-DCMAKE_CXX_COMPILER={args.cxx}")
        if args.launcher:
            configure.append(f"-DCMAKE_CXX_COMPILER_LAUNCHER={args.launcher}")
        if args.generator:
            configure += ["-G", args.generator]
        run(configure, quiet=True)
        cache = (example_build / "CMakeCache.txt").read_text()
        wanted = f"statlin_DIR:PATH={prefix}/"
        if wanted not in cache:
            line = next((l for l in cache.splitlines() if l.startswith("statlin_DIR")), "none")
            raise Failed(f"the example found statlin elsewhere than the install ({line})")
        check_compile_commands(example_build, source_dir, build_dir, work)
        t = time.monotonic()
        run([args.cmake, "--build", example_build, "-j", "2"], quiet=True)
        print(f"example built in {time.monotonic() - t:.1f} s", flush=True)

        program = example_build / "dubins_obstacles"
        rc, _, err = run([program], expect_ok=False, quiet=True)
        if rc != 2 or len(err.strip().splitlines()) != 1:
            raise Failed(f"the example without OUT_DIR exits with {rc} (expected 2 and one line)")
        rc, _, err = run([program, work / "bad", "--set", "p=1.5"], expect_ok=False, quiet=True)
        if rc != 2 or "'p'" not in err:
            raise Failed(f"the example with p = 1.5 exits with {rc} (expected 2, naming p): {err.strip()}")
        t = time.monotonic()
        run([program, work / "out"])
        print(f"example ran in {time.monotonic() - t:.1f} s", flush=True)
        summary = json.loads((work / "out" / "summary.json").read_text())
        if not summary.get("continuation", {}).get("completed"):
            raise Failed("summary.json does not record a completed continuation")
    except Failed as e:
        print(f"check_install: {e}", file=sys.stderr)
        return 1
    print(f"check_install: passed in {time.monotonic() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
