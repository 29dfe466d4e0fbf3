"""The hand-written backward pass: autograd's gradients bit for bit, for single networks and
for whole DDPG and TD3 updates against the same update taken by autograd."""

import numpy as np
import pytest
import torch
from helpers import OBS
from helpers import random_batch as batch
from torch import nn

from reacher_agent.config import DDPGConfig
from reacher_agent.ddpg import backprop, networks
from reacher_agent.ddpg.autograd import autograd_update
from reacher_agent.ddpg.learner import Learner
from reacher_agent.ddpg.networks import mlp


@pytest.mark.parametrize("sizes", [[7, 1], [7, 16, 1], [37, 40, 30, 1], [33, 40, 30, 20, 4]])
def test_the_gradients_are_autograds_bit_for_bit(sizes):
    torch.manual_seed(0)
    net = mlp(sizes)
    x = torch.randn(64, sizes[0], requires_grad=True)
    weight = torch.randn(64, sizes[-1])
    (net(x) * weight).sum().backward()  # d loss / d output = weight
    expected = [p.grad.clone() for p in net.parameters()]
    for p in net.parameters():
        p.grad = None
    with torch.no_grad():
        outputs = backprop.forward(net, x.detach())
        assert torch.equal(outputs[-1], net(x.detach()))
        grad_x = backprop.backward(net, outputs, weight, inputs=True)
    assert torch.equal(grad_x, x.grad)
    for p, e in zip(net.parameters(), expected, strict=True):
        assert p.grad.shape == p.shape and torch.equal(p.grad, e)


def test_without_weights_only_the_input_gradient_is_taken():
    net = mlp([5, 8, 1])
    with torch.no_grad():
        outputs = backprop.forward(net, torch.randn(4, 5))
        grad_x = backprop.backward(net, outputs, torch.ones(4, 1), weights=False, inputs=True)
        assert grad_x.shape == (4, 5)
        assert all(p.grad is None for p in net.parameters())
        assert backprop.backward(net, outputs, torch.ones(4, 1)) is None  # weights only
    assert all(p.grad.shape == p.shape for p in net.parameters())


def test_the_loss_gradients_are_autograds():
    q = torch.randn(32, requires_grad=True)
    target = torch.randn(32)
    nn.functional.mse_loss(q, target).backward()
    assert torch.equal(backprop.mse_grad(q.detach(), target), q.grad[:, None])
    q.grad = None
    (-q.mean()).backward()
    assert torch.equal(backprop.negative_mean_grad(q.detach()), q.grad[:, None])
    z = torch.randn(32, requires_grad=True)
    torch.tanh(z).backward(q.detach())
    assert torch.equal(backprop.tanh_grad(q.detach(), torch.tanh(z).detach()), z.grad)


CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device here")


@pytest.mark.parametrize("device", ["cpu", pytest.param("cuda", marks=CUDA)])
@pytest.mark.parametrize("normalization", ["fixed", "running"])
@pytest.mark.parametrize("algorithm", ["ddpg", "td3"])
def test_whole_updates_are_autograds_bit_for_bit(algorithm, normalization, device):
    """On the CPU the same bits; on CUDA within float32 rounding (cuBLAS chooses its kernels
    by heuristics, which no test here has seen)."""
    config = DDPGConfig(algorithm=algorithm, obs_normalization=normalization,
                        actor_hidden=[32, 24], critic_hidden=[32, 24])  # fmt: skip
    scale = np.full(OBS, 2.0, dtype=np.float32)
    ours, theirs = (Learner(config, OBS, 2, scale, torch.device(device), seed=0) for _ in "ab")

    def same(a, b, what):
        if device == "cpu":
            assert a == b if isinstance(a, dict) else torch.equal(a, b), what
        elif isinstance(a, dict):
            assert a.keys() == b.keys() and np.allclose(list(a.values()), list(b.values()),
                                                        rtol=1e-4, atol=1e-6), what  # fmt: skip
        else:
            torch.testing.assert_close(a, b, msg=str(what))

    for i in range(40):
        b = batch(seed=i, terminated=float(i % 7 == 0))
        if i % 3 == 1:  # an n-step batch: gamma to each window's length discounts its bootstrap
            b = b._replace(discount=(0.99 ** (1 + i % 5) * np.ones(len(b.reward))).astype("f4"))
        ours.observe(b.obs)
        theirs.observe(b.obs)
        same(ours.update(b), autograd_update(theirs, b), ("metrics", i))
    mine, reference = ours.state_dict(), theirs.state_dict()
    for part in ("actor", "critics", "target_actor", "target_critics"):
        for name, tensor in mine[part].items():
            same(tensor, reference[part][name], (part, name))
    for part in ("actor_optimizer", "critic_optimizer"):
        for i, state in mine[part]["state"].items():
            for name, tensor in state.items():
                same(tensor, reference[part]["state"][i][name], (part, i, name))


def test_a_network_of_another_shape_is_refused_by_name():
    backprop.check_mlp(mlp([5, 8, 8, 2]))  # Linear, ReLU, Linear, ReLU, Linear
    for net in (
        nn.Sequential(nn.Linear(5, 8), nn.Tanh(), nn.Linear(8, 2)),
        nn.Sequential(nn.Linear(5, 8), nn.ReLU(), nn.LayerNorm(8), nn.Linear(8, 2)),
        nn.Sequential(nn.Linear(5, 8), nn.ReLU()),
    ):
        with pytest.raises(ValueError, match="need Linear, ReLU, ..., Linear networks") as error:
            backprop.check_mlp(net)
        assert type(net[1]).__name__ in str(error.value)


def test_a_learner_with_networks_of_another_shape_fails_when_it_is_built(monkeypatch):
    def tanh_mlp(sizes):
        return nn.Sequential(nn.Linear(sizes[0], 8), nn.Tanh(), nn.Linear(8, sizes[-1]))

    monkeypatch.setattr(networks, "mlp", tanh_mlp)
    with pytest.raises(ValueError, match="this one is Linear, Tanh, Linear"):
        Learner(DDPGConfig(actor_hidden=[8], critic_hidden=[8]), OBS, 2,
                np.ones(OBS, np.float32), torch.device("cpu"), seed=0)  # fmt: skip
