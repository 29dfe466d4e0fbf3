"""Sampled and curriculum environment parameters: the draws, the lessons (ML-Agents' completion
criteria), their state across a resume, and the values reaching the stand-in and a build."""

import numpy as np
import pytest
from helpers import curve, records, train
from ports import free_port

from reacher_agent.config import build_config
from reacher_agent.run.folder import RunError
from reacher_agent.training.conditions import EnvConditions, draw
from unity_env.player_side.cli import install

BEHAVIOR = "Reacher?team=0"


def varying(**params):
    return build_config({"env": {"params": params}}).env.varying_params


def uniform(low, high):
    return {"sampler_type": "uniform", "sampler_parameters": {"min_value": low, "max_value": high}}


def lessons(*values, measure="reward", threshold=30.0, min_lesson_length=0, smoothing=True):
    criteria = {"measure": measure, "threshold": threshold, "behavior": "Reacher",
                "min_lesson_length": min_lesson_length, "signal_smoothing": smoothing}  # fmt: skip
    return {"curriculum": [
        {"name": f"l{i}", "value": v, **({"completion_criteria": criteria} if i < len(values) - 1
                                         else {})} for i, v in enumerate(values)]}  # fmt: skip


def test_each_sampler_draws_from_its_distribution():
    rng = np.random.default_rng(0)
    specs = varying(
        goal_speed=uniform(0.5, 3.0),
        goal_size={"sampler_type": "multirangeuniform",
                   "sampler_parameters": {"intervals": [[1, 2], [10, 13]]}},
        gravity={"sampler_type": "gaussian", "sampler_parameters": {"mean": 9.0, "st_dev": 0.5}},
        deviation={"sampler_type": "constant", "sampler_parameters": {"value": 0.25}},
    )  # fmt: skip
    speeds = np.array([draw(specs["goal_speed"], rng) for _ in range(4000)])
    assert 0.5 <= speeds.min() and speeds.max() <= 3.0 and abs(speeds.mean() - 1.75) < 0.05
    sizes = np.array([draw(specs["goal_size"], rng) for _ in range(4000)])
    assert (((1 <= sizes) & (sizes <= 2)) | ((10 <= sizes) & (sizes <= 13))).all()
    assert abs((sizes > 5).mean() - 0.75) < 0.03  # each interval by its share of the length
    gravity = np.array([draw(specs["gravity"], rng) for _ in range(4000)])
    assert abs(gravity.mean() - 9.0) < 0.05 and abs(gravity.std() - 0.5) < 0.03
    assert draw(specs["deviation"], rng) == 0.25 and draw(2.0, rng) == 2.0


def test_draws_are_functions_of_the_seed_and_the_position():
    specs = varying(goal_speed=uniform(0.5, 3.0))
    a, b = EnvConditions(specs, 3, 100, BEHAVIOR), EnvConditions(specs, 3, 100, BEHAVIOR)
    assert a.episode(7) == b.episode(7) and a.episode(7) != a.episode(8)
    assert a.round(1) == b.round(1) != a.episode(1)
    assert EnvConditions(specs, 4, 100, BEHAVIOR).episode(7) != a.episode(7)
    assert EnvConditions({}, 3, 100, BEHAVIOR).episode(7) is None  # nothing varies


def test_a_reward_lesson_ends_as_ml_agents_decides():
    conditions = EnvConditions(varying(goal_speed=lessons(0.5, 2.0, min_lesson_length=3)), 0,
                               100, BEHAVIOR)  # fmt: skip
    smoothing, events = 0.0, []
    for episode, score in enumerate([40.0, 40.0, 40.0, 40.0], start=1):
        events = conditions.observe(episode, score)
        if events:
            break
        if episode >= 3:  # ML-Agents: 0.25 x the last smoothed value + 0.75 x the mean
            smoothing = 0.25 * smoothing + 0.75 * 40.0
    # not before min_lesson_length episodes; then 0.75 x 40 = 30 is not above 30, the next is
    assert episode == 4 and smoothing == 30.0
    assert events[0]["parameter"] == "goal_speed" and events[0]["lesson"] == 1
    assert "lesson 1 ('l1') from episode 5" in events[0]["message"]
    assert conditions.lesson_numbers() == {"goal_speed": 1}
    assert conditions.episode(5) == {"goal_speed": 2.0} and len(conditions.scores) == 0
    # the last lesson has no end
    assert all(conditions.observe(e, 40.0) == [] for e in range(5, 20))


