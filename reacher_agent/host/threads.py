"""How many threads torch computes with, when the CPU is shared.

torch's OpenMP threads spin while they wait for each other. When another process computes on
the same cores (a second run, the other trials of a sweep, a neighbour container), one of them
waits for a core it does not get, and a DDPG update that takes 5 ms alone takes 25-80 ms. One
thread per free core avoids that: :class:`ThreadGovernor` measures, every half second, how
much of the CPUs this process may use the other processes are using (``/proc/stat`` minus
this process's own CPU time), and sets torch's thread count to the cores left free (at least
one, at most torch's default). Runs started side by side settle on sharing the cores.

The thread count does not change results where it adapts: where MKL's strict mode holds
(:mod:`reacher_agent.host.cpu_paths`: Intel CPUs with AVX2 and later), under which its
matrix products give the same bits for any number of threads (and for any batch size, row by
row); or, without it (AMD CPUs), where this run's updates give the same bits at every thread
count the run may use, which :func:`update_repeats` measures at the start. MKL splits a
product's sum across threads (which changes its bits) by its shape: on an AMD EPYC it split
none of an update's products at [128, 128] to [400, 300] across 2 threads, but it did split
the products of 2 or 3 rows, so acting, a few rows, computes on one thread and only the
updates use the free cores (:meth:`ThreadGovernor.updating`). The
other operations of an update are elementwise or too small to be split. Elsewhere (where the
measurement finds a difference, and under ``train.reproducibility: every_cpu``)
:func:`govern_threads` keeps the learner on one thread. ``tests/test_reproducibility.py``
checks that a run gives the same curve with 1 and 2 threads, or with the adaptive count.

Why not a library: no Python package adapts OpenMP thread counts to the load of other
processes; the measurement is a few lines of ``/proc``.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch

from reacher_agent.config import Config
from reacher_agent.host import cpu_paths
from reacher_agent.host.cpus import usable_cpus
from unity_env.spec import ACT_DIM, OBS_DIM

PROC_STAT = Path("/proc/stat")
TICKS = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def busy_seconds(cpus: set[int]) -> float | None:
    """CPU seconds spent busy (not idle, not waiting for I/O) on ``cpus`` since boot, by
    everyone; None where ``/proc/stat`` cannot be read."""
    try:
        lines = PROC_STAT.read_text().splitlines()
    except OSError:
        return None
    total = 0
    for line in lines:
        name, *fields = line.split()
        if not name.startswith("cpu") or name == "cpu" or int(name[3:]) not in cpus:
            continue
        user, nice, system, _idle, _iowait, irq, softirq, steal = map(int, fields[:8])
        total += user + nice + system + irq + softirq + steal
    return total / TICKS


class ThreadGovernor:
    """How many threads the updates compute on and, unless it was fixed, keeping it at the free
    cores; everything else (acting, evaluating: a few rows) computes on one thread.

    Args:
        requested: ``train.torch_threads``: a number fixes the count; 0 adapts it. A set
            ``OMP_NUM_THREADS`` (read by torch itself) also fixes it.
        interval: seconds between measurements.

    The updates run inside :meth:`updating`. Call :meth:`tick` often (:meth:`round` does, after
    each round of updates); it measures at most once per ``interval`` and changes the
    count when two measurements in a row agree. Acting stays on one thread because its products
    gain nothing from more, and because MKL without its strict mode (AMD) splits some of them
    (2 or 3 rows) across threads, which changes their bits: only the updates' products, a
    batch's rows, can then repeat for any count (:func:`update_repeats`). One switch of torch's
    count per round of updates, not two per decision: torch rebuilds a thread pool at each.
    """

    def __init__(self, requested: int = 0, interval: float = 0.5) -> None:
        self.interval = interval
        self.adaptive = requested == 0 and "OMP_NUM_THREADS" not in os.environ
        self.cpus_set = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()
        self.cpus = usable_cpus()
        self.most = max(1, min(torch.get_num_threads(), math.floor(self.cpus)))
        self._last = self._sample()
        if self._last[1] is None:
            self.adaptive = False  # no /proc/stat (not Linux): torch's default stays
        self.threads = requested or (self.most if self.adaptive else torch.get_num_threads())
        torch.set_num_threads(1)
        self._pending: int | None = None

    @contextlib.contextmanager
    def updating(self) -> Iterator[None]:
        """torch computes on :attr:`threads` threads inside, on one after."""
        torch.set_num_threads(self.threads)
        try:
            yield
        finally:
            torch.set_num_threads(1)

    @contextlib.contextmanager
    def round(self) -> Iterator[None]:
        """A round of updates: inside :meth:`updating`, then :meth:`tick` (what the composition
        root wraps each round in: ``StoreAndLearn(..., around_updates=governor.round)``)."""
        with self.updating():
            yield
        self.tick()

    def _sample(self) -> tuple[float, float | None, float]:
        return time.monotonic(), busy_seconds(self.cpus_set), time.process_time()

    def others(self) -> float | None:
        """Cores' worth used by other processes since the last measurement (None: too soon)."""
        now = time.monotonic()
        if now - self._last[0] < self.interval:
            return None
        sample = self._sample()
        (t0, busy0, own0), (t1, busy1, own1) = self._last, sample
        self._last = sample
        if busy0 is None or busy1 is None:
            return None
        return max(0.0, (busy1 - busy0) - (own1 - own0)) / (t1 - t0)

    def tick(self) -> None:
        if not self.adaptive:
            return
        others = self.others()
        if others is None:
            return
        target = max(1, min(self.most, math.floor(self.cpus - others + 0.5)))
        if target == self.threads:
            self._pending = None
        elif target == self._pending:  # seen twice in a row: act on it
            self.threads = target
            self._pending = None
        else:
            self._pending = target


