#!/usr/bin/env bash
# Installs every Debian 12 package Kestrel builds, tests and benchmarks with.
# Run as root on a fresh machine; safe to run again.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev                      # dense linear algebra (MPL-2)
  libopenblas-dev liblapack-dev liblapacke-dev gfortran  # BLAS/LAPACK kernels
  libsuitesparse-dev                 # sparse factorizations (KLU, CHOLMOD, ...)
  libarpack2-dev                     # Arnoldi eigenvalues (large closed-loop certificate, BSD-3)
  libnlopt-dev libnlopt-cxx-dev      # weight-fit polishing
  coinor-libipopt-dev                # weight-fit convex start
  libmatio-dev                       # MATLAB .mat files
  zlib1g-dev                         # checking compressed .mat variables before matio reads them
  nlohmann-json3-dev                 # JSON
  libyaml-cpp-dev libtomlplusplus-dev  # YAML / TOML configuration files
  libcli11-dev                       # command-line parsing
  libopenmpi-dev openmpi-bin         # campaigns across MPI ranks (mpirun; optional)
  gnuplot-nox                        # the plots of kestrel design's report (SVG)
  libgtest-dev libgmock-dev          # unit tests
  libbenchmark-dev                   # benchmarks
  libslicot-dev                      # reference only: tests and benchmarks (GPL-2+ in Debian)
  pybind11-dev python3-dev python3-numpy  # the Python module (python/, docs/python.md)
  python3-pytest python3-scipy       # its tests (SciPy: the Riccati cross-check)
  clang libclang-rt-14-dev           # libFuzzer targets (optional)
  clang-tidy                         # the static checks of .clang-tidy (scripts/clang-tidy.sh)
  chromium libpng-dev                # the report as a reader sees it: headless screenshot, decoded
)

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps.sh: must run as root (apt-get)" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${packages[@]}"
