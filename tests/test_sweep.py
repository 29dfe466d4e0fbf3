"""reacher-sweep against a real Ray: the sweep file checked as strictly as a run's config, an
embedded local sweep of tiny trials (finished ones skipped, a larger budget resumed), a trial
whose process is killed retried from its checkpoint to the same result, and a two-node cluster
on this machine running trials on both nodes."""

import json
import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
from helpers import BIN
from ports import free_port

from reacher_agent.config import ConfigError
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.sweeps.scheduler import _progress_line
from reacher_agent.sweeps.spec import load_sweep

TINY = {
    "ddpg.actor_hidden": [32], "ddpg.critic_hidden": [32], "ddpg.buffer_size": 30000,
    "ddpg.learning_starts": 200, "ddpg.update_every": 25, "env.num_arms": 4,
    "profiling.voters": 2, "profiling.eval_episodes": 1, "profiling.every_episodes": 1,
    "train.stop_when_solved": False, "checkpoint.every_episodes": 1, "rerun.mode": "off",
    "profiling.final_episodes": 0,
}  # fmt: skip


def sweep_file(tmp_path, name="tiny", grid=None, trial=None, extra=None):
    data = {
        "name": name,
        "set": {**TINY, **(extra or {})},
        "grid": grid or {"profiling.variant": ["vanilla", "three_points"], "train.seed": [0]},
        "trial": {"episodes": 2, "eval_episodes": 1, **(trial or {})},
    }
    path = tmp_path / f"{name}.yaml"
    path.write_text(json.dumps(data))  # JSON is YAML
    return path


def sweep(*args, timeout=600, env=None):
    return subprocess.run([str(BIN / "reacher-sweep"), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env)  # fmt: skip


def curve(run):
    keep = ("episode", "scores", "losses", "score_trailing_mean", "env_steps", "updates")
    return [{k: r[k] for k in keep} for r in read_records(run / "metrics.jsonl", "episode")]


# -- the sweep file ------------------------------------------------------------------------


def test_the_grid_expands_into_named_trials_with_the_settings_of_each(tmp_path):
    path = sweep_file(tmp_path, grid={"profiling.variant": ["vanilla", "mixup"],
                                      "train.seed": [0, 1, 2]})  # fmt: skip
    spec, trials = load_sweep(path)
    assert [t.name for t in trials][:2] == ["variant-vanilla_seed-0", "variant-vanilla_seed-1"]
    assert len(trials) == 6 and spec.trial.episodes == 2
    assert (
        "profiling.variant=mixup" in trials[-1].overrides and "train.seed=2" in trials[-1].overrides
    )
    assert (
        "train.episodes=2" in trials[0].overrides and "train.torch_threads=1" in trials[0].overrides
    )


SWEEP_FILES = sorted((Path(__file__).parents[1] / "configs" / "sweeps").glob("*.yaml"))


@pytest.mark.parametrize("path", SWEEP_FILES, ids=lambda p: p.name)
def test_the_repositorys_sweep_files_are_valid_and_name_their_folder(path):
    spec, trials = load_sweep(path)
    assert spec.name == path.stem  # results/<name>/: the file and its records share a name
    assert trials and len({t.name for t in trials}) == len(trials)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"gird": {}}, "unknown section 'gird'"),
        ({"trial": {"cpu": 1}}, "unknown key 'cpu' in section 'trial'"),
        ({"grid": {"profiling.varient": ["a"]}}, "unknown key 'varient' in section 'profiling'"),
        ({"grid": {"profiling.variant": ["fourpoints"]}}, "profiling.variant: Input should be"),
        ({"grid": {"seed": [1]}}, "'seed' is not a section.key"),
        ({"name": "a/b"}, "name: must be a folder name"),
        ({"grid": {}}, "grid: Dictionary should have at least 1 item"),
    ],
)
def test_a_bad_sweep_file_is_refused_naming_the_key(tmp_path, change, message):
    data = json.loads(sweep_file(tmp_path).read_text())
    data.update(change)
    path = tmp_path / "bad.yaml"
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match=message.replace("(", r"\(")):
        load_sweep(path)
    result = sweep(path, "--results-dir", tmp_path)
    assert result.returncode == 2 and "Traceback" not in result.stderr


def test_the_progress_lines_tell_a_queued_trial_from_a_starting_and_a_running_one():
    episode = {"episode": 3, "score_mean": 1.5, "score_trailing_mean": 1.25}
    assert _progress_line("a", {}, 5) == "  a: waiting for a free CPU"
    assert _progress_line("a", {"episode": None, "node": "n"}, 5) == "  a: starting"
    assert _progress_line("a", {"episode": episode, "node": "n"}, 5) == (
        "  a: episode 3/5, score 1.50, trailing 1.25"
    )


# -- on an embedded local Ray --------------------------------------------------------------