def update_repeats(config: Config, counts: range) -> bool:
    """Whether an update of this run's networks gives the same bits at every thread count in
    ``counts``: the actor forward on a batch, the critic's Q of its actions forward and back,
    weight gradients and all (every product of an update, at its shapes and in its layouts;
    acting computes on one thread, :class:`ThreadGovernor`). MKL splits a product's sum across
    threads (which changes its bits), or not, by its shape and the thread count, never by the
    values, so one pass per count says it. Random inputs; the process's random generator and
    torch's thread count are left as they were."""
    from reacher_agent.ddpg.networks import Actor, Critic

    d = config.ddpg
    before = torch.get_num_threads()
    with torch.random.fork_rng(devices=[]):  # the layers' initialization draws from it
        actor = Actor(OBS_DIM, ACT_DIM, d.actor_hidden)
        critic = Critic(OBS_DIM, ACT_DIM, d.critic_hidden)
    batch = torch.randn(d.batch_size, OBS_DIM, generator=torch.Generator().manual_seed(0))
    passes = []
    try:
        for count in counts:
            torch.set_num_threads(count)
            actor.zero_grad(set_to_none=True)
            critic.zero_grad(set_to_none=True)
            q = critic(batch, actor(batch))
            q.mean().backward()
            grads = [p.grad for p in [*actor.parameters(), *critic.parameters()]]
            passes.append([q.detach(), *grads])
    finally:
        torch.set_num_threads(before)
    first, *others = passes
    return all(torch.equal(a, b) for other in others for a, b in zip(first, other, strict=True))


def govern_threads(config: Config) -> tuple[ThreadGovernor, dict[str, Any]]:
    """torch's thread count for this run, and where the run computes (its ``host`` record).

    The count adapts to the load only where that cannot change the curve: where MKL's strict
    mode makes the products the same bits for any thread count, or, without it (AMD CPUs),
    where :func:`update_repeats` finds this run's networks giving the same bits at every count
    the governor may choose. Elsewhere (larger networks on AMD; and ``every_cpu`` everywhere)
    the learner computes on one thread unless ``train.torch_threads`` fixes another count
    (``reacher_agent.host.cpu_paths``)."""
    choice = config.train.reproducibility
    host = cpu_paths.describe(choice)
    any_count = host["products_repeat_for_any_thread_count"] and choice == "machine"
    measured = False
    if choice == "machine" and not any_count:
        most = max(1, min(torch.get_num_threads(), math.floor(usable_cpus())))
        any_count = measured = most > 1 and update_repeats(config, range(1, most + 1))
        host["products_repeat_for_any_thread_count"] = any_count
        host["products_measured"] = True
    requested = config.train.torch_threads or (0 if any_count else 1)
    threads = ThreadGovernor(requested)
    host["torch_threads"] = "adaptive" if threads.adaptive else threads.threads
    where = (f"{host['cpu_model'] or 'this CPU'}: MKL {host['mkl_branch']}, "
             f"torch {host['torch_cpu_capability']}")  # fmt: skip
    if choice == "every_cpu":
        promise = (
            "the curve repeats on every x86-64 CPU with AVX2 (train.reproducibility every_cpu)"
        )
    elif measured:
        promise = (
            "MKL has no strict mode here, but this run's update, measured at the start, gives "
            "the same bits at every thread count it may use: the curve repeats on this machine "
            "for any thread count and load"
        )
    elif any_count:
        promise = "the curve repeats on this machine for any thread count and load"
    elif config.train.torch_threads:
        promise = (
            f"MKL has no strict mode here, so the curve repeats on this machine with "
            f"{threads.threads} threads only"
        )
    else:
        promise = (
            "MKL has no strict mode here, so the learner computes on one thread and "
            "the curve repeats on this machine (train.torch_threads fixes another count)"
        )
    host["message"] = f"computing on {where}; {promise}"
    return threads, host
