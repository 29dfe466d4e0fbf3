"""Candidate parameters: what a round compares (:class:`Snapshot`), copies and mixtures of
``name -> tensor`` dicts, and the mixing weight. Knows no network class."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol

import numpy as np
import torch

Params = dict[str, torch.Tensor]


class Snapshot(Protocol):
    """What a profiling round compares and loads back (the learner's:
    :class:`reacher_agent.ddpg.profiled.Profiled`). The profiler copies, mixes and checkpoints
    it, and knows nothing more of it."""

    def copy(self) -> Snapshot: ...
    def mixed(self, old: Snapshot, lam: float) -> Snapshot: ...  # lam * self + (1 - lam) * old
    def state_dict(self) -> dict[str, Any]: ...


VARIANT_CANDIDATES: dict[str, tuple[str, ...]] = {
    "vanilla": (),
    "lookback": ("old", "new"),
    "mixup": ("old", "mix"),
    "three_points": ("old", "new", "mix"),
}


def snapshot(params: Mapping[str, torch.Tensor]) -> Params:
    """A detached copy: changing the source later leaves it as it is.

    (The authors' script kept ``state_dict()`` without copying; those tensors share storage with
    the live network, so "old" silently became "new".)
    """
    return {name: tensor.detach().clone() for name, tensor in params.items()}


def mix(new: Mapping[str, torch.Tensor], old: Mapping[str, torch.Tensor], lam: float) -> Params:
    """``lam * new + (1 - lam) * old``, tensor by tensor (integer buffers are taken from new)."""
    if new.keys() != old.keys():
        raise ValueError("cannot mix parameters of different networks")
    mixed: Params = {}
    for name, n in new.items():
        o = old[name]
        if n.shape != o.shape:
            raise ValueError(f"cannot mix {name!r}: shapes {tuple(n.shape)} and {tuple(o.shape)}")
        mixed[name] = torch.lerp(o, n, lam) if n.is_floating_point() else n.clone()
    return mixed


class MixLambda(NamedTuple):
    """The mixing weight: ``fixed``, or drawn from Beta(alpha, beta) and clipped to ``clip``."""

    fixed: float | None = None
    alpha: float = 2.0
    beta: float = 2.0
    clip: tuple[float, float] = (0.0, 1.0)

    def draw(self, rng: np.random.Generator) -> float:
        if self.fixed is not None:
            return float(self.fixed)
        return float(np.clip(rng.beta(self.alpha, self.beta), *self.clip))
