"""FusedAdam: torch.optim.Adam(fused=True)'s updates bit for bit, its state-dict format both
ways, clear errors for a state that does not fit, and no torch._dynamo on the way."""

import subprocess
import sys

import pytest
import torch
from helpers import random_batch as batch
from helpers import small_learner as make

from reacher_agent.ddpg.adam import FusedAdam


def with_torch_adam(learner):
    """The same learner with torch.optim's fused Adam, as it had before FusedAdam."""
    lr = learner.config
    learner.actor_optimizer = torch.optim.Adam(learner.actor.parameters(), lr=lr.actor_lr,
                                               fused=True)  # fmt: skip
    learner.critic_optimizer = torch.optim.Adam(learner.critics.parameters(), lr=lr.critic_lr,
                                                fused=True)  # fmt: skip
    return learner


def parameters(learner):
    return [p.clone() for m in (learner.actor, learner.critics, learner.target_actor,
                                learner.target_critics) for p in m.parameters()]  # fmt: skip


def moments(optimizer):
    return [t for s in optimizer.state_dict()["state"].values() for t in s.values()]


@pytest.mark.parametrize("algorithm", ["ddpg", "td3"])
def test_the_updates_are_torch_adams_bit_for_bit(algorithm):
    ours, theirs = make(algorithm), with_torch_adam(make(algorithm))
    for i in range(60):
        b = batch(seed=i)
        assert ours.update(b) == theirs.update(b)
    for a, b in zip(parameters(ours), parameters(theirs), strict=True):
        assert torch.equal(a, b)
    steps = {"critic_optimizer": 60, "actor_optimizer": 60 if algorithm == "ddpg" else 30}
    for name, expected in steps.items():
        a, b = getattr(ours, name), getattr(theirs, name)
        assert all(torch.equal(x, y) for x, y in zip(moments(a), moments(b), strict=True))
        assert len(moments(a)) == 3 * len(a.params) and moments(a)[0].item() == expected


@pytest.mark.parametrize("direction", ["torch to ours", "ours to torch"])
def test_either_state_dict_loads_into_the_other_and_continues_identically(direction):
    source = make() if direction == "ours to torch" else with_torch_adam(make())
    for i in range(5):
        source.update(batch(seed=i))
    state = source.state_dict()
    target = make() if direction == "torch to ours" else with_torch_adam(make())
    target.load_state_dict(state)
    for i in range(5, 10):
        assert source.update(batch(seed=i)) == target.update(batch(seed=i))
    assert all(torch.equal(a, b) for a, b in zip(parameters(source), parameters(target),
                                                   strict=True))  # fmt: skip


def test_a_fresh_optimizer_has_no_state_and_takes_the_saved_learning_rate():
    params = [torch.nn.Parameter(torch.ones(3))]
    adam = FusedAdam(params, lr=1e-3)
    assert adam.state_dict()["state"] == {}
    saved = torch.optim.Adam([torch.nn.Parameter(torch.ones(3))], lr=5e-4, fused=True)
    adam.load_state_dict(saved.state_dict())
    assert adam.lr == 5e-4 and adam.state == {}
    params[0].grad = torch.ones(3)
    adam.step()
    torch.testing.assert_close(params[0].detach(), torch.full((3,), 1 - 5e-4))  # Adam's first step


def test_a_state_that_does_not_fit_names_the_counts_or_shapes():
    small = FusedAdam([torch.nn.Parameter(torch.ones(3))], lr=1e-3)
    small.params[0].grad = torch.ones(3)
    small.step()
    two = FusedAdam([torch.nn.Parameter(torch.ones(3)), torch.nn.Parameter(torch.ones(2))], 1e-3)
    with pytest.raises(ValueError, match="holds 1 parameters, this optimizer has 2"):
        two.load_state_dict(small.state_dict())
    other = FusedAdam([torch.nn.Parameter(torch.ones(4))], lr=1e-3)
    with pytest.raises(ValueError, match=r"shape \[3\], the parameter \[4\]"):
        other.load_state_dict(small.state_dict())


def test_training_a_learner_does_not_import_torch_dynamo():
    # torch.optim's optimizers import it (1-2 s of every run's start-up)
    code = (
        "import sys\n"
        "from helpers import random_batch as batch, small_learner as make\n"
        "learner = make('td3')\n"
        "for i in range(3): learner.update(batch(seed=i))\n"
        "learner.act(batch().obs)\n"
        "print('torch._dynamo' in sys.modules)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=__file__.rsplit("/", 1)[0])  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"
