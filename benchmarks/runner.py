"""The one way the benchmarks and studies run ``reacher-train``: a command made from a results
folder, a run id, its flags and its config values; run at once or started in the background;
its records read back. And the programs' first step: the CPU's code paths, chosen before torch
loads (as every command of the package does).

    run = Train(results, "seed-0", ["--episodes", "3", "--rerun", "off"], ["ddpg.n_step=3"])
    run.run()                         # reacher-train ... --set ddpg.n_step=3
    episodes = run.records("episode")
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from reacher_agent.metrics.jsonl import read_records

BIN = Path(sys.executable).parent
# reacher-train from a tree of its own (another commit's, the folder on PYTHONPATH): the same
# entry point the console script runs
ENTRY = (
    "import sys; from reacher_agent.cli.train import entry; sys.argv[0] = 'reacher-train'; entry()"
)


SETTING = re.compile(
    r"^(?P<every>\d+)x(?P<steps>\d+)(?:-b(?P<batch>\d+))?(?:-h(?P<hidden>\d+(?:x\d+)*))?"
    r"(?:-n(?P<n>\d+))?(?:-t(?P<tau>[\d.]+))?(?:-e(?P<early>\d+))?$"
)


def setting_values(setting: str) -> list[str]:
    """The config values a setting's name stands for, as the studies name them:
    ``EVERYxSTEPS`` (``ddpg.update_every`` x ``ddpg.gradient_steps``), then optionally
    ``-bBATCH`` (``ddpg.batch_size``), ``-hSIZES`` (the hidden layers of actor and critic,
    ``h256x128``), ``-nN`` (``ddpg.n_step``), ``-tTAU`` (``ddpg.tau``) and ``-eE``
    (``ddpg.early_update_every``, with ``ddpg.early_score`` 30): ``4x1``,
    ``4x1-b256-h128x128-n3``, ``8x1-b256-h128x128-n3-t0.02-e2`` (the default since 2026-12-25).
    Without ``-t`` and ``-e`` a name means what every study's settings before those ran with,
    whatever the default is now: tau 0.005 and no early schedule (so ``4x1-b256-h128x128-n3``
    is the previous default, as in issue 48's records)."""
    match = SETTING.match(setting)
    if match is None:
        raise SystemExit(
            f"a setting is EVERYxSTEPS[-bBATCH][-hSIZES][-nN][-tTAU][-eE], not {setting!r}"
        )
    sets = [f"ddpg.update_every={match['every']}", f"ddpg.gradient_steps={match['steps']}"]
    if match["batch"]:
        sets.append(f"ddpg.batch_size={match['batch']}")
    if match["hidden"]:
        sizes = "[" + match["hidden"].replace("x", ",") + "]"
        sets += [f"ddpg.actor_hidden={sizes}", f"ddpg.critic_hidden={sizes}"]
    if match["n"]:
        sets.append(f"ddpg.n_step={match['n']}")
    sets.append(f"ddpg.tau={match['tau'] or 0.005}")
    sets.append(f"ddpg.early_update_every={match['early'] or 'null'}")
    return sets


def choose_cpu_paths(argv: Sequence[str] = sys.argv) -> None:
    """The program's code paths (``train.reproducibility``: ``--reproducibility`` if the program
    takes it, else ``machine``), chosen before torch loads: call it before importing torch."""
    from reacher_agent.host import cpu_paths

    choice = argv[argv.index("--reproducibility") + 1] if "--reproducibility" in argv else "machine"
    cpu_paths.choose(choice)


@dataclass
class Train:
    """One ``reacher-train`` run of the benchmarks.

    Args:
        results: its ``--results-dir``.
        run_id: its ``--run-id``; the run's folder is ``results / run_id``.
        args: its other flags (``--episodes 3``, ``--rerun off``, ...).
        sets: config values, each given as ``--set``.
        code: a tree whose ``reacher-train`` runs (on ``PYTHONPATH``), instead of this one's.
        bin: the folder of the ``reacher-train`` to run (another checkout's virtual
            environment); this one's by default.
    """

    results: Path
    run_id: str
    args: Sequence[str] = ()
    sets: Sequence[str] = ()
    code: Path | None = None
    bin: Path = BIN
    env: dict[str, str] = field(default_factory=dict)  # environment variables to set ...
    unset: Sequence[str] = ()  # ... and to remove

    @property
    def folder(self) -> Path:
        return Path(self.results) / self.run_id

    def command(self) -> list[str]:
        program = [sys.executable, "-c", ENTRY] if self.code else [str(self.bin / "reacher-train")]
        return [*program, "--results-dir", str(self.results), "--run-id", self.run_id,
                *map(str, self.args), *(x for s in self.sets for x in ("--set", s))]  # fmt: skip

    def environment(self) -> dict[str, str] | None:
        if self.code is not None:  # that tree's code only, nothing of this one's
            return {"PYTHONPATH": str(self.code), "PATH": "/usr/bin:/bin", **self.env}
        if not self.env and not self.unset:
            return None
        return {**{k: v for k, v in os.environ.items() if k not in self.unset}, **self.env}

    def run(self, check: bool = True, log: Path | None = None) -> subprocess.CompletedProcess:
        """Run it to its end (its output kept in the result, not printed; with ``log``, the
        command and its standard error appended to that file as well)."""
        result = run_logged(self.command(), log, self.environment())
        if check and result.returncode != 0:
            raise RuntimeError(f"{' '.join(self.command())} failed:\n{result.stderr[-2000:]}")
        return result

    def start(self) -> subprocess.Popen:
        """Start it in the background (its output discarded); wait on the process."""
        return subprocess.Popen(self.command(), env=self.environment(),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip

    def records(self, event: str | None = None) -> list[dict[str, Any]]:
        """Its ``metrics.jsonl`` records (of one ``event``, if given)."""
        return read_records(self.folder / "metrics.jsonl", event)


def wait(processes: Sequence[subprocess.Popen]) -> None:
    """Wait for runs started together; a failure names its command."""
    for process in processes:
        if process.wait() != 0:
            raise RuntimeError(f"{' '.join(map(str, process.args))} failed")


def run_logged(
    cmd: Sequence[object], log: Path | None = None, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Run ``cmd`` (``BIN / "reacher-eval"``, ...) to its end, its output kept in the result;
    with ``log``, the command, its standard error and its output appended to that file."""
    cmd = [str(part) for part in cmd]
    result = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if log is not None:
        with log.open("a") as out:
            out.write(f"$ {' '.join(cmd)}\n{result.stderr}{result.stdout}")
    return result
