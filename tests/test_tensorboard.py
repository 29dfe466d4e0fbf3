"""The TensorBoard sink: mlagents-learn's summary names and step axis, read back with
TensorBoard's own reader, across a resume."""

import json

import numpy as np
import pytest
from helpers import records, scalars, tensorboard_events, train

from reacher_agent.metrics.tensorboard_sink import TensorBoardSink


def episode(n, score, losses=None):
    return {"event": "episode", "episode": n, "transitions": 20_000 * n, "env_steps": 1000 * n,
            "scores": [score] * 20, "score_mean": score, "score_trailing_mean": score / 2,
            "decisions": 1000, "episode_time": 6.0, "time": {"env": 0.4, "act": 0.3, "learn": 5.3},
            "losses": losses or {"critic_loss": 0.5, "actor_loss": -2.0, "q": 2.0}}  # fmt: skip


def test_records_become_mlagents_learn_summaries(tmp_path):
    sink = TensorBoardSink(tmp_path, num_arms=20)
    sink.write(episode(1, 10.0))
    sink.write(episode(2, 20.0))
    sink.write({"event": "profiling", "episode": 2, "winner": "mix", "lambda": 0.8,
                "scores": {"old": [1.0, 3.0], "new": [4.0, 4.0], "mix": [5.0, 7.0]}})  # fmt: skip
    sink.write({"event": "solved", "episode": 2, "message": "solved at episode 2"})
    sink.write({"event": "frame", "obs": np.zeros((20, 33))})  # a visual sink's: skipped
    sink.close()
    events = tensorboard_events(tmp_path)
    assert scalars(events, "Environment/Cumulative Reward") == [(20_000, 10.0), (40_000, 20.0)]
    assert scalars(events, "Environment/Episode Length") == [(20_000, 1000.0), (40_000, 1000.0)]
    assert scalars(events, "Losses/Value Loss")[0] == (20_000, 0.5)
    assert scalars(events, "Losses/Policy Loss")[0] == (20_000, -2.0)
    assert scalars(events, "Policy/Extrinsic Value Estimate")[0] == (20_000, 2.0)
    assert scalars(events, "Environment/Trailing Reward")[1] == (40_000, 10.0)
    assert scalars(events, "Time/Learn")[0] == (20_000, pytest.approx(5.3))
    # a round at the step of the episode it follows: each candidate's mean over the voters
    assert scalars(events, "Profiling/Score/old") == [(40_000, 2.0)]
    assert scalars(events, "Profiling/Score/mix") == [(40_000, 6.0)]
    assert scalars(events, "Profiling/Winner/mix") == [(40_000, 1.0)]
    assert scalars(events, "Profiling/Winner/new") == [(40_000, 0.0)]
    assert scalars(events, "Profiling/Lambda") == [(40_000, pytest.approx(0.8))]
    histogram = events.Histograms("Environment/Arm Reward")[-1]
    assert histogram.step == 40_000 and histogram.histogram_value.num == 20
    assert histogram.histogram_value.sum == pytest.approx(400.0)
    text = events.Tensors("Events")[0]
    assert text.step == 40_000 and text.tensor_proto.string_val == [b"solved: solved at episode 2"]


def test_the_final_round_is_a_score_per_candidate_and_an_event(tmp_path):
    sink = TensorBoardSink(tmp_path, num_arms=20)
    sink.write(episode(1, 10.0))
    sink.write({"event": "final", "episode": 1, "message": "Reacher.onnx: ...",
                "candidates": [{"name": "accepted", "episode": 0, "score": 12.5},
                               {"name": "last", "episode": 1, "score": 11.0}]})  # fmt: skip
    sink.close()
    events = tensorboard_events(tmp_path)
    assert scalars(events, "Profiling/Final/accepted") == [(20_000, 12.5)]
    assert scalars(events, "Profiling/Final/last") == [(20_000, 11.0)]
    assert events.Tensors("Events")[-1].tensor_proto.string_val == [b"final: Reacher.onnx: ..."]


def test_a_run_writes_them_in_its_behavior_folder_and_a_resume_purges_what_it_replays(tmp_path):
    common = ["--run-id", "tb", "--seed", "2", "--set", "checkpoint.every_episodes=2",
              "--set", "profiling.every_episodes=2", "--rerun", "off"]  # fmt: skip
    result = train(tmp_path, *common, "--episodes", "4", sinks=True)
    run = tmp_path / "tb"
    assert f"Reacher/ (TensorBoard: tensorboard --logdir {tmp_path})" in result.stderr
    first = tensorboard_events(run / "Reacher")
    expected = [(r["transitions"], pytest.approx(r["score_mean"])) for r in records(run)]
    assert len(expected) == 4
    assert scalars(first, "Environment/Cumulative Reward") == expected
    rounds = records(run, "profiling")
    assert [s for s, _ in scalars(first, "Profiling/Score/new")] == [
        r["transitions"] for r in records(run) if r["episode"] in {x["episode"] for x in rounds}
    ]
    # as if killed after checkpoint 2 had been written and episodes 3-4 logged: the resumed run
    # logs them again, and TensorBoard shows each episode once
    for file in (run / "checkpoints" / "episode-000004").iterdir():
        file.unlink()
    (run / "checkpoints" / "episode-000004").rmdir()
    train(tmp_path, *common, "--episodes", "4", "--resume", sinks=True)
    again = tensorboard_events(run / "Reacher")
    assert len(list((run / "Reacher").glob("events.out.tfevents.*"))) == 2
    assert scalars(again, "Environment/Cumulative Reward") == expected
    metrics = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert sum(1 for m in metrics if m["event"] == "episode") == 4


def test_tensorboard_can_be_turned_off(tmp_path):
    train(tmp_path, "--run-id", "off", "--episodes", "1", "--set", "tensorboard.enabled=false",
          "--rerun", "off", sinks=True)  # fmt: skip
    assert not (tmp_path / "off" / "Reacher").exists()
