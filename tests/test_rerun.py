"""The Rerun dashboard: the recording read back, resumed runs, and the web viewer as a browser
shows it."""

import os
import signal
import subprocess
import time

import numpy as np
import psutil
import pytest
import rerun.chunk as rc
from browser import Browser, chromium_path, count_color, save_png
from helpers import BIN, recording, view_names
from ports import free_port, is_free

from reacher_agent.metrics.jsonl import read_records
from reacher_agent.metrics.rerun_sink import CANDIDATE_COLORS, RerunSink
from reacher_agent.run.checkpoint import load_checkpoint

FAST = [
    "--set", "ddpg.actor_hidden=[32]", "--set", "ddpg.critic_hidden=[32]",
    "--set", "ddpg.buffer_size=30000", "--set", "ddpg.update_every=50",
    "--set", "env.num_arms=4", "--set", "train.torch_threads=1",
    "--set", "profiling.voters=2", "--set", "profiling.eval_episodes=1",
    "--set", "profiling.every_episodes=1", "--set", "profiling.final_episodes=0",
]  # fmt: skip


def train(tmp_path, *args):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), *FAST, *args]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return result


def metrics(run, event):
    return read_records(run / "metrics.jsonl", event)


def test_recording_holds_the_episode_means_and_profiling_winners_of_metrics(tmp_path):
    result = train(tmp_path, "--run-id", "r", "--episodes", "3", "--rerun", "save",
                   "--set", "profiling.final_episodes=1")  # fmt: skip
    run = tmp_path / "r"
    rrd = run / "r.rrd"
    assert f"open with: rerun {rrd}" in result.stderr
    rows, reader = recording(rrd)
    means = sorted((ep, v[0]) for ep, v in rows["/returns/episode_mean"])
    assert means == [(r["episode"], r["score_mean"]) for r in metrics(run, "episode")]
    decisions = sorted((ep, text[0]) for ep, text in rows["/profiling/decision"])
    assert decisions == [(r["episode"], r["winner"]) for r in metrics(run, "profiling")]
    # the final round: each candidate's score at the last episode (round 3 accepted at 3)
    [final] = metrics(run, "final")
    assert rows["/profiling/final/last"] == [(3, [final["candidates"][-1]["score"]])]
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
    names = view_names(reader)
    assert {"Returns", "Profiling rounds", "Ballots", "Arms", "Per-arm returns (4)"} <= names
    ballots = {ep: v[0] for ep, v in rows["/profiling_ballots/new"]}
    assert ballots == {r["episode"]: r["ballots"]["new"] for r in metrics(run, "profiling")}
    # each candidate's spread: its lowest and highest voter's mean over the E rollouts
    for end, pick in (("lowest", min), ("highest", max)):
        spread = {ep: v[0] for ep, v in rows[f"/profiling/voters/mix/{end}"]}
        assert spread == {r["episode"]: pytest.approx(pick(r["scores"]["mix"]))
                          for r in metrics(run, "profiling")}  # fmt: skip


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


def colored(image, rgb, tolerance=30):
    """Where ``image`` is within ``tolerance`` of ``rgb``: a boolean [h, w] mask."""
    diff = np.abs(image.astype(np.int16) - np.array(rgb, dtype=np.int16))
    return (diff <= tolerance).all(axis=-1)


def episode_record(e):
    return {
        "event": "episode", "episode": e, "env_steps": 1000 * e,
        "scores": [0.9 * e, e, 0.8 * e, 1.1 * e], "score_mean": 0.95 * e,
        "score_trailing_mean": 0.5 * e,
        "episode_time": 5.0, "decisions": 1000, "time": {"env": 0.5, "act": 0.3, "learn": 4.2},
        "losses": {"critic_loss": 0.01, "q": 1.0, "actor_loss": -1.0},
    }  # fmt: skip


