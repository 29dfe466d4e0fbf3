"""Which code paths the CPU computes with, and how far a curve repeats (``train.reproducibility``).

The learner's time goes to matrix products (MKL, inside torch) and torch's own vectorized
kernels (activations, Adam). Both choose their code by the CPU they find, so two CPUs can give
two curves for one seed; and MKL's products can give other bits for another thread count or
batch size unless its strict mode holds. Two choices:

- ``machine`` (default): each CPU's fastest paths (MKL's best branch, ``MKL_CBWR=AUTO,STRICT``;
  torch's best kernels). The same seed and config give the same curve on the same machine, for
  any load, a resumed run included. Where MKL's strict mode holds (Intel CPUs with AVX2 or
  later: MKL's documentation) the thread count adapts to the load without changing the curve;
  elsewhere (AMD CPUs, where MKL takes no Intel branch and so has no strict mode) whether a
  product repeats at another thread count depends on its shape: a run measures its own update
  at each count it may use (:func:`reacher_agent.host.threads.update_repeats`) and adapts
  where all of them repeat; where one does not, the updates compute on one thread unless
  ``train.torch_threads`` fixes another count.
- ``every_cpu``: the same curve on every x86-64 CPU with AVX2 and FMA, Intel or AMD: MKL's
  ``COMPATIBLE`` branch (the one branch MKL runs the same on every vendor) and torch's AVX2
  kernels, on one thread (the compatible branch repeats only at a fixed count). It is slower
  (docs/benchmarks, "Code paths"); the golden-curve test and studies that pair runs from
  different machines use it.

Both are process-wide settings that must be made before torch loads, so they belong to the
program that runs, not to the library: the console scripts call :func:`choose` once their
configuration is read, the benchmarks and the test suite at their start. Importing
``reacher_agent`` sets nothing. :func:`describe` says what a process got (each run records it).

Why by hand: MKL's own query functions (``mkl_cbwr_get``) are not exposed by torch; they are
exported from ``libtorch_cpu.so`` under MKL's internal names, which :func:`mkl_branch` calls
with ``ctypes`` (None where the symbols are absent: another BLAS, another torch build).
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path
from typing import Any, Literal, NamedTuple

Reproducibility = Literal["machine", "every_cpu"]
CHOICES: tuple[Reproducibility, ...] = ("machine", "every_cpu")

# what each choice sets before torch loads (None: left to the library)
SETTINGS: dict[str, dict[str, str | None]] = {
    "machine": {"MKL_CBWR": "AUTO,STRICT", "ATEN_CPU_CAPABILITY": None},
    "every_cpu": {"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "avx2"},
}

# mkl_cbwr.h's named constants
_MKL_CBWR_ALL, _MKL_CBWR_STRICT, _MKL_CBWR_AUTO, _MKL_CBWR_AVX2 = -1, 0x10000, 2, 10
_BRANCHES = {1: "OFF", 2: "AUTO", 3: "COMPATIBLE", 4: "SSE2", 6: "SSSE3", 7: "SSE4_1",
             8: "SSE4_2", 9: "AVX", 10: "AVX2", 11: "AVX512_MIC", 12: "AVX512",
             13: "AVX512_MIC_E1", 14: "AVX512_E1"}  # fmt: skip
_MIC = {11, 13}  # Xeon Phi branches: not the strict mode's


def choose(reproducibility: Reproducibility) -> bool:
    """Set the code paths of ``reproducibility`` for this process and the processes it starts.
    ``every_cpu`` sets exactly its own; ``machine`` keeps an ``MKL_CBWR`` the user set (a
    branch of their choice). Only a program should call it, before torch loads; returns False
    when torch is loaded already and nothing could be set."""
    if reproducibility not in SETTINGS:
        raise ValueError(f"reproducibility must be one of {CHOICES}, got {reproducibility!r}")
    if "torch" in sys.modules:
        return False
    for name, value in SETTINGS[reproducibility].items():
        if reproducibility == "every_cpu":
            os.environ[name] = str(value)
        elif value is not None:
            os.environ.setdefault(name, value)
    return True


class MKLBranch(NamedTuple):
    """MKL's code branch as MKL reports it."""

    name: str  # COMPATIBLE, AVX2, AVX512, ...; NONE: AUTO on a CPU MKL has no branch for
    strict: bool  # strict mode asked for

    @property
    def repeats_for_any_thread_count(self) -> bool:
        """MKL's strict mode holds: products repeat bit for bit for any thread count and, row
        by row, any batch size (MKL: the AVX2 branch and later, on Intel CPUs)."""
        number = {v: k for k, v in _BRANCHES.items()}.get(self.name, 0)
        return self.strict and number >= _MKL_CBWR_AVX2 and number not in _MIC

    def __str__(self) -> str:
        return self.name + (",STRICT" if self.strict else "")