def test_without_smoothing_and_by_progress():
    plain = EnvConditions(varying(goal_speed=lessons(0.5, 2.0, threshold=30, smoothing=False)),
                          0, 100, BEHAVIOR)  # fmt: skip
    assert plain.observe(1, 29.0) == [] and plain.observe(2, 32.0)  # mean 30.5 > 30
    spec = lessons(0.0, 0.5, 1.0, measure="progress", threshold=0.25)
    progress = EnvConditions(varying(deviation=spec), 0, 8, BEHAVIOR)
    changed = [e for e in range(1, 9) if progress.observe(e, 0.0)]
    assert changed == [3, 4]  # 3 / 8 > 0.25; every later episode passes that lesson's too
    assert progress.episode(9) == {"deviation": 1.0}


def test_lessons_survive_a_checkpoint():
    specs = varying(goal_speed=lessons(0.5, 1.0, 2.0, threshold=10, min_lesson_length=2))
    straight, stopped = EnvConditions(specs, 0, 50, BEHAVIOR), EnvConditions(specs, 0, 50, BEHAVIOR)
    scores = [5.0, 12.0, 20.0, 3.0, 30.0, 30.0, 1.0, 40.0]
    for e, s in enumerate(scores[:5], start=1):
        straight.observe(e, s)
        stopped.observe(e, s)
    resumed = EnvConditions(specs, 0, 50, BEHAVIOR)
    resumed.load_state_dict(stopped.state_dict())
    for e, s in enumerate(scores[5:], start=6):
        assert resumed.observe(e, s) == straight.observe(e, s)
    assert resumed.state_dict() == straight.state_dict()


def test_what_cannot_be_drawn_or_met_is_named():
    with pytest.raises(RunError, match="completion_criteria.behavior is 'Walker'"):
        spec = lessons(0.5, 2.0)
        spec["curriculum"][0]["completion_criteria"]["behavior"] = "Walker"
        EnvConditions(varying(goal_speed=spec), 0, 10, BEHAVIOR)
    gaussian = {"sampler_type": "gaussian", "sampler_parameters": {"mean": 0.0, "st_dev": 1.0}}
    conditions = EnvConditions(varying(goal_size=gaussian), 0, 10, BEHAVIOR)
    with pytest.raises(RunError, match="goal_size.*narrow the sampler"):
        for episode in range(1, 50):
            conditions.episode(episode)


SAMPLED = "env.params.goal_speed={sampler_type: uniform, sampler_parameters: {min_value: 0.5, max_value: 3}}"  # noqa: E501
# over as soon as two episodes scored above 0 (a progress measure would depend on the budget,
# which the stopped run's first part has smaller)
CURRICULUM = ("env.params.deviation={curriculum: [{name: still, value: 0, completion_criteria: "
              "{measure: reward, threshold: 0, min_lesson_length: 2, signal_smoothing: false}}, "
              "{name: wobble, value: 0.5}]}")  # fmt: skip


