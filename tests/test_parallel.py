"""The PettingZoo face: PettingZoo's own API and seed tests, and clear errors per agent."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from unity_env import make_env


@pytest.mark.filterwarnings(
    "ignore:reset option .options. is not"
)  # the test passes {"options": 1}
def test_pettingzoo_parallel_api_test_passes():
    parallel_api_test(make_env("standin", num_arms=20), num_cycles=1000)


def test_pettingzoo_parallel_seed_test_passes():
    parallel_seed_test(lambda: make_env("standin", num_arms=5))


def test_spaces_and_names():
    env = make_env("standin", num_arms=3)
    assert env.possible_agents == [f"Reacher?team=0?agent_id={i}" for i in range(3)]
    space = env.observation_space(env.possible_agents[0])
    assert space.shape == (33,) and space.dtype == np.float32
    assert np.all(np.isinf(space.low)) and np.all(np.isinf(space.high))
    action = env.action_space(env.possible_agents[0])
    assert action.shape == (4,) and action.low.min() == -1.0 and action.high.max() == 1.0
    with pytest.raises(ValueError, match="unknown agent 'nobody'"):
        env.action_space("nobody")


def test_dicts_match_the_array_face():
    env = make_env("standin", num_arms=3)
    obs, infos = env.reset(seed=2)
    arrays = make_env("standin", num_arms=3).arms
    np.testing.assert_array_equal(np.stack(list(obs.values())), arrays.reset(seed=2))
    actions = {agent: np.full(4, 0.5, dtype=np.float32) for agent in env.agents}
    obs, rewards, terms, truncs, infos = env.step(actions)
    step = arrays.step(np.full((3, 4), 0.5))
    np.testing.assert_array_equal(np.stack(list(obs.values())), step.obs)
    assert set(rewards) == set(terms) == set(truncs) == set(infos) == set(env.possible_agents)


def test_agents_drop_out_after_truncation():
    env = make_env("standin", num_arms=2)
    env.reset(seed=0)
    zero = {agent: np.zeros(4) for agent in env.possible_agents}
    for _ in range(999):
        env.step(zero)
    assert env.agents == env.possible_agents
    _, _, terms, truncs, _ = env.step(zero)
    assert all(truncs.values()) and not any(terms.values())
    assert env.agents == []
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(zero)


@pytest.fixture
def live_env():
    env = make_env("standin", num_arms=3)
    env.reset(seed=0)
    return env


def actions_for(env, **overrides):
    actions = {agent: np.zeros(4) for agent in env.agents}
    actions.update({f"Reacher?team=0?agent_id={k[1:]}": v for k, v in overrides.items()})
    return actions


def test_missing_agent_is_an_error_naming_it(live_env):
    actions = actions_for(live_env)
    del actions["Reacher?team=0?agent_id=1"]
    with pytest.raises(ValueError, match=r"no action for agent 'Reacher\?team=0\?agent_id=1'"):
        live_env.step(actions)


def test_wrong_shape_is_an_error_naming_the_agent(live_env):
    with pytest.raises(ValueError, match=r"agent 'Reacher\?team=0\?agent_id=2' must have shape"):
        live_env.step(actions_for(live_env, a2=np.zeros(3)))


def test_nan_is_an_error_naming_the_agent(live_env):
    with pytest.raises(ValueError, match=r"agent 'Reacher\?team=0\?agent_id=0' contains NaN"):
        live_env.step(actions_for(live_env, a0=np.array([0.0, np.nan, 0.0, 0.0])))


def test_unknown_agent_is_an_error(live_env):
    actions = actions_for(live_env)
    actions["Walker?team=0?agent_id=0"] = np.zeros(4)
    with pytest.raises(ValueError, match="unknown agent 'Walker"):
        live_env.step(actions)


def test_unknown_environment_kind():
    with pytest.raises(ValueError, match="unknown environment kind 'unity3'"):
        make_env("unity3")
