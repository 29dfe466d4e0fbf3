"""The Rerun dashboard: the recording read back, resumed runs, and the web viewer as a browser
shows it."""

import os
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
import rerun.chunk as rc
from browser import Browser, chromium_path, count_color, save_png

from reacher_agent.checkpoint import load_checkpoint
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.metrics.rerun_sink import RerunSink

BIN = Path(sys.executable).parent
FAST = [
    "--set", "ddpg.actor_hidden=[32]", "--set", "ddpg.critic_hidden=[32]",
    "--set", "ddpg.buffer_size=30000", "--set", "ddpg.update_every=50",
    "--set", "env.num_arms=4", "--set", "train.torch_threads=1",
    "--set", "profiling.voters=2", "--set", "profiling.eval_episodes=1",
    "--set", "profiling.every_episodes=1",
]  # fmt: skip


def train(tmp_path, *args):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), *FAST, *args]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return result


def metrics(run, event):
    return read_records(run / "metrics.jsonl", event)


def recording(path):
    """entity path -> list of (episode, values) rows, plus the store entries."""
    reader = rc.RrdReader(path)
    rows: dict[str, list] = {}
    for chunk in reader.stream().to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "episode" not in names:
            continue
        value_col = next((n for n in names if n.endswith((":scalars", ":text", ":strips"))), None)
        if value_col is None:
            value_col = next(n for n in names if ":" in n)
        for ep, value in zip(
            batch.column("episode").to_pylist(), batch.column(value_col).to_pylist(), strict=True
        ):
            rows.setdefault(chunk.entity_path, []).append((ep, value))
    return rows, reader


def test_recording_holds_the_episode_means_and_profiling_winners_of_metrics(tmp_path):
    result = train(tmp_path, "--run-id", "r", "--episodes", "3", "--rerun", "save")
    run = tmp_path / "r"
    rrd = run / "r.rrd"
    assert f"open with: rerun {rrd}" in result.stderr
    rows, reader = recording(rrd)
    means = sorted((ep, v[0]) for ep, v in rows["/returns/episode_mean"])
    assert means == [(r["episode"], r["score_mean"]) for r in metrics(run, "episode")]
    decisions = sorted((ep, text[0]) for ep, text in rows["/profiling/decision"])
    assert decisions == [(r["episode"], r["winner"]) for r in metrics(run, "profiling")]
    per_arm = dict(rows["/arm_returns"])
    assert len(per_arm[1]) == 4  # one series per arm
    # one episode per profiling round is drawn (here every episode), every 4th decision
    drawn = [ep for ep, _ in rows["/scene/links"]]
    assert {ep: drawn.count(ep) for ep in set(drawn)} == {1: 250, 2: 250, 3: 250}
    [store] = reader.recordings()
    # the id is run state, kept in the checkpoints for a resumed run, not in the config
    state = load_checkpoint(run / "checkpoints" / "episode-000003")
    assert store.recording_id == state["trainer"]["recording_id"] and store.recording_id[:2] == "r-"
    assert "recording_id: null" in (run / "config.yaml").read_text()
    # the default blueprint travels with the recording
    [blueprint] = reader.blueprints()
    names = set()
    for chunk in reader.stream(store=blueprint).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:display_name" in batch.schema.names:
            for value in batch.column("ViewBlueprint:display_name").to_pylist():
                names.update(value or [])
    assert {"Returns", "Profiling rounds", "Arms", "Per-arm returns (4)"} <= names


def test_a_resumed_run_keeps_its_recording_id_and_whole_history(tmp_path):
    train(tmp_path, "--run-id", "res", "--episodes", "2", "--set", "checkpoint.every_episodes=1")
    first_id = rc.RrdReader(tmp_path / "res" / "res.rrd").recordings()[0].recording_id
    train(tmp_path, "--run-id", "res", "--episodes", "3", "--resume")
    rows, reader = recording(tmp_path / "res" / "res.rrd")
    assert reader.recordings()[0].recording_id == first_id
    assert sorted(ep for ep, _ in rows["/returns/episode_mean"]) == [1, 2, 3]


def test_rerun_off_writes_no_recording(tmp_path):
    train(tmp_path, "--run-id", "off", "--episodes", "1", "--rerun", "off")
    assert not (tmp_path / "off" / "off.rrd").exists()


def episode_record(e):
    return {
        "event": "episode", "episode": e, "env_steps": 1000 * e,
        "scores": [0.9 * e, e, 0.8 * e, 1.1 * e], "score_mean": 0.95 * e,
        "score_trailing_mean": 0.5 * e,
        "episode_time": 5.0, "decisions": 1000, "time": {"env": 0.5, "act": 0.3, "learn": 4.2},
        "losses": {"critic_loss": 0.01, "q": 1.0, "actor_loss": -1.0},
    }  # fmt: skip


@pytest.mark.skipif(
    chromium_path() is None and not os.environ.get("REACHER_REQUIRE_CHROMIUM"),
    reason="needs Debian's chromium (.ci/run installs it and requires this test)",
)
def test_web_viewer_on_loopback_shows_the_returns_plot(tmp_path):
    sink = RerunSink(
        "serve", "web-test", num_arms=4, path=tmp_path / "w.rrd", web_port=19090, grpc_port=19876
    )
    try:
        for e in range(1, 41):
            sink.write(episode_record(e))
        sink.rec.flush()
        listening = {
            c.laddr.port: c.laddr.ip
            for c in psutil.net_connections("tcp")
            if c.status == psutil.CONN_LISTEN and c.laddr.port in (19090, 19876)
        }
        assert listening == {19090: "127.0.0.1", 19876: "127.0.0.1"}  # loopback only
        with Browser() as browser:
            browser.goto(sink.viewer_url)
            blue = 0
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and blue < 500:
                time.sleep(3)
                image = browser.screenshot()
                h, w, _ = image.shape
                returns_view = image[: h // 3, : w // 2]  # top left: "Returns"
                blue = count_color(returns_view, (66, 133, 244), tolerance=30)
            save_png(image, tmp_path / "viewer.png")
        # the episode-mean line drawn across the plot, not only its legend dot
        assert blue >= 500, f"returns plot not drawn; see {tmp_path / 'viewer.png'}"
        green = count_color(returns_view, (15, 157, 88), tolerance=30)
        assert green >= 300  # the trailing-100 mean
    finally:
        sink.close()