def test_a_run_draws_each_episode_and_resumes_to_the_same_lessons_and_curve(tmp_path):
    common = ["--seed", "4", "--set", SAMPLED, "--set", CURRICULUM, "--set",
              "checkpoint.every_episodes=2", "--set", "profiling.every_episodes=2",
              "--rerun", "off"]  # fmt: skip
    train(tmp_path, "--run-id", "straight", "--episodes", "5", *common)
    episodes = records(tmp_path / "straight")
    speeds = [e["env_params"]["goal_speed"] for e in episodes]
    assert all(0.5 <= s <= 3.0 for s in speeds) and len(set(speeds)) == 5
    assert [e["env_params"]["deviation"] for e in episodes] == [0.0, 0.0, 0.5, 0.5, 0.5]
    assert [e["lessons"]["deviation"] for e in episodes] == [0, 0, 1, 1, 1]
    lesson = records(tmp_path / "straight", "lesson")
    assert [(x["episode"], x["lesson"], x["name"]) for x in lesson] == [(2, 1, "wobble")]
    rounds = records(tmp_path / "straight", "profiling")
    assert [r["env_params"]["deviation"] for r in rounds] == [0.5, 0.5]  # after the lesson
    assert rounds[0]["env_params"]["goal_speed"] != speeds[1]  # its own draw
    # stopped after the lesson's checkpoint, resumed: the same draws, lessons and curve
    train(tmp_path, "--run-id", "stopped", "--episodes", "3", *common)
    train(tmp_path, "--run-id", "stopped", "--episodes", "5", "--resume", *common)
    assert curve(tmp_path / "stopped") == curve(tmp_path / "straight")
    again = records(tmp_path / "stopped")
    assert [e["env_params"] for e in again] == [e["env_params"] for e in episodes]
    assert [e["lessons"] for e in again] == [e["lessons"] for e in episodes]


def test_a_build_is_sent_each_episodes_values_before_its_reset(tmp_path):
    build = install(tmp_path / "build")
    result = train(tmp_path, "--run-id", "u", "--episodes", "2", "--unity-binary", str(build),
                   "--base-port", str(free_port()), "--set", SAMPLED, "--rerun", "off")  # fmt: skip
    assert result.returncode == 0, result.stderr
    log = (tmp_path / "u" / "Player-0.log").read_text()
    for episode in records(tmp_path / "u"):
        value = episode["env_params"]["goal_speed"]
        assert f"environment parameter goal_speed = {value}" in log or \
            f"environment parameter goal_speed = {np.float32(value)}" in log  # fmt: skip


def test_the_dashboards_draw_the_values_and_the_lessons(tmp_path):
    from helpers import recording, scalars, view_names
    from helpers import tensorboard_events as read

    sized = "env.params.goal_size={sampler_type: uniform, sampler_parameters: {min_value: 2, max_value: 8}}"  # noqa: E501
    train(tmp_path, "--run-id", "d", "--episodes", "3", "--set", SAMPLED, "--set", sized,
          "--set", CURRICULUM, "--set", "profiling.every_episodes=1", sinks=True)  # fmt: skip
    run = tmp_path / "d"
    episodes = records(run)
    rows, reader = recording(run / "d.rrd")
    speeds = sorted((ep, v[0]) for ep, v in rows["/conditions/goal_speed"])
    assert speeds == [(e["episode"], e["env_params"]["goal_speed"]) for e in episodes]
    lessons = sorted((ep, v[0]) for ep, v in rows["/conditions/lesson/deviation"])
    assert lessons == [(e["episode"], e["lessons"]["deviation"]) for e in episodes]
    assert any("lesson 1 ('wobble')" in text[0] for _, text in rows["/events"])
    # the goals are drawn at each episode's size: radius 0.5 x goal_size
    radii = {}
    for chunk in reader.stream().to_chunks():
        if chunk.entity_path == "/scene/goals":
            batch = chunk.to_record_batch()
            for ep, r in zip(batch.column("episode").to_pylist(),
                             batch.column("Points3D:radii").to_pylist(), strict=True):  # fmt: skip
                radii.setdefault(ep, set()).add(round(r[0], 4))
    assert radii == {e["episode"]: {round(0.5 * e["env_params"]["goal_size"], 4)}
                     for e in episodes}  # fmt: skip
    assert "Environment parameters" in view_names(reader)
    events = read(run / "Reacher")
    assert [v for _, v in scalars(events, "Environment Parameters/goal_speed")] == \
        pytest.approx([e["env_params"]["goal_speed"] for e in episodes])  # fmt: skip
    assert [v for _, v in scalars(events, "Environment/Lesson Number/deviation")] == [0, 0, 1]
