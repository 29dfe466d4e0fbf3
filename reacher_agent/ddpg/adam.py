"""Adam as ``torch.optim.Adam(fused=True)`` computes it, without ``torch.optim``'s wrapper.

Why this exists rather than ``torch.optim.Adam``: an ``Optimizer`` imports ``torch._dynamo`` the
first time it is built or stepped (1-2 s on every run's way to its first decision, as long as
importing torch itself), and wraps each step in dynamo and grad-mode bookkeeping (about 0.2 ms
of Python a step, two steps an update). The arithmetic is not rewritten: :meth:`FusedAdam.step`
calls the kernel torch's fused Adam calls (``torch._fused_adam_``), with the arguments it
passes, on state kept as it keeps it (a float32 step count, ``exp_avg`` and ``exp_avg_sq`` per
parameter, created at the first step), so the updates are the same bits (tests/test_adam.py
compares the two). :meth:`state_dict` has ``torch.optim.Adam``'s format, so checkpoints written
with either load into the other.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import torch

_MOMENTS = ("step", "exp_avg", "exp_avg_sq")  # a parameter's state, as torch.optim.Adam keeps it


def _zero_state(p: torch.nn.Parameter) -> dict[str, torch.Tensor]:
    """The state a parameter's first step starts from (a float32 step count, as torch's)."""
    return {
        "step": torch.zeros((), dtype=torch.float32, device=p.device),
        "exp_avg": torch.zeros_like(p, memory_format=torch.preserve_format),
        "exp_avg_sq": torch.zeros_like(p, memory_format=torch.preserve_format),
    }


class FusedAdam:
    """Adam (no weight decay, no AMSGrad) over ``params``, by torch's fused kernel. Each step
    updates every parameter: each must have its gradient (the learner's networks do; unlike
    ``torch.optim``, a parameter without one is not skipped)."""

    def __init__(
        self,
        params: Iterable[torch.nn.Parameter],
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.params = list(params)
        self.lr, self.betas, self.eps = lr, betas, eps
        # by parameter index, as torch.optim.Adam's state_dict numbers them; empty until the
        # first step (as there)
        self.state: dict[int, dict[str, torch.Tensor]] = {}

    def zero_grad(self) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        if not self.state:
            self.state = {i: _zero_state(p) for i, p in enumerate(self.params)}
        states = [self.state[i] for i in range(len(self.params))]
        steps = [s["step"] for s in states]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(
            self.params,
            [p.grad for p in self.params],
            [s["exp_avg"] for s in states],
            [s["exp_avg_sq"] for s in states],
            [],
            steps,
            amsgrad=False,
            lr=self.lr,
            beta1=self.betas[0],
            beta2=self.betas[1],
            weight_decay=0.0,
            eps=self.eps,
            maximize=False,
            grad_scale=None,
            found_inf=None,
        )

    def moments(self) -> dict[str, torch.Tensor]:
        """The state a step carries on: ``"<parameter index>.step"``, ``.exp_avg`` and
        ``.exp_avg_sq`` (live tensors, as :meth:`state_dict` hands them out); before the first
        step, the zeros that step would start from."""
        out = {}
        for i, p in enumerate(self.params):
            state = self.state.get(i) or _zero_state(p)
            out |= {f"{i}.{key}": tensor for key, tensor in state.items()}
        return out

    def load_moments(self, moments: dict[str, torch.Tensor]) -> None:
        """Go on from :meth:`moments`' state (copied: later steps leave ``moments`` alone)."""
        expected = {f"{i}.{key}" for i in range(len(self.params)) for key in _MOMENTS}
        if moments.keys() != expected:
            raise ValueError(
                f"the moments hold {sorted(moments)[:3]}..., this optimizer needs "
                f"{len(self.params)} parameters' step, exp_avg and exp_avg_sq"
            )
        for i, p in enumerate(self.params):
            if moments[f"{i}.exp_avg"].shape != p.shape:
                raise ValueError(
                    f"the moments of parameter {i} do not fit its shape {list(p.shape)}"
                )
        self.state = {
            i: {key: moments[f"{i}.{key}"].detach().clone() for key in _MOMENTS}
            for i in range(len(self.params))
        }

    def state_dict(self) -> dict[str, Any]:
        """``torch.optim.Adam(fused=True)``'s state dict (live tensors, as there)."""
        group = {
            "lr": self.lr, "betas": self.betas, "eps": self.eps, "weight_decay": 0.0,
            "amsgrad": False, "maximize": False, "foreach": None, "capturable": False,
            "differentiable": False, "fused": True, "decoupled_weight_decay": False,
            "params": list(range(len(self.params))),
        }  # fmt: skip
        return {"state": dict(self.state), "param_groups": [group]}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Load :meth:`state_dict`'s or ``torch.optim.Adam``'s; its learning rate, betas and
        eps are taken too, as ``torch.optim`` takes them."""
        (group,) = state_dict["param_groups"]
        if len(group["params"]) != len(self.params):
            raise ValueError(
                f"the optimizer state holds {len(group['params'])} parameters, "
                f"this optimizer has {len(self.params)}"
            )
        state = {}
        for i, saved in state_dict["state"].items():
            p = self.params[int(i)]
            if saved["exp_avg"].shape != p.shape:
                raise ValueError(
                    f"the optimizer state of parameter {i} has shape "
                    f"{list(saved['exp_avg'].shape)}, the parameter {list(p.shape)}"
                )
            state[int(i)] = {
                "step": saved["step"].to(dtype=torch.float32, device=p.device, copy=True),
                "exp_avg": saved["exp_avg"].to(dtype=p.dtype, device=p.device, copy=True),
                "exp_avg_sq": saved["exp_avg_sq"].to(dtype=p.dtype, device=p.device, copy=True),
            }
        if state and len(state) != len(self.params):
            raise ValueError(
                f"the optimizer state holds moments for {len(state)} of "
                f"{len(self.params)} parameters"
            )
        self.lr, self.betas, self.eps = group["lr"], tuple(group["betas"]), group["eps"]
        self.state = state
