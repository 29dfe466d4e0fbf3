"""train.pipeline's choice (reacher_agent.training.pipeline): a setting is kept; auto measures
the first learning episode unpipelined and the next pipelined, keeps the faster, says so once,
and a checkpoint carries the choice (and a half-made measurement) over."""

import pytest

from reacher_agent.training.pipeline import PipelineChoice


@pytest.mark.parametrize("setting", [True, False])
def test_a_setting_is_kept_and_nothing_is_measured(setting):
    choice = PipelineChoice(setting)
    assert choice.episode(learning=False) is setting and choice.episode(learning=True) is setting
    assert choice.measured(setting, True, 2.0, 1000) is None and choice.seconds == {}


@pytest.mark.parametrize(("off", "on", "chosen"), [(3.0, 2.4, True), (2.0, 2.2, False)])
def test_auto_measures_one_learning_episode_each_way_and_keeps_the_faster(off, on, chosen):
    choice = PipelineChoice(None)
    assert choice.episode(learning=False) is False  # warming up: nothing to overlap
    assert choice.measured(False, False, 0.5, 1000) is None  # ... and nothing measured
    assert choice.episode(learning=True) is False
    assert choice.measured(False, True, off, 1000) is None
    assert choice.episode(learning=True) is True
    record = choice.measured(True, True, on, 1000)
    assert record["event"] == "pipeline" and record["pipelined"] is chosen
    assert record["ms_per_decision"] == pytest.approx({"unpipelined": off, "pipelined": on})
    word = "pipelined" if chosen else "not pipelined"
    assert record["message"].startswith(f"train.pipeline auto: {word} from now on")
    assert f"set train.pipeline to {str(chosen).lower()}" in record["message"]
    assert choice.episode(learning=True) is chosen
    assert choice.measured(chosen, True, 1.0, 1000) is None  # said once


def test_a_checkpoint_carries_the_choice_and_a_half_made_measurement_over():
    half = PipelineChoice(None)
    half.measured(False, True, 3.0, 1000)
    resumed = PipelineChoice(None)
    resumed.load_state_dict(half.state_dict())
    assert resumed.seconds == {False: 0.003} and resumed.episode(learning=True) is True
    assert resumed.measured(True, True, 2.0, 1000)["pipelined"] is True
    again = PipelineChoice(None)
    again.load_state_dict(resumed.state_dict())
    assert again.chosen is True
    told = PipelineChoice(False)  # the user's setting wins over what the run measured
    told.load_state_dict(resumed.state_dict())
    assert told.episode(learning=True) is False
    old = PipelineChoice(None)
    old.load_state_dict({})  # a checkpoint from before auto measured
    assert old.chosen is None and old.seconds == {}
