import pytest

from unity_env.spec import BEHAVIOR_NAME, OBS_DIM, OBS_SLICES, EnvParams, agent_name


def test_agent_names_follow_mlagents_pettingzoo_wrapper():
    assert agent_name(3) == "Reacher?team=0?agent_id=3"
    assert agent_name(0).startswith(BEHAVIOR_NAME)


def test_observation_slices_tile_the_33_floats_in_order():
    covered = []
    for s in OBS_SLICES.values():
        covered.extend(range(s.start, s.stop))
    assert covered == list(range(OBS_DIM))


def test_env_params_defaults_are_the_builds():
    assert EnvParams().as_dict() == {
        "goal_size": 5.0,
        "goal_speed": 1.0,
        "gravity": 9.81,
        "deviation": 0.0,
        "deviation_freq": 0.0,
    }


def test_env_params_update_and_unknown_key():
    params = EnvParams().updated({"goal_speed": 2})
    assert params.goal_speed == 2.0 and isinstance(params.goal_speed, float)
    with pytest.raises(ValueError, match="unknown environment parameter 'goal_sise'.*goal_size"):
        EnvParams().updated({"goal_sise": 3.0})


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"goal_size": 0.0}, "'goal_size' must be > 0"),
        ({"gravity": float("nan")}, "'gravity' must be finite"),
        ({"goal_speed": "fast"}, "'goal_speed' must be a number"),
        ({"deviation": True}, "'deviation' must be a number"),
    ],
)
def test_env_params_bad_values(values, message):
    with pytest.raises(ValueError, match=message):
        EnvParams(**values)
