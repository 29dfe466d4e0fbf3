"""reacher-agent: decentralized multi-arm DDPG/TD3 with reward profiling for the Unity Reacher."""

import os

# The same seed gives the same curve on every Intel x86-64 CPU with AVX2 (Haswell and later,
# with or without AVX-512 or AMX), for any thread count (AMD: MKL_CBWR=COMPATIBLE, below). Set
# before torch loads; a value the user set is kept. Measured in BENCHMARKS.md ("The same curve
# on every CPU").
# - MKL_CBWR: MKL's matrix products run its AVX2 code path wherever they run ("conditional
#   numerical reproducibility"), and STRICT makes them bit for bit the same for any number of
#   threads and any batch size, row by row: the learner's thread count adapts to the load
#   (reacher_agent.threads) without changing results. AUTO,STRICT (each CPU's best path)
#   saves about a fifth of an update's time on AVX-512 hosts, with curves that only repeat on
#   the same kind of CPU; COMPATIBLE (SSE2) repeats on AMD CPUs too, at 2.4x the time.
# - ATEN_CPU_CAPABILITY: torch's own vectorized kernels (activations, reductions, Adam) take
#   their AVX2 versions on AVX-512 hosts too, so that they are the same code everywhere.
os.environ.setdefault("MKL_CBWR", "AVX2,STRICT")
os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")

__version__ = "0.1.0"
