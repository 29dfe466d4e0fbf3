"""What reward profiling compares and loads back, as one value: :class:`Profiled`.

The learner hands it out (:meth:`~reacher_agent.ddpg.learner.Learner.profiled`) and loads it
back (:meth:`~reacher_agent.ddpg.learner.Learner.load_profiled`); the profiler copies, mixes and
checkpoints it without knowing what it holds (:class:`reacher_agent.consensus.Snapshot`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from reacher_agent.consensus.candidates import mix, snapshot

Tensors = dict[str, torch.Tensor]  # a module's state_dict, or an optimizer's moments


@dataclass(frozen=True)
class Profiled:
    """The learner state a profiling round compares and loads back: the actor's parameters;
    with scope ``actor_critic`` the critics' too; with restore ``full`` each of those networks'
    target and its Adam moments (and step count), the state that went on with them. What it
    does not hold (``None``) goes on as it is when it is loaded. Its tensors are its own."""

    actor: Tensors
    critics: Tensors | None = None
    target_actor: Tensors | None = None
    target_critics: Tensors | None = None
    actor_moments: Tensors | None = None
    critic_moments: Tensors | None = None

    def copy(self) -> Profiled:
        """A detached copy: changing the learner later leaves it as it is."""
        return Profiled(**{name: _each(part, snapshot) for name, part in self._parts()})

    def mixed(self, old: Profiled, lam: float) -> Profiled:
        """``lam * self + (1 - lam) * old``, part by part (the targets and moments too)."""
        if self.state_dict().keys() != old.state_dict().keys():
            raise ValueError("cannot mix profiled states of different scopes or restores")
        theirs = dict(old._parts())
        return Profiled(**{name: None if part is None else mix(part, theirs[name], lam)
                           for name, part in self._parts()})  # fmt: skip

    def state_dict(self) -> dict[str, Tensors]:
        """The parts it holds, for a checkpoint (tensors and plain dicts only)."""
        return {name: part for name, part in self._parts() if part is not None}

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> Profiled:
        return cls(**state)

    def _parts(self) -> list[tuple[str, Tensors | None]]:
        return list(vars(self).items())  # the fields, in their order


def _each(part: Tensors | None, copy) -> Tensors | None:
    return None if part is None else copy(part)
