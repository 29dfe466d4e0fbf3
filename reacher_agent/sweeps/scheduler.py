"""``reacher-sweep``: a grid of ordinary ``reacher-train`` runs, scheduled on Ray.

The sweep file (its format: :mod:`reacher_agent.sweeps.spec`) names the grid of trials.

Each trial is a Ray task that runs ``reacher-train`` in a process of its own, on whichever node
has the resources, and reports its progress to the driver. A trial that is finished (its
``trial.json`` says so, for the same budget) is skipped when the sweep runs again; one with
checkpoints resumes from the last. A trial whose process is killed or whose node is lost is
retried from its last checkpoint, at most ``max_retries`` times; a configuration error is not
retried. On a cluster every node needs this package installed and the results folder on storage
every node sees.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TextIO

from reacher_agent.metrics.jsonl import read_records
from reacher_agent.run.folder import RunPaths, held_by, list_checkpoints
from reacher_agent.sweeps.spec import SweepSpec, Trial, load_sweep, trial_budget

LOG_FILE = "reacher-train.log"  # the trial's console output, appended attempt by attempt
EXIT_USAGE = 2  # reacher-train's exit code for a bad configuration: not worth a retry


def trial_state(run: RunPaths, budget: int) -> str:
    """``finished`` (for this budget), ``resume`` (it has data: ``--resume`` continues from
    its last checkpoint, or starts it over if it has none) or ``start``."""
    if run.trial.exists():
        try:
            if json.loads(run.trial.read_text()).get("episodes") == budget:
                return "finished"
        except (OSError, ValueError):
            pass
    has_data = run.metrics.exists() or list_checkpoints(run.checkpoints)
    return "resume" if has_data else "start"


def trial_command(spec: SweepSpec, trial: Trial, results: Path, resume: bool) -> list[str]:
    exe = Path(sys.executable).parent / "reacher-train"
    cmd = [str(exe), "--results-dir", str(results), "--run-id", trial.name]
    if spec.base is not None and not resume:  # a resumed run reads its own config.yaml
        cmd += ["--config", str(spec.base)]
    for override in trial.overrides:
        cmd += ["--set", override]
    return [*cmd, "--resume"] if resume else cmd


class TrialInterrupted(RuntimeError):
    """A trial's process was killed or stopped before its end: worth a retry."""


class TrialFailed(RuntimeError):
    """A trial that cannot run as configured (reacher-train exited 2): not retried."""


def last_episode(run: RunPaths) -> dict[str, Any] | None:
    if not run.metrics.exists():
        return None
    try:
        episodes = read_records(run.metrics, "episode")
    except ValueError:  # a line being written
        return None
    return episodes[-1] if episodes else None


def run_trial(spec: SweepSpec, trial: Trial, results: Path, board: Any) -> dict[str, Any]:
    """One attempt at a trial (a Ray task's body): run ``reacher-train`` to the budget,
    reporting progress to ``board``; write ``trial.json`` when it is done."""
    import ray

    run = RunPaths.of(results, trial.name)
    budget = trial_budget(spec, trial)
    state = trial_state(run, budget)
    if state == "finished":
        return json.loads(run.trial.read_text())
    run.root.mkdir(parents=True, exist_ok=True)
    _wait_for_the_folder(run)
    node = ray.get_runtime_context().get_node_id()
    started = time.time()
    with open(run.root / LOG_FILE, "a", encoding="utf-8") as log:
        command = trial_command(spec, trial, results, resume=state == "resume")
        log.write(f"$ {' '.join(command)}\n")
        log.flush()
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)
        try:
            while process.poll() is None:
                time.sleep(1.0)
                board.update.remote(trial.name, {"episode": last_episode(run), "node": node})
        except KeyboardInterrupt:  # the sweep was stopped: let the run save a checkpoint
            process.send_signal(signal.SIGTERM)
            process.wait(timeout=60)
            raise
    if process.returncode == EXIT_USAGE:
        raise TrialFailed(f"trial {trial.name}: reacher-train refused to run; see {log.name}")
    if process.returncode != 0:
        raise TrialInterrupted(
            f"trial {trial.name}: reacher-train exited with {process.returncode} ({log.name})"
        )
    final_eval = _final_eval(run, spec.trial.eval_episodes) if spec.trial.eval_episodes else None
    last = last_episode(run) or {}
    solved = read_records(run.metrics, "solved")
    result = {
        "trial": trial.name,
        "point": trial.point,
        "episodes": budget,
        "episodes_done": last.get("episode"),
        "score_mean": last.get("score_mean"),
        "score_trailing_mean": last.get("score_trailing_mean"),
        "solved_episode": solved[0]["episode"] if solved else None,
        "wall_time": last.get("wall_time"),
        "final_eval": final_eval,
        "node": node,
        "attempt_seconds": time.time() - started,
    }
    partial = run.trial.with_name(run.trial.name + ".partial")
    partial.write_text(json.dumps(result, indent=1))
    os.replace(partial, run.trial)
    return result


def _wait_for_the_folder(run: RunPaths, seconds: float = 120.0) -> None:
    """A retried trial can start while its old process still saves its last checkpoint: wait
    for the run folder's lock (reacher_agent.run.folder.RunLock) to be free."""
    deadline = time.monotonic() + seconds
    while held_by(run) is not None and time.monotonic() < deadline:
        time.sleep(0.5)


