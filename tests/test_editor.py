"""Training in the Unity Editor, end to end: ``reacher-train --unity-editor`` listens and says to
press Play before it loads the learner; the stand-in build playing the Editor
(``reacher-standin-build --editor``, started by hand after the trainer) trains a run; its Stop
button leaves a checkpoint and the command that continues; what cannot be an Editor is refused."""

import json
import signal
import socket
import subprocess
import sys
import time

import pytest
from helpers import BIN, FAST, SINKS_OFF
from ports import free_port, is_free

from unity_env.trainer_side.port import BUILD_PORT, EDITOR_PORT

TRAIN = [*FAST, *SINKS_OFF, "--set", "ddpg.learning_starts=2000"]


def start_trainer(tmp_path, *args):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--unity-editor",
           *TRAIN, *args]  # fmt: skip
    return subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)


def wait_for_line(process, text, timeout=60):
    """The first line of ``process``'s standard error that holds ``text``."""
    deadline = time.monotonic() + timeout
    for line in process.stderr:
        if text in line:
            return line
        assert time.monotonic() < deadline, f"no line with {text!r} in {timeout} s"
    raise AssertionError(f"the process ended without a line with {text!r}")


def press_play(port, *args):
    """The Editor's Play button: the stand-in build, as the Editor, connects to ``port``."""
    cmd = [str(BIN / "reacher-standin-build"), "--editor", "--mlagents-port", str(port),
           "--num-arms", "4", *args]  # fmt: skip
    return subprocess.Popen(cmd, stderr=subprocess.DEVNULL)


def episodes(run):
    lines = (run / "metrics.jsonl").read_text().splitlines()
    return [r for r in map(json.loads, lines) if r["event"] == "episode"]


def finish(process, timeout=300):
    _, rest = process.communicate(timeout=timeout)
    return process.returncode, rest


@pytest.fixture
def editor_port():
    if not is_free(EDITOR_PORT):
        pytest.skip(f"port {EDITOR_PORT} is taken on this machine")
    return EDITOR_PORT


def test_the_editor_port_is_5004_and_open_when_the_run_says_press_play(tmp_path, editor_port):
    trainer = start_trainer(tmp_path, "--episodes", "2", "--run-id", "editor")
    try:
        line = wait_for_line(trainer, "press Play")
        assert f"Listening on 127.0.0.1:{editor_port} " in line and "for the Unity Editor" in line
        assert "waiting up to 10 minutes" in line
        socket.create_connection(("127.0.0.1", editor_port), timeout=5).close()
        time.sleep(3)  # a person switches to the Editor
        editor = press_play(editor_port)
        code, rest = finish(trainer)
        assert code == 0, rest
        assert editor.wait(timeout=30) == 0  # told to stop at the run's end, it exits
        assert [e["episode"] for e in episodes(tmp_path / "editor")] == [1, 2]
        assert "the Unity Editor (port 5004) speaks communication API 1.5.0" in rest
    finally:
        trainer.kill()


def test_an_ml_agents_0_4_editor_connecting_to_5005_trains_with_unity_editor_alone(
    tmp_path, editor_port
):
    if not is_free(BUILD_PORT):
        pytest.skip(f"port {BUILD_PORT} is taken on this machine")
    trainer = start_trainer(tmp_path, "--episodes", "2", "--run-id", "editor-0.4")
    editor = None
    try:
        line = wait_for_line(trainer, "press Play")
        assert f"127.0.0.1:{editor_port} (and {BUILD_PORT} for an ML-Agents 0.4 Editor)" in line
        assert "A Play pressed before this line does not connect" in line
        # a 0.4 Editor: its one port is a build's, 5005
        play = ["--editor", "--protocol", "api4", "--num-arms", "4"]
        editor = subprocess.Popen([str(BIN / "reacher-standin-build"), *play], cwd=tmp_path,
                                  stderr=subprocess.DEVNULL)  # fmt: skip
        code, rest = finish(trainer)
        assert code == 0, rest
        assert [e["episode"] for e in episodes(tmp_path / "editor-0.4")] == [1, 2]
        assert "the Unity Editor (port 5005) speaks ML-Agents 0.4 (API-4)" in rest
        assert editor.wait(timeout=30) == 0
    finally:
        trainer.kill()
        if editor is not None:
            editor.kill()


def test_the_editor_prompt_comes_before_the_learner_loads(tmp_path):
    # what makes it answer at once: torch (seconds) is not loaded when it says press Play
    code = (
        "import sys\n"
        "import unity_env.trainer_side.port as port\n"
        "def told(message):\n"
        "    print(message, 'torch loaded:', 'torch' in sys.modules, file=sys.stderr)\n"
        "    sys.exit(0)\n"
        "port.tell_user = told\n"
        f"sys.argv = ['reacher-train', '--results-dir', {str(tmp_path)!r}, '--unity-editor',\n"
        f"            '--base-port', '{free_port()}']\n"
        "from reacher_agent.cli.train import entry\n"
        "entry()\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=60)  # fmt: skip
    assert "press Play in the Unity Editor" in result.stderr
    assert "torch loaded: False" in result.stderr


def test_stop_in_the_editor_leaves_a_checkpoint_and_the_resume_command(tmp_path):
    port = free_port()
    args = ["--episodes", "3", "--run-id", "stopped", "--base-port", str(port)]
    trainer = start_trainer(tmp_path, *args)
    editor = None
    try:
        wait_for_line(trainer, "press Play")
        editor = press_play(port)
        wait_for_line(trainer, "episode 1/3")
        time.sleep(0.5)  # into episode 2
        editor.send_signal(signal.SIGINT)  # Stop
        code, rest = finish(trainer)
        assert code == 1
        assert "the Unity Editor (port" in rest and "stopped playing at decision" in rest
        again = "press Play in the Unity Editor again, then run the same command with --resume"
        assert again in rest
        assert "The run saved" in rest and (tmp_path / "stopped" / "checkpoints").is_dir()
        assert editor.wait(timeout=30) == 0
        assert [e["episode"] for e in episodes(tmp_path / "stopped")] == [1]
        # Play again, and the same command with --resume: on the same port, never another
        resumed = start_trainer(tmp_path, *args, "--resume")
        wait_for_line(resumed, "press Play")
        editor = press_play(port)
        code, rest = finish(resumed)
        assert code == 0, rest
        assert [e["episode"] for e in episodes(tmp_path / "stopped")] == [1, 2, 3]
    finally:
        trainer.kill()
        if editor is not None:
            editor.kill()


def test_an_editor_that_never_plays_ends_the_run_saying_what_to_do(tmp_path):
    result = subprocess.run(
        [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--unity-editor",
         "--base-port", str(free_port()), "--timeout-wait", "1", *SINKS_OFF],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode == 2
    assert "the Unity Editor did not connect to 127.0.0.1:" in result.stderr
    assert "press Play, and run the command again" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize(
    "args, why",
    [
        (["--num-envs", "2"], "Unity Editor, which is one player on one port, so env.num_envs"),
        (["--worker-id", "1"], "connects to one port (worker id 0), so env.unity.worker_id"),
    ],
)
def test_what_the_editor_cannot_be_is_a_configuration_error(tmp_path, args, why):
    result = subprocess.run(
        [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--unity-editor", *args],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 2 and why in result.stderr
