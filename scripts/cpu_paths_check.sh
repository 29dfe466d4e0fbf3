#!/usr/bin/env bash
# The same curve on every CPU: scripts/cpu_paths_probe.py here, then on an emulated AVX2 CPU
# without AVX-512 (qemu-user's Haswell: TCG emulates AVX2 and FMA, not AVX-512), both with the
# code paths reacher_agent fixes. The two lines must show the same hashes. Then the same with
# MKL's best path on each CPU (MKL_CBWR=AUTO,STRICT), which differ.
#
#   scripts/cpu_paths_check.sh [ddpg|td3]      # about 6 minutes per emulated run
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
command -v qemu-x86_64 >/dev/null || apt-get install -y -q qemu-user >/dev/null
emulated() { qemu-x86_64 -cpu Haswell "$PY" "$@" 2> >(grep -v "TCG doesn't support" >&2); }
grep -m1 "model name" /proc/cpuinfo
echo "== the fixed paths: this CPU, then the emulated Haswell"
"$PY" scripts/cpu_paths_probe.py "$@"
emulated scripts/cpu_paths_probe.py "$@"
echo "== each CPU's best paths: this CPU, then the emulated Haswell"
MKL_CBWR=AUTO,STRICT "$PY" scripts/cpu_paths_probe.py "$@"
MKL_CBWR=AUTO,STRICT emulated scripts/cpu_paths_probe.py "$@"