def profiling_record(e, old_at_0=False):
    k = e // 10  # a round every 10 episodes: mix scored between old and new, new wins 2-0
    scores = {"old": [0.0, 0.0] if old_at_0 else [5.0 + k, 6.0 + k],
              "new": [10.0 + 3 * k, 12.0 + 3 * k], "mix": [8.0 + 2 * k, 9.0 + 2 * k]}  # fmt: skip
    return {"event": "profiling", "round": k, "episode": e, "lambda": 0.75, "scores": scores,
            "ballots": {"old": 0, "new": 2, "mix": 0}, "winner": "new"}  # fmt: skip


@pytest.mark.skipif(
    chromium_path() is None and not os.environ.get("REACHER_REQUIRE_CHROMIUM"),
    reason="needs Debian's chromium (.ci/run installs it and requires this test)",
)
def test_web_viewer_on_loopback_shows_the_returns_and_profiling_plots(tmp_path):
    web, grpc = free_port(), free_port()
    sink = RerunSink("serve", "web-test", num_arms=4, path=tmp_path / "w.rrd", web_port=web,
                     grpc_port=grpc)  # fmt: skip
    try:
        # a run of two rounds, the first with old at 0 as a real first round has it: the
        # rounds must sit inside the profiling views, not on their edges
        for e in range(1, 26):
            sink.write(episode_record(e))
            if e % 10 == 0:
                sink.write(profiling_record(e, old_at_0=e == 10))
        sink.live.flush()
        listening = {
            c.laddr.port: c.laddr.ip
            for c in psutil.net_connections("tcp")
            if c.status == psutil.CONN_LISTEN and c.laddr.port in (web, grpc)
        }
        assert listening == {web: "127.0.0.1", grpc: "127.0.0.1"}  # loopback only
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
        # below it, left: each round's candidates as points (a legend dot is about 40 pixels),
        # and beside them the ballots in a view of their own, so a 0-2 count and a 0-40 score
        # do not share an axis
        middle = image[h // 3 : 2 * h // 3]
        profiling_view, ballots_view = middle[:, : w // 3], middle[:, w // 3 : w // 2]
        assert count_color(profiling_view, CANDIDATE_COLORS["mix"], tolerance=30) >= 100
        assert count_color(ballots_view, CANDIDATE_COLORS["new"], tolerance=30) >= 100
        # each round inside the plot: its candidates' columns away from the view's sides (the
        # axis runs from episode 0 to 10 past the latest: the rounds at 10 and 20 of 25 lie
        # near 30% and 57% of its width), every candidate of both rounds drawn whole
        for view, color in ((profiling_view, "mix"), (ballots_view, "new")):
            columns = np.flatnonzero(colored(view, CANDIDATE_COLORS[color]).sum(axis=0) >= 3)
            inner = columns[(columns > 0.15 * view.shape[1]) & (columns < 0.85 * view.shape[1])]
            assert len(inner) >= 2 and inner.max() - inner.min() > 0.15 * view.shape[1], (
                f"the rounds are not inside the {color} plot; see {tmp_path / 'viewer.png'}"
            )
    finally:
        sink.close()


# -- viewers that go away, viewers that must not stay --------------------------------------


def processes_with(text):
    return [
        p for p in psutil.process_iter(["cmdline"]) if text in " ".join(p.info["cmdline"] or [])
    ]


def start_train(tmp_path, *args):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), *FAST, *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_episodes(run, n, proc, seconds=240):
    deadline = time.time() + seconds
    while time.time() < deadline and proc.poll() is None:
        if (run / "metrics.jsonl").exists() and len(metrics(run, "episode")) >= n:
            return
        time.sleep(0.1)


@pytest.mark.parametrize("stop", [None, signal.SIGINT, signal.SIGTERM], ids=["end", "int", "term"])
def test_serve_mode_stops_its_web_viewer_with_the_run(tmp_path, stop):
    web, grpc = free_port(), free_port()
    flags = ["--run-id", "s", "--episodes", "30" if stop else "1", "--rerun", "serve",
             "--set", f"rerun.web_port={web}", "--set", f"rerun.grpc_port={grpc}"]  # fmt: skip
    proc = start_train(tmp_path, *flags)
    if stop:
        wait_for_episodes(tmp_path / "s", 1, proc)
        assert processes_with(f"--web-viewer-port {web}")  # the viewer is up meanwhile
        proc.send_signal(stop)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode in (0, 128 + (stop or 0)), stderr
    assert "Rerun web viewer: http://127.0.0.1:" in stderr
    assert processes_with(f"--web-viewer-port {web}") == []  # nothing left behind
    assert is_free(web) and is_free(grpc)


def test_a_kept_web_viewer_outlives_the_run_and_says_how_to_stop_it(tmp_path):
    web, grpc = free_port(), free_port()
    result = train(tmp_path, "--run-id", "k", "--episodes", "1", "--rerun", "serve",
                   "--set", f"rerun.web_port={web}", "--set", f"rerun.grpc_port={grpc}",
                   "--set", "rerun.keep_viewer=true")  # fmt: skip
    [viewer] = processes_with(f"--web-viewer-port {web}")
    try:
        assert f"stop it with: kill {viewer.pid}" in result.stderr
    finally:
        viewer.kill()


def test_a_viewer_that_is_not_there_gets_one_warning_and_the_recording_is_complete(tmp_path):
    port = free_port()
    result = train(tmp_path, "--run-id", "c", "--episodes", "2", "--rerun", "connect",
                   "--rerun-url", f"rerun+http://127.0.0.1:{port}/proxy")  # fmt: skip
    assert result.stderr.count("could not be reached") == 1, result.stderr
    assert "2 episodes, not solved" in result.stderr and "Traceback" not in result.stderr
    rows, _ = recording(tmp_path / "c" / "c.rrd")
    assert sorted(ep for ep, _ in rows["/returns/episode_mean"]) == [1, 2]


def test_a_viewer_that_stops_mid_run_costs_the_run_nothing(tmp_path):
    from reacher_agent.metrics.rerun_live import viewer_binary

    port = free_port()
    serve = [viewer_binary(), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)]
    viewer = subprocess.Popen(serve, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(2)
        proc = start_train(tmp_path, "--run-id", "m", "--episodes", "3", "--rerun", "connect",
                           "--rerun-url", f"rerun+http://127.0.0.1:{port}/proxy")  # fmt: skip
        wait_for_episodes(tmp_path / "m", 1, proc)
        viewer.kill()  # closed, asleep, a network change
        _, stderr = proc.communicate(timeout=240)
    finally:
        viewer.kill()
    assert proc.returncode == 0, stderr
    assert "3 episodes, not solved" in stderr and "Traceback" not in stderr
    rows, _ = recording(tmp_path / "m" / "m.rrd")
    assert sorted(ep for ep, _ in rows["/returns/episode_mean"]) == [1, 2, 3]


def test_what_is_logged_while_the_viewer_connects_reaches_it_in_order():
    from reacher_agent.metrics.rerun_live import LiveStream, viewer_binary
    from reacher_agent.metrics.rerun_sink import APPLICATION_ID, blueprint

    port = free_port()
    live = LiveStream(APPLICATION_ID, "order", f"rerun+http://127.0.0.1:{port}/proxy", blueprint(4))
    calls = []

    class Recorder:  # stands in for the stream, to see what it is handed and when
        def __getattr__(self, method):
            return lambda *args, **kwargs: calls.append((method, args))

    real, live.stream = live.stream, Recorder()
    live.set_time("episode", sequence=1)
    live.log("returns/episode_mean", 1.0)
    assert calls == []  # set_sinks still waits: no viewer yet
    serve = [viewer_binary(), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)]
    viewer = subprocess.Popen(serve, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert live.connected(wait=30)
        live.log("returns/episode_mean", 2.0)
        assert calls == [("set_time", ("episode",)), ("log", ("returns/episode_mean", 1.0)),
                         ("log", ("returns/episode_mean", 2.0))]  # fmt: skip
        real.disconnect()
    finally:
        viewer.kill()
