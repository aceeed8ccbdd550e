#!/usr/bin/env bash
# Installs the Debian 12 packages statlin needs. Idempotent: packages already
# installed are skipped, and apt is not touched when nothing is missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libsundials-dev        # CVODES, KINSOL (SUNDIALS 6.4)
  libeigen3-dev          # Eigen 3.4
  libnlopt-cxx-dev       # NLopt 2.7
  libboost-dev           # Boost.Odeint (headers)
  coinor-libipopt-dev    # IPOPT (direct methods)
  libopenblas0-serial    # optimised BLAS behind IPOPT/MUMPS (serial: deterministic, no thread clash)
  libgtest-dev libgmock-dev
  libbenchmark-dev
  libcli11-dev nlohmann-json3-dev libtomlplusplus-dev
  python3-numpy python3-matplotlib
  pybind11-dev python3-dev python3-pytest   # the Python module (python/) and its tests
  libopenmpi-dev openmpi-bin                # MPI: the program's Monte Carlo on several processes (docs/cluster.md)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]} == 0)); then
  exit 0
fi

echo "install-deps: installing ${missing[*]}" >&2
sudo=""
if [[ $(id -u) -ne 0 ]]; then sudo="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
