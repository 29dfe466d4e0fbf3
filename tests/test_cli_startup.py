"""The console scripts answer --help and a bad flag or configuration at once: from the argument
parser and the config model, without loading the heavy libraries."""

import subprocess
import sys

import pytest

HEAVY = ("torch", "onnx", "onnxruntime", "ray", "rerun", "mujoco", "mlagents_envs", "scipy")
COMMANDS = ["train", "evaluate", "select", "export", "sweep"]


def loaded_after(module: str, *argv: str) -> tuple[subprocess.CompletedProcess, set[str]]:
    """Run a console script's entry in a fresh interpreter; which heavy modules it loaded."""
    code = (
        "import atexit, sys\n"
        f"heavy = {HEAVY!r}\n"
        "atexit.register(lambda: print('LOADED', *sorted(m for m in heavy if m in sys.modules),"
        " file=sys.stderr))\n"
        f"sys.argv = ['x', *{list(argv)!r}]\n"
        f"from reacher_agent.cli.{module} import entry\n"
        "entry()\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    line = [x for x in result.stderr.splitlines() if x.startswith("LOADED")][-1]
    return result, set(line.split()[1:])


@pytest.mark.parametrize("module", COMMANDS)
def test_help_loads_none_of_the_heavy_libraries(module):
    result, loaded = loaded_after(module, "--help")
    assert result.returncode == 0 and "usage:" in result.stdout
    assert loaded == set()


def test_a_configuration_error_loads_none_of_the_heavy_libraries(tmp_path):
    result, loaded = loaded_after("train", "--results-dir", str(tmp_path), "--set",
                                  "ddpg.lerning_rate=0.1")  # fmt: skip
    assert result.returncode == 2 and "unknown key 'lerning_rate'" in result.stderr
    assert loaded == set()
    resumed, loaded = loaded_after("train", "--results-dir", str(tmp_path), "--resume", "auto",
                                   "--set", "train.episodes=-1")  # fmt: skip
    assert resumed.returncode == 2 and "train.episodes" in resumed.stderr
    assert loaded == set()


def test_a_bad_flag_loads_none_of_the_heavy_libraries():
    result, loaded = loaded_after("sweep", "summarize", "/nonexistent")
    assert result.returncode == 2 and "is not a folder" in result.stderr
    assert loaded == set()
    result, loaded = loaded_after("evaluate", "x", "--episodes", "0")
    assert result.returncode == 2 and "at least 1" in result.stderr
    assert loaded == set()