def mkl_branch() -> MKLBranch | None:
    """The branch MKL computes with in this process (torch must be loaded), or None where MKL
    cannot be asked."""
    import torch

    library = Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"
    try:
        lib = ctypes.CDLL(str(library))
        get, auto = lib.mkl_serv_cbwr_get, lib.mkl_serv_cbwr_get_auto_branch
    except (OSError, AttributeError):
        return None
    get.restype, get.argtypes, auto.restype = ctypes.c_int, [ctypes.c_int], ctypes.c_int
    setting = get(_MKL_CBWR_ALL)
    number = setting & 0xFFFF
    if number == _MKL_CBWR_AUTO:  # the branch AUTO takes on this CPU
        number = auto()
    name = "NONE" if number == _MKL_CBWR_AUTO else _BRANCHES.get(number, f"BRANCH_{number}")
    return MKLBranch(name, bool(setting & _MKL_CBWR_STRICT))


def cpu_name() -> tuple[str, str]:
    """(vendor, model name) from ``/proc/cpuinfo``; empty where it cannot be read."""
    vendor = model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "vendor_id" and not vendor:
                vendor = value.strip()
            elif key.strip() == "model name" and not model:
                model = value.strip()
    except OSError:
        pass
    return vendor, model


# the CPU flags that MKL's branch and torch's kernels are chosen by
PATH_FLAGS = ("avx2", "fma", "avx512f", "avx512_vnni", "avx512_bf16", "amx_tile", "amx_bf16")


def cpu_identity(cpuinfo: Path = Path("/proc/cpuinfo")) -> dict[str, Any]:
    """The first CPU's family, model and stepping numbers (what tells a Zen 3 from a Zen 5,
    or a Skylake from a Sapphire Rapids, where the model name says "AMD EPYC" alone) and
    which of :data:`PATH_FLAGS` it has; ``None`` for what ``/proc/cpuinfo`` does not say."""
    fields: dict[str, str] = {}
    try:
        for line in cpuinfo.read_text().splitlines():
            key, sep, value = line.partition(":")
            if not sep:
                if fields:
                    break  # the first CPU's block only
                continue
            fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass

    def number(key: str) -> int | None:
        value = fields.get(key, "")
        return int(value) if value.isdigit() else None

    flags = set(fields.get("flags", "").split())
    return {
        "cpu_family": number("cpu family"),
        "cpu_model_number": number("model"),
        "cpu_stepping": number("stepping"),
        "cpu_flags": [f for f in PATH_FLAGS if f in flags],
    }


def describe(reproducibility: Reproducibility | None = None) -> dict[str, Any]:
    """Where this process computes (torch must be loaded): the CPU, torch's CPU capability,
    MKL's branch, whether products repeat for any thread count, and the choice made."""
    import torch

    vendor, model = cpu_name()
    branch = mkl_branch()
    return {
        "cpu_vendor": vendor,
        "cpu_model": model,
        **cpu_identity(),
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "mkl_branch": None if branch is None else str(branch),
        "products_repeat_for_any_thread_count": bool(
            branch is not None and branch.repeats_for_any_thread_count
        ),
        **({"reproducibility": reproducibility} if reproducibility is not None else {}),
    }


def mismatch(reproducibility: Reproducibility) -> str | None:
    """Why this process does not compute as ``reproducibility`` asks (None: it does). Only
    ``every_cpu`` asks for particular paths; ``machine`` takes what the process has."""
    if reproducibility != "every_cpu":
        return None
    host = describe()
    wanted = SETTINGS["every_cpu"]
    got = (host["mkl_branch"], host["torch_cpu_capability"])
    if got == (wanted["MKL_CBWR"], "AVX2"):
        return None
    return (
        f"train.reproducibility is every_cpu, but this process computes with MKL branch "
        f"{got[0]} and torch's {got[1]} kernels (every_cpu: {wanted['MKL_CBWR']} and AVX2). "
        "These are fixed when torch loads: run it with reacher-train, or call "
        "reacher_agent.host.cpu_paths.choose('every_cpu') before torch is imported"
        + ("" if _has_avx2_fma() else "; this CPU has no AVX2 and FMA, which every_cpu needs")
    )


def _has_avx2_fma() -> bool:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return True  # cannot tell
    flags = next((line.split(":", 1)[1].split() for line in text.splitlines()
                  if line.startswith("flags")), [])  # fmt: skip
    return {"avx2", "fma"} <= set(flags)