def test_a_local_sweep_runs_its_trials_skips_finished_ones_and_resumes_a_larger_budget(tmp_path):
    path = sweep_file(tmp_path)
    first = sweep(path, "--results-dir", tmp_path / "results")
    assert first.returncode == 0, first.stderr
    root = tmp_path / "results" / "tiny"
    for name in ("variant-vanilla_seed-0", "variant-three_points_seed-0"):
        run = root / name
        assert {"config.yaml", "metrics.jsonl", "checkpoints", "trial.json"} <= {
            p.name for p in run.iterdir()
        }
        assert [r["episode"] for r in read_records(run / "metrics.jsonl", "episode")] == [1, 2]
        info = json.loads((run / "trial.json").read_text())
        assert info["episodes"] == 2 and info["final_eval"] is not None
        assert f"finished {name}" in first.stderr
    assert "variant=three_points (1 seeds, 2 episodes)" in first.stderr  # the summary
    again = sweep(path, "--results-dir", tmp_path / "results")
    assert "2 finished already, 0 to run" in again.stderr
    longer = sweep_file(tmp_path, trial={"episodes": 3})
    third = sweep(longer, "--results-dir", tmp_path / "results")
    assert third.returncode == 0, third.stderr
    run = root / "variant-three_points_seed-0"
    assert [r["episode"] for r in read_records(run / "metrics.jsonl", "episode")] == [1, 2, 3]
    assert "resumed from" in (run / "reacher-train.log").read_text()
    summary = subprocess.run([str(BIN / "reacher-sweep"), "summarize", str(root), "--plot",
                              str(tmp_path / "p.png")], capture_output=True, text=True)  # fmt: skip
    assert summary.returncode == 0 and "vs baseline, final" in summary.stdout
    assert (tmp_path / "p.png").stat().st_size > 10_000


def reacher_train_pid(run_id):
    for entry in Path("/proc").iterdir():
        try:
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
        except (OSError, ValueError):
            continue
        if any(b"reacher-train" in part for part in cmdline) and run_id.encode() in cmdline:
            return int(entry.name)
    return None


def test_a_trial_whose_process_is_killed_is_retried_from_its_checkpoint_to_the_same_result(
    tmp_path,
):
    # vanilla: the retry is the subject here, profiling in a sweep is the local sweep's
    path = sweep_file(tmp_path, name="killed", grid={"train.seed": [4]},
                      trial={"episodes": 5, "eval_episodes": 0},
                      extra={"profiling.variant": "vanilla"})  # fmt: skip
    run = tmp_path / "results" / "killed" / "seed-4"
    killed = []

    def kill_after_the_second_checkpoint():
        deadline = time.time() + 300
        while time.time() < deadline and not killed:
            if (run / "checkpoints" / "episode-000002").exists():
                pid = reacher_train_pid("seed-4")
                if pid:
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
            time.sleep(0.05)

    killer = threading.Thread(target=kill_after_the_second_checkpoint)
    killer.start()
    result = sweep(path, "--results-dir", tmp_path / "results")
    killer.join()
    assert killed and result.returncode == 0, result.stderr
    commands = [line for line in (run / "reacher-train.log").read_text().splitlines()
                if line.startswith("$ ")]  # fmt: skip
    assert len(commands) == 2 and commands[1].endswith("--resume")  # retried, resumed
    # the same run, never killed
    reference = subprocess.run(
        [str(BIN / "reacher-train"), "--results-dir", str(tmp_path / "ref"), "--run-id", "r",
         "--seed", "4", "--episodes", "5", *[x for k, v in TINY.items()
                                             for x in ("--set", f"{k}={json.dumps(v)}")],
         "--set", "train.torch_threads=1", "--set", "profiling.variant=vanilla"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert reference.returncode == 0, reference.stderr
    assert curve(run) == curve(tmp_path / "ref" / "r")


# -- on a cluster of two nodes -------------------------------------------------------------


# as the README tells a cluster's users: Ray listens on every interface, so with its token
# authentication (the token in ~/.ray/auth_token, on this one machine)
RAY_ENV = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "token"}


def start_ray_node(*args):
    """``ray start ... --block``, returned once it says the node is up (it prints that after
    starting its servers; a fixed wait would be too short on a loaded machine, too long on a
    quiet one); the rest of its output is drained so that it never blocks on a full pipe."""
    node = subprocess.Popen([str(BIN / "ray"), "start", *args, "--num-cpus", "1",
                             "--node-ip-address", "127.0.0.1", "--block", "--disable-usage-stats"],
                            env=RAY_ENV, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)  # fmt: skip
    seen = []
    for line in node.stdout:
        seen.append(line)
        if "Ray runtime started" in line:
            threading.Thread(target=node.stdout.read, daemon=True).start()
            return node
    raise AssertionError("ray start exited:\n" + "".join(seen))


def test_a_sweep_on_a_two_node_cluster_runs_trials_on_both(tmp_path):
    port = free_port()
    nodes = [start_ray_node("--head", "--port", str(port), "--include-dashboard", "false")]
    try:
        nodes.append(start_ray_node("--address", f"127.0.0.1:{port}"))
        path = sweep_file(tmp_path, name="two", grid={"train.seed": [0, 1]},
                          trial={"episodes": 2, "eval_episodes": 0},
                          extra={"profiling.variant": "vanilla"})  # fmt: skip
        result = sweep(path, "--results-dir", tmp_path / "results", "--address",
                       f"127.0.0.1:{port}", env=RAY_ENV)  # fmt: skip
        assert result.returncode == 0, result.stderr
        infos = [
            json.loads(p.read_text()) for p in (tmp_path / "results" / "two").glob("*/trial.json")
        ]
        assert len(infos) == 2 and len({i["node"] for i in infos}) == 2  # one trial per node
    finally:
        stop_ray_nodes(nodes)


def stop_ray_nodes(nodes, grace=3.0):
    """SIGTERM to each node's process group (``ray start --block`` stops what it started),
    then SIGKILL to what is left after ``grace`` seconds: the head's autoscaler monitor and
    GCS otherwise linger some 30 s, retrying a cluster that is going away."""
    for node in nodes:
        os.killpg(node.pid, signal.SIGTERM)
    deadline = time.monotonic() + grace
    for node in nodes:
        try:
            node.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(node.pid, signal.SIGKILL)
        except ProcessLookupError:
            continue
        node.wait(timeout=60)
