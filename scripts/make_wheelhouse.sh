#!/usr/bin/env bash
# Every wheel the image needs, pinned by constraints.txt, into ./wheelhouse: the package itself
# and its dependencies (torch as the CPU build), and its build backend. Build the image with
# --build-arg WHEELHOUSE=wheelhouse to install from it with --no-index (air-gapped hosts).
#
#   scripts/make_wheelhouse.sh [PYTHON]     # PYTHON: a Python 3.11 with pip (default python3.11)
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${1:-python3.11}
rm -rf wheelhouse
# Where a CPU build of torch is not the default (PyPI's Linux wheel is the CUDA one), point
# PIP_EXTRA_INDEX_URL at https://download.pytorch.org/whl/cpu.
"$PYTHON" -m pip wheel --quiet -w wheelhouse -c constraints.txt .
# the build backend too: the image builds the package from source with --no-index
"$PYTHON" -m pip download --quiet -d wheelhouse -c constraints.txt hatchling
echo "wheelhouse: $(ls wheelhouse | wc -l) wheels, $(du -sh wheelhouse | cut -f1)"
