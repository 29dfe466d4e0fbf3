#!/usr/bin/env bash
# The same curve on every CPU, checked on one: scripts/cpu_paths_probe.py on this CPU and, under
# qemu-user, on an emulated AMD EPYC Rome (Zen 2: AVX2, FMA) and an emulated Intel Haswell
# (AVX2, FMA, no AVX-512). MKL chooses its code by the CPU's vendor (cpuid), which qemu
# emulates, so an Intel host sees what MKL does on AMD.
#
# - every_cpu: the three lines must show the same hashes;
# - machine (each CPU's fastest paths): they differ;
# - the code paths of 2026-12-16 (MKL_CBWR=AVX2,STRICT, torch's AVX2 kernels): the same on the
#   two Intel CPUs, not on AMD (MKL takes no Intel branch there);
# - with --golden, the golden-curve test (tests/test_reproducibility.py) runs reacher-train on each
#   emulated CPU too (about 10-20 minutes each).
#
#   scripts/cpu_paths_check.sh [--golden] [ddpg|td3]      # 1-3 minutes per emulated probe
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
golden=false
if [ "${1:-}" = "--golden" ]; then golden=true; shift; fi
algorithm=${1:-ddpg}
command -v qemu-x86_64 >/dev/null || apt-get install -y -q qemu-user >/dev/null
quiet() { "$@" 2> >(grep -v "TCG doesn't support" >&2); }
probe() {  # probe CHOICE [ENV=VALUE ...]
  local choice=$1; shift
  printf '%-24s' "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | cut -c2-24)"
  env "$@" "$PY" scripts/cpu_paths_probe.py "$algorithm" "$choice"
  for cpu in EPYC-Rome Haswell; do
    printf '%-24s' "emulated $cpu"
    quiet env "$@" qemu-x86_64 -cpu "$cpu" "$PY" scripts/cpu_paths_probe.py "$algorithm" "$choice"
  done
}
echo "== every_cpu: the same hashes on every CPU"
probe every_cpu
echo "== machine: each CPU's fastest paths"
probe machine
echo "== 2026-12-16's paths (MKL_CBWR=AVX2,STRICT ATEN_CPU_CAPABILITY=avx2)"
probe machine MKL_CBWR=AVX2,STRICT ATEN_CPU_CAPABILITY=avx2
if $golden; then
  for cpu in EPYC-Rome Haswell; do
    echo "== the golden-curve test on an emulated $cpu"
    quiet env REACHER_TEST_LAUNCHER="qemu-x86_64 -cpu $cpu" "$PY" -m pytest -n 0 -q \
      -p no:cacheprovider tests/test_reproducibility.py -k same_seed_gives_the_recorded_curve
  done
fi
