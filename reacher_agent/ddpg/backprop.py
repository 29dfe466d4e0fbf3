"""The gradients of the learner's losses, written out rather than recorded by autograd.

The networks are :func:`reacher_agent.ddpg.networks.mlp`'s: ``Linear``, ``ReLU``, ...,
``Linear``. :func:`forward` runs one and keeps each layer's output; :func:`backward` takes the
gradient at its output back through it, layer by layer:

    grad_weight = grad.T @ input     grad_bias = grad.sum(0)     grad_input = grad @ weight

and through each ReLU (the gradient passes where the layer's output is positive).

Why not ``loss.backward()``: autograd records a graph of every operation in each update and
walks it back, a bookkeeping cost that matters for networks this small (its share of an update
and of a learning episode: docs/benchmarks, "The update"). What is written here is only the walk,
not new arithmetic: every product and element-wise step is the kernel autograd's own backward
formulas call (``addmm``'s, and ``threshold_backward``, ``tanh_backward``,
``mse_loss_backward``), on tensors of the same shapes and layouts, so the gradients are
autograd's bit for bit (tests/test_backprop.py compares them on random networks, and whole
updates of DDPG and TD3).
"""

from __future__ import annotations

import torch
from torch import nn

_MEAN = 1  # torch's Reduction::Mean, as mse_loss_backward takes it
_ONE = torch.ones(())  # d loss / d loss, the seed autograd's backward starts from


def check_mlp(net: nn.Sequential) -> None:
    """Refuses a network that is not ``Linear, ReLU, ..., Linear``: the walk below is written
    for that shape alone, and would silently skip (or misread) any other layer."""
    kinds = [type(m) for m in net]
    if not (len(kinds) % 2 == 1 and all(k is nn.Linear for k in kinds[::2])
            and all(k is nn.ReLU for k in kinds[1::2])):  # fmt: skip
        names = ", ".join(k.__name__ for k in kinds)
        raise ValueError(
            f"the learner's hand-written gradients need Linear, ReLU, ..., Linear networks "
            f"(reacher_agent.ddpg.networks.mlp); this one is {names}"
        )


def linears(net: nn.Sequential) -> list[nn.Linear]:
    """``net``'s Linear layers (``net`` passed :func:`check_mlp` when the learner was built)."""
    return [m for m in net if isinstance(m, nn.Linear)]


def forward(net: nn.Sequential, x: torch.Tensor) -> list[torch.Tensor]:
    """``x``, then the output of each layer of ``net`` (after its ReLU); the last is the
    network's output. The products are ``nn.Linear``'s own (``addmm(bias, x, weight.T)``)."""
    layers = linears(net)
    outputs = [x]
    for i, layer in enumerate(layers):
        y = torch.addmm(layer.bias, outputs[-1], layer.weight.t())
        outputs.append(y.relu_() if i < len(layers) - 1 else y)  # ReLU between layers only
    return outputs


def backward(
    net: nn.Sequential,
    outputs: list[torch.Tensor],
    grad: torch.Tensor,
    weights: bool = True,
    inputs: bool = False,
) -> torch.Tensor | None:
    """Takes ``grad`` (``[batch, out]``, at the output of ``forward(net, x)``, whose ``outputs``
    these are) back through ``net``. With ``weights``, each layer's weight and bias gradients
    go into their ``.grad`` (fresh tensors, as a first ``loss.backward()`` leaves them); with
    ``inputs``, it returns the gradient at ``x`` (else ``None``)."""
    layers = linears(net)
    for i in reversed(range(len(layers))):
        if i < len(layers) - 1:  # through the ReLU after this layer
            grad = torch.ops.aten.threshold_backward(grad, outputs[i + 1], 0)
        if weights:
            layers[i].weight.grad = grad.t().mm(outputs[i])
            layers[i].bias.grad = grad.sum(0)
        if i > 0 or inputs:
            grad = grad.mm(layers[i].weight)
    return grad if inputs else None


def mse_grad(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """``d mse_loss(prediction, target) / d prediction`` for ``[batch]`` predictions, as the
    ``[batch, 1]`` gradient at a network's single output."""
    return torch.ops.aten.mse_loss_backward(_ONE, prediction, target, _MEAN).unsqueeze(-1)


def mse_loss(prediction: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``mse_loss(prediction, target)`` and its gradient at the network's output (one place
    for both: a change of loss is one edit)."""
    return nn.functional.mse_loss(prediction, target), mse_grad(prediction, target)


def negative_mean(values: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``-values.mean()`` and its gradient at the network's output."""
    return -values.mean(), negative_mean_grad(values)


def negative_mean_grad(values: torch.Tensor) -> torch.Tensor:
    """``d (-values.mean()) / d values`` for ``[batch]`` values, as the ``[batch, 1]`` gradient
    at a network's single output: ``-1 / batch`` everywhere."""
    return torch.full((len(values), 1), -1.0 / len(values), device=values.device)


def tanh_grad(grad: torch.Tensor, output: torch.Tensor) -> torch.Tensor:
    """The gradient before ``output = tanh(z)``, given ``grad`` after it."""
    return torch.ops.aten.tanh_backward(grad, output)
