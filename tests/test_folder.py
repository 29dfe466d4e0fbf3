"""A run's folder (reacher_agent.run.folder): its layout, the checkpoints and kept models
found in it, its lock, and what --resume and --force do with what it holds."""

import os

import pytest

from reacher_agent.run.folder import (
    RunError,
    RunLock,
    RunPaths,
    held_by,
    list_checkpoints,
    model_file_name,
    prepare_run,
)


def test_the_layout_is_mlagents_learns():
    paths = RunPaths.of("results", "first")
    assert paths.config.as_posix() == "results/first/config.yaml"
    assert paths.model("Reacher?team=0").name == "Reacher.onnx"
    assert paths.behavior("Reacher?team=0").as_posix() == "results/first/Reacher"
    assert paths.kept_model("Reacher?team=0", 50).as_posix() == (
        "results/first/Reacher/Reacher-episode-000050.onnx")  # fmt: skip
    assert (
        paths.rerun.name == "first.rrd" and model_file_name("ReacherBrain") == "ReacherBrain.onnx"
    )


def test_checkpoints_and_kept_models_are_found_in_episode_order_and_nothing_else(tmp_path):
    paths = RunPaths(tmp_path)
    for name in ("episode-000100", "episode-000020", "episode-000005.partial", "notes"):
        (paths.checkpoints / name).mkdir(parents=True)
    assert [p.name for p in list_checkpoints(paths.checkpoints)] == [
        "episode-000020", "episode-000100",
    ]  # fmt: skip
    assert list_checkpoints(tmp_path / "none") == []
    kept = paths.behavior("Reacher?team=0")
    kept.mkdir()
    for name in (
        "Reacher-episode-000030.onnx",
        "Reacher-episode-000010.onnx",
        "Other-episode-1.onnx",
    ):
        (kept / name).touch()
    assert [e for e, _ in paths.kept_models()] == [10, 30]


def test_a_file_names_the_run_it_belongs_to(tmp_path):
    paths = RunPaths(tmp_path / "run")
    (paths.checkpoints / "episode-000010").mkdir(parents=True)
    paths.config.write_text("{}")
    model = paths.kept_model("Reacher?team=0", 10)
    model.parent.mkdir()
    model.touch()
    assert RunPaths.holding(paths.model("Reacher")) == paths
    assert RunPaths.holding(paths.checkpoints / "episode-000010" / "Reacher.onnx") == paths
    assert RunPaths.holding(model) == paths
    assert RunPaths.holding(tmp_path / "elsewhere.onnx") is None


def test_the_lock_names_its_holder_and_is_gone_with_it(tmp_path):
    paths = RunPaths(tmp_path)
    lock = RunLock(paths)
    assert held_by(paths) is None
    lock.acquire()
    assert held_by(paths) == os.getpid()
    other = RunLock(paths)
    with pytest.raises(RunError, match=f"is in use by process {os.getpid()}"):
        other.acquire()
    lock.release()
    assert held_by(paths) is None
    other.acquire()
    other.release()


def test_resume_and_force_decide_what_happens_to_a_folder_with_data(tmp_path):
    with pytest.raises(RunError, match="nothing to resume"):
        prepare_run(tmp_path, "new", resume=True, force=False)
    started = prepare_run(tmp_path, "new", resume="auto", force=False)
    assert started.resume is False and "held no run: starting it" in started.note
    started.paths.metrics.write_text("{}\n")
    started.lock.release()
    with pytest.raises(RunError, match="It has no checkpoint yet: use --resume to start it over"):
        prepare_run(tmp_path, "new", resume=False, force=False)
    over = prepare_run(tmp_path, "new", resume=True, force=False)  # no checkpoint: over
    assert over.resume is False and not over.paths.metrics.exists()
    (over.paths.checkpoints / "episode-000010").mkdir(parents=True)
    over.lock.release()
    again = prepare_run(tmp_path, "new", resume=True, force=False)
    assert again.resume is True and again.note is None
    again.lock.release()
    forced = prepare_run(tmp_path, "new", resume=False, force=True)
    assert forced.resume is False and not forced.paths.checkpoints.exists()
    assert forced.paths.lock.exists()  # the folder stays, held
    forced.lock.release()
