"""The run's last round before it deploys: the better of the last and the accepted policy becomes
Reacher.onnx, scored as reacher-eval scores it, recorded like a round; a stopped run holds
none."""

import json
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import BIN, FAST, SINKS_OFF, cloned_actor, records, train

from reacher_agent.config import DDPGConfig
from reacher_agent.ddpg import Learner
from reacher_agent.deploy.final_round import FINAL_SEED, FinalRound
from reacher_agent.deploy.onnx_model import export_policy
from reacher_agent.run.folder import RunPaths
from unity_env import make_env
from unity_env.spec import OBS_SCALE

FINAL = ["--set", "profiling.final_episodes=1"]  # FAST holds none (every short run would)


def eval_mean(model, episodes, seed):
    cmd = [str(BIN / "reacher-eval"), str(model), "--episodes", str(episodes), "--seed", str(seed)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.splitlines()[-1].rsplit(":", 1)[1].strip()


def test_a_run_ends_with_a_round_that_deploys_what_it_scores(tmp_path):
    result = train(tmp_path, "--run-id", "r", "--episodes", "3", *FINAL,
                   "--set", "profiling.every_episodes=2")  # fmt: skip
    run = RunPaths(tmp_path / "r")
    [final] = records(run.root, "final")
    assert [c["name"] for c in final["candidates"]] == ["accepted", "last"]
    assert [c["episode"] for c in final["candidates"]] == [2, 3]
    assert final["eval_episodes"] == 2 and final["seed"] == FINAL_SEED
    best = max(final["candidates"], key=lambda c: c["score"])
    assert final["winner"] == best["name"] and final["score"] == best["score"]
    # the deployed model is the winner's, and reacher-select's record says so
    assert (run.root / "Reacher.onnx").read_bytes() == Path(best["model"]).read_bytes()
    selection = json.loads(run.selection.read_text())
    assert selection["final_round"] and selection["selected_episode"] == best["episode"]
    # the last line: what it deployed, and the score reacher-eval gives it on the same seeds
    last = result.stderr.strip().splitlines()[-1]
    what = {
        "last": "the policy the run ended with",
        "accepted": "the policy the last round accepted",
    }
    assert last.startswith(f"Reacher.onnx: {what[best['name']]} (episode {best['episode']}), ")
    score = re.search(r"\(episode \d+\), ([\d.]+) over 1 episodes", last).group(1)
    assert score == f"{final['score']:.2f}" == eval_mean(run.root / "Reacher.onnx", 1, FINAL_SEED)
    assert f"--seed {FINAL_SEED}" in last


def test_without_profiling_the_last_checkpoints_compete(tmp_path):
    train(tmp_path, "--run-id", "v", "--episodes", "3", *FINAL,
          "--set", "profiling.variant=vanilla", "--set", "checkpoint.every_episodes=1",
          "--set", "checkpoint.keep_last=2")  # fmt: skip
    [final] = records(tmp_path / "v", "final")
    assert [(c["name"], c["episode"]) for c in final["candidates"]] == [("checkpoint", 2),
                                                                         ("last", 3)]  # fmt: skip


def test_no_final_round_leaves_the_last_policy(tmp_path):
    result = train(tmp_path, "--run-id", "n", "--episodes", "2")  # FAST: final_episodes 0
    assert records(tmp_path / "n", "final") == []
    run = tmp_path / "n"
    assert (run / "Reacher.onnx").read_bytes() == (
        run / "checkpoints" / "episode-000002" / "Reacher.onnx"
    ).read_bytes()
    assert not (run / "selection.json").exists() and "Reacher.onnx:" not in result.stderr


def test_a_stopped_run_saves_and_exits_without_a_final_round(tmp_path):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", "s",
           "--episodes", "50", *FAST, *SINKS_OFF, *FINAL]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and not ((tmp_path / "s" / "metrics.jsonl").exists()
                                          and records(tmp_path / "s")):  # fmt: skip
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stderr
    assert records(tmp_path / "s", "final") == []
    assert "Reacher.onnx is the policy of the last checkpoint, unscored" in stderr.splitlines()[-1]


def learner_with(actor_params=None):
    config = DDPGConfig(actor_hidden=[400, 300], critic_hidden=[16])
    learner = Learner(config, 33, 4, OBS_SCALE, torch.device("cpu"), seed=0)
    if actor_params is not None:
        learner.actor.load_state_dict(actor_params)
    return learner


@pytest.fixture(scope="module")
def skilled():
    """An actor that scores about 37 (cloned from the scripted controller)."""
    learner = learner_with()
    cloned_actor(learner)
    return {k: v.clone() for k, v in learner.actor.state_dict().items()}


def test_a_last_policy_worse_than_the_accepted_one_is_not_deployed(tmp_path, skilled):
    run = RunPaths(tmp_path / "run")
    checkpoint = run.checkpoints / "episode-000060"
    learner = learner_with(skilled)
    with torch.no_grad():  # the last policy: the same actor, its output scaled to nothing
        broken = {k: v.clone() for k, v in skilled.items()}
        last_layer = max(k for k in broken if k.endswith("weight"))
        broken[last_layer].zero_()
    export_policy(learner, checkpoint / "Reacher.onnx", broken)
    env = make_env("standin", num_arms=4).arms
    try:
        final = FinalRound(env, run, "Reacher?team=0",
                           export=lambda params, path: export_policy(learner, path, params),
                           accepted=lambda: (50, skilled), episodes=1)  # fmt: skip
        result = final.run(60, checkpoint)
    finally:
        env.close()
    record = result.record(60)
    assert record["winner"] == "accepted" and record["winner_episode"] == 50
    scores = {c["name"]: c["score"] for c in record["candidates"]}
    assert scores["accepted"] > 30 > 5 > scores["last"]
    assert (run.root / "Reacher.onnx").read_bytes() == (
        run.root / "Reacher" / "Reacher-episode-000050.onnx"
    ).read_bytes()
    assert result.decisions == 2 * 1000 and np.isfinite(result.eval_time)
    line = result.line()
    assert line.startswith("Reacher.onnx: the policy the last round accepted (episode 50), ")
    assert "; the policy the run ended with (episode 60) scored " in line
    assert "below the solved score" not in line


@pytest.mark.parametrize("arms, pairing", [(4, "together"), (1, "none")])
def test_on_a_build_the_candidates_play_at_once_on_arms_of_their_own(
    tmp_path, skilled, arms, pairing
):
    # a build replays no episode for a seed (seeded=False); the stand-in plays one here
    run = RunPaths(tmp_path / "run")
    checkpoint = run.checkpoints / "episode-000060"
    learner = learner_with(skilled)
    broken = {k: torch.zeros_like(v) if k == max(skilled) else v for k, v in skilled.items()}
    export_policy(learner, checkpoint / "Reacher.onnx", broken)
    env = make_env("standin", num_arms=arms).arms
    try:
        final = FinalRound(env, run, "Reacher?team=0",
                           export=lambda params, path: export_policy(learner, path, params),
                           accepted=lambda: (50, skilled), episodes=1, seeded=False)  # fmt: skip
        result = final.run(60, checkpoint)
    finally:
        env.close()
    record = result.record(60)
    assert record["pairing"] == pairing and record["winner"] == "accepted"
    assert result.decisions == 2 * 1000  # as many episodes as one after the other
    line = result.line()
    said = "played at once" if pairing == "together" else "one after the other, on different"
    assert said in line and "--seed" not in line and "on episodes of the build's own" in line
