"""What the MPI test scripts (tests/mpi/check_mpi.py, tests/sweep/check_sweep.py)
share: the environment mpirun needs here, and running a command that must exit
with a given code."""
import os
import subprocess
import sys


def mpi_env():
    env = dict(os.environ)
    # mpirun refuses root without these (CI runs as root); a container may
    # forbid the cross-memory attach of the shared-memory transport.
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    return env


def run(cmd, expect=0):
    """Runs cmd; exits the script with its output unless it exited `expect` (None: any)."""
    p = subprocess.run(cmd, capture_output=True, text=True, env=mpi_env())
    if expect is not None and p.returncode != expect:
        sys.exit(f"FAIL: {' '.join(cmd)} exited {p.returncode}, expected {expect}\n"
                 f"{p.stdout}\n{p.stderr}")
    return p
