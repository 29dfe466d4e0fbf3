"""A run built before it runs (reacher_agent.run.wiring.build_run, in this process): its
parts come from the configuration, it trains and deploys, a resumed build continues from the
checkpoint with the folder made to agree, and a build that fails closes what it opened."""

import json

import pytest

from reacher_agent.config import build_config
from reacher_agent.run import wiring
from reacher_agent.run.folder import RunError, RunPaths

SMALL = {
    "env": {"num_arms": 4},
    "ddpg": {"actor_hidden": [32], "critic_hidden": [32], "buffer_size": 30000,
             "learning_starts": 200, "update_every": 25, "n_step": 3},
    "train": {"episodes": 2, "torch_threads": 1},
    "checkpoint": {"every_episodes": 1, "keep_models": True},
    "profiling": {"voters": 2, "eval_episodes": 2, "final_episodes": 0, "every_episodes": 2},
    "rerun": {"mode": "off"},
    "tensorboard": {"enabled": False},
}  # fmt: skip


def config(**train):
    return build_config({**SMALL, "train": {**SMALL["train"], **train}})


def events(paths, kind=None):
    lines = [json.loads(x) for x in paths.metrics.read_text().splitlines()]
    return [r for r in lines if kind is None or r["event"] == kind]


def test_a_run_is_built_from_its_configuration_then_trained(tmp_path):
    paths = RunPaths(tmp_path / "run")
    paths.root.mkdir()
    with wiring.build_run(config(), paths) as run:
        trainer = run.trainer
        assert trainer.settings.episodes == 2 and trainer.env.num_arms == 4
        assert trainer.learning.replay.n_step == 3 and trainer.profiler.variant == "three_points"
        assert [r["event"] for r in events(paths)] == ["host"]  # recorded, not yet run
        assert (paths.config).exists() and run.model == paths.model("Reacher?team=0")
        summary = run.train()
    assert summary.episodes == 2 and summary.last_checkpoint.name == "episode-000002"
    assert run.model.exists()  # no final round: the last checkpoint's policy is deployed
    assert [r["episode"] for r in events(paths, "profiling")] == [2]


def test_with_one_arm_the_voters_take_turns_and_the_run_says_so(tmp_path):
    paths = RunPaths(tmp_path / "run")
    paths.root.mkdir()
    one_arm = build_config({**SMALL, "env": {"num_arms": 1}})
    wiring.train(one_arm, paths)
    [said] = [r["message"] for r in events(paths, "note") if "take turns" in r["message"]]
    assert said.startswith("profiling: 2 voters and 1 arm, so the voters take turns (2 of them)")
    assert "12 evaluation episodes a round" in said  # 2 turns of 3 candidates x E = 2
    [round_] = events(paths, "profiling")
    assert round_["eval_episodes"] == 12
    assert {name: len(per_voter) for name, per_voter in round_["scores"].items()} == {
        "old": 2, "new": 2, "mix": 2}  # fmt: skip


def test_a_resumed_build_continues_from_the_checkpoint_with_the_folder_made_to_agree(tmp_path):
    paths = RunPaths(tmp_path / "run")
    paths.root.mkdir()
    wiring.train(config(), paths)
    checkpoint = paths.checkpoints / "episode-000002"
    lines = paths.metrics.read_text().splitlines()
    # what happened after the checkpoint, in a run killed later: a line and a kept model
    paths.metrics.write_text("\n".join([*lines, '{"event": "episode", "episode": 3}']) + "\n")
    later = paths.kept_model("Reacher?team=0", 3)
    later.write_bytes(b"")
    with wiring.build_run(config(episodes=3), paths, resume=True) as run:
        assert run.trainer.progress.episode == 2
        assert not later.exists() and paths.kept_model("Reacher?team=0", 2).exists()
        notes = [r["message"] for r in events(paths, "note")]
        assert notes == [f"resumed from {checkpoint} (episode 2)"]
        [round_] = events(paths, "profiling")  # the replay as saved: training and the round
        assert len(run.trainer.learning.replay) == (2 + round_["eval_episodes"]) * 1000 * 4
        assert run.train().episodes == 3
    assert [r["episode"] for r in events(paths, "episode")] == [1, 2, 3]


def test_a_build_that_fails_closes_the_environment_it_opened(tmp_path, monkeypatch):
    closed = []
    made = wiring.make_arms_env

    def recording_env(*args, **kwargs):
        env = made(*args, **kwargs)
        env.close = lambda: closed.append(True)
        return env

    monkeypatch.setattr(wiring, "make_arms_env", recording_env)
    paths = RunPaths(tmp_path / "run")
    paths.root.mkdir()
    with pytest.raises(RunError, match="--initialize-from nowhere: there is no run"):
        wiring.build_run(config(initialize_from="nowhere"), paths)
    assert closed == [True]


def test_a_configuration_known_to_cost_is_said_in_the_records(tmp_path):
    paths = RunPaths(tmp_path / "run")
    paths.root.mkdir()
    costly = build_config({**SMALL, "profiling": {**SMALL["profiling"], "scope": "actor_critic",
                                                  "restore": "parameters"}})  # fmt: skip
    with wiring.build_run(costly, paths):
        [note] = [r["message"] for r in events(paths, "note")]
    assert note.startswith("warning: profiling.scope actor_critic with restore parameters")