def _final_eval(run: RunPaths, episodes: int) -> float:
    """The mean score of the run's final policy over ``episodes`` deterministic episodes."""
    exe = Path(sys.executable).parent / "reacher-eval"
    out = subprocess.run([str(exe), str(run.root), "--episodes", str(episodes)],
                         capture_output=True, text=True, check=True)  # fmt: skip
    return float(out.stdout.strip().splitlines()[-1].rsplit(":", 1)[1])


def _finished_line(r: Mapping[str, Any]) -> str:
    solved = f"solved at {r['solved_episode']}" if r["solved_episode"] else "not solved"
    final = "" if r.get("final_eval") is None else f", final policy {r['final_eval']:.2f}"
    return (
        f"finished {r['trial']}: {r['episodes_done']} episodes, last score "
        f"{r['score_mean']:.2f}, {solved}{final}, {r['wall_time'] / 60:.1f} min"
    )


def _progress_line(name: str, info: Mapping[str, Any], budget: int) -> str:
    if not info:  # not on the board yet: Ray has not started it (all CPUs taken)
        return f"  {name}: waiting for a free CPU"
    episode = info.get("episode")
    if not episode:
        return f"  {name}: starting"
    return (
        f"  {name}: episode {episode['episode']}/{budget}, score {episode['score_mean']:.2f}, "
        f"trailing {episode['score_trailing_mean']:.2f}"
    )


def run_sweep(
    sweep_file: Path,
    results_dir: Path,
    address: str | None = None,
    stream: TextIO | None = None,
    report_every: float = 30.0,
) -> int:
    """Run a sweep file's unfinished trials on Ray (a local instance, or the cluster at
    ``address``); returns a process exit code."""
    stream = stream or sys.stderr
    spec, trials = load_sweep(sweep_file)
    results = (Path(results_dir) / spec.name).resolve()
    results.mkdir(parents=True, exist_ok=True)
    budgets = {t.name: trial_budget(spec, t) for t in trials}
    todo = [t for t in trials if trial_state(RunPaths.of(results, t.name), budgets[t.name])
            != "finished"]  # fmt: skip

    def say(text: str) -> None:
        print(text, file=stream, flush=True)

    say(f"sweep {spec.name!r}: {len(trials)} trials in {results}; "
        f"{len(trials) - len(todo)} finished already, {len(todo)} to run")  # fmt: skip
    failed: list[str] = []
    if todo:
        failed = _schedule(spec, todo, results, budgets, address, say, report_every)
    from reacher_agent.sweeps.report import format_table
    from reacher_agent.sweeps.study import summarize

    try:
        say(format_table(summarize(results)))
    except ValueError as error:
        say(f"no summary: {error}")
    if failed:
        say(f"{len(failed)} trials did not finish: {', '.join(failed)}; run the same command "
            "again to continue them")  # fmt: skip
        return 1
    return 0


def _schedule(spec, todo, results, budgets, address, say, report_every) -> list[str]:
    import ray

    _start_ray(address)
    try:
        Board = ray.remote(num_cpus=0)(_Board)
        board = Board.remote()
        task = ray.remote(run_trial).options(
            num_cpus=spec.trial.cpus,
            num_gpus=spec.trial.gpus,
            max_retries=spec.trial.max_retries,
            retry_exceptions=[TrialInterrupted],
        )
        pending = {task.remote(spec, t, results, board): t for t in todo}
        failed: list[str] = []
        last_report = time.monotonic()
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
                for ref in done:
                    trial = pending.pop(ref)
                    try:
                        say(_finished_line(ray.get(ref)))
                    except (ray.exceptions.RayError, TrialFailed, TrialInterrupted) as error:
                        failed.append(trial.name)
                        say(f"failed {trial.name}: {str(error).strip().splitlines()[-1]}")
                if time.monotonic() - last_report >= report_every and pending:
                    last_report = time.monotonic()
                    snapshot = ray.get(board.snapshot.remote())
                    for trial in pending.values():
                        info = snapshot.get(trial.name, {})
                        say(_progress_line(trial.name, info, budgets[trial.name]))
        except KeyboardInterrupt:
            say("stopping the sweep: the running trials save a checkpoint (run the same "
                "command again to continue)")  # fmt: skip
            for ref in pending:
                ray.cancel(ref)
            ray.wait(list(pending), num_returns=len(pending), timeout=60)
            raise
        return failed
    finally:
        ray.shutdown()


class _Board:
    """Where trials report their progress (a Ray actor: it works across nodes)."""

    def __init__(self) -> None:
        self.progress: dict[str, dict[str, Any]] = {}

    def update(self, name: str, info: dict[str, Any]) -> None:
        self.progress[name] = info

    def snapshot(self) -> dict[str, dict[str, Any]]:
        return self.progress


def _start_ray(address: str | None) -> None:
    import ray

    if address:
        ray.init(address=address, logging_level="warning", log_to_driver=False)
        return
    # An embedded local instance, on loopback addresses where Ray lets us choose; its servers
    # still listen on every interface (Ray 2.61 has no option against that), so it runs with
    # Ray's token authentication: only processes holding ~/.ray/auth_token can connect.
    os.environ.setdefault("RAY_AUTH_MODE", "token")
    ray.init(
        address="local",  # a new instance of its own, never a cluster found on the machine
        include_dashboard=False,
        _node_ip_address="127.0.0.1",
        logging_level="warning",
        log_to_driver=False,
    )
