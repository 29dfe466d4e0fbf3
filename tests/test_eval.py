"""reacher-eval's robustness report: a policy scored on every combination of environment
parameters, each row on the same episodes; and policies scored at once where the episodes
cannot be replayed (a build)."""

import json
import subprocess

import numpy as np
import pytest
from helpers import BIN, train

from reacher_agent.cli.evaluate import parameter_grid
from reacher_agent.deploy.evaluation import evaluate_together
from unity_env import make_env


def reacher_eval(*args, check=True):
    cmd = [str(BIN / "reacher-eval"), *map(str, args)]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def test_several_values_make_a_row_per_combination():
    fixed, points = parameter_grid(["goal_speed=0.5,1", "gravity=9", "goal_size=2, 5"])
    assert fixed == ["gravity=9"]
    assert [(p["goal_speed"], p["goal_size"]) for p in points] == [
        ("0.5", "2"), ("0.5", "5"), ("1", "2"), ("1", "5")]  # fmt: skip
    assert parameter_grid(["goal_speed=2"]) == (["goal_speed=2"], [])


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    results = tmp_path_factory.mktemp("eval")
    train(results, "--run-id", "p", "--episodes", "2", "--rerun", "off")
    return results / "p"


def test_the_report_scores_each_combination_as_a_single_evaluation_would(trained, tmp_path):
    out = tmp_path / "report.json"
    result = reacher_eval(trained, "--episodes", "2", "--env-param", "goal_speed=0.5,2",
                          "--env-param", "goal_size=2,5", "--json", out)  # fmt: skip
    lines = result.stdout.splitlines()
    assert lines[1].startswith("2 episodes x 4 arms per row (seed 12345)")
    assert lines[2].split() == ["goal_speed", "goal_size", "mean", "std"]
    rows = [line.split() for line in lines[3:]]
    assert [r[:2] for r in rows] == [["0.5", "2"], ["0.5", "5"], ["2", "2"], ["2", "5"]]
    report = json.loads(out.read_text())
    assert [(r["env_params"]["goal_speed"], r["env_params"]["goal_size"]) for r in report["rows"]] \
        == [(0.5, 2.0), (0.5, 5.0), (2.0, 2.0), (2.0, 5.0)]  # fmt: skip
    single = reacher_eval(trained, "--episodes", "2", "--env-param", "goal_speed=2",
                          "--env-param", "goal_size=5")  # fmt: skip
    mean = float(single.stdout.splitlines()[-1].rsplit(":", 1)[1])
    assert report["rows"][3]["mean"] == pytest.approx(mean, abs=0.005)
    assert float(rows[3][2]) == pytest.approx(mean, abs=0.006)
    assert len(report["rows"][3]["episode_means"]) == 2
    assert report["rows"][3]["std"] >= 0


def test_a_bad_value_in_the_report_is_named_before_anything_runs(trained):
    result = reacher_eval(trained, "--env-param", "goal_speed=0.5,fast", check=False)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "'goal_speed' must be a number, got 'fast'" in result.stderr


def test_a_change_outside_the_env_section_is_refused(trained):
    result = reacher_eval(trained, "--set", "ddpg.batch_size=7", check=False)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "reacher-eval only changes the env section, not 'ddpg.batch_size=7'" in result.stderr


def test_policies_played_together_share_every_episode_and_swap_their_arms():
    env = make_env("standin", num_arms=5).arms
    seen = {0: [], 1: []}

    def acting(c):
        def act(obs):
            seen[c].append(len(obs))
            return np.full((len(obs), 4), 0.3 if c == 0 else -0.3, dtype=np.float32)

        return act

    try:
        first, second = evaluate_together(env, [acting(0), acting(1)], episodes=2)
    finally:
        env.close()
    assert first.shape == second.shape == (2, 5)  # as evaluate's: episodes x arms
    # 4 episodes of 1000 decisions; in each, the groups of 3 and 2 arms trade places
    per_episode = [seen[0][k * 1000] for k in range(4)]
    assert per_episode == [3, 2, 3, 2] and len(seen[0]) == len(seen[1]) == 4000
