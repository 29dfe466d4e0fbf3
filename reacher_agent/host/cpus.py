"""How many CPUs this process may use (what the thread governor weighs)."""

from __future__ import annotations

import os
from pathlib import Path


def usable_cpus() -> float:
    """The CPUs this process may run on: its affinity set, capped by a cgroup CPU quota (as
    ``docker run --cpus`` sets)."""
    cpus = float(len(os.sched_getaffinity(0))) if hasattr(os, "sched_getaffinity") else 1.0
    try:
        quota, period = Path("/sys/fs/cgroup/cpu.max").read_text().split()[:2]
        if quota != "max":
            cpus = min(cpus, int(quota) / int(period))
    except (OSError, ValueError):
        pass
    return max(cpus, 1.0)
