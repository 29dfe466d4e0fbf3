"""Command lines: ``reacher-train``, ``-eval``, ``-select``, ``-export`` and ``-sweep``, a module
each (``reacher_agent.cli.train``, ...). They parse arguments, build a config and call into the
package; they build nothing else. What they share is here.

Flags follow ``mlagents-learn``. A flag that is not given leaves the configuration's value alone
(the defaults live in the configuration, not in the parser). Nothing here, nor in a command's
parser, imports torch, onnx, ray, rerun or mujoco: ``--help`` and a configuration error answer
at once, and each command imports what it runs only once its arguments are good.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path

from reacher_agent.config import ConfigError, read_yaml
from reacher_agent.host import cpu_paths

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2  # a stopped run: 128 + the signal (stopping)
EVAL_SEED = 12345  # reacher-eval's environment seed, unless --seed says otherwise


# rerun's gRPC client logs every failed attempt to reach a viewer that is not there, several a
# second; the Rerun sink says so once itself (at its close)
RERUN_LOG = "warn,re_grpc_client=off,re_sdk::recording_stream=off"


def set_up_process(reproducibility: cpu_paths.Reproducibility = "machine") -> None:
    """What a command sets for its whole process, once its arguments are good and before torch
    and rerun load: the code paths of ``reproducibility`` (:mod:`reacher_agent.host.cpu_paths`;
    ``every_cpu`` also computes on one thread) and rerun's log filter. A value the user set in
    the environment is kept. The library itself sets none of these."""
    cpu_paths.choose(reproducibility)
    os.environ.setdefault("RUST_LOG", RERUN_LOG)
    if reproducibility == "every_cpu":
        import torch

        torch.set_num_threads(1)


def set_up_torch_for_training() -> None:
    """What a command that trains sets in torch for its process, once torch may load: units
    that stop learning leave Adam moments decaying into subnormal floats, which x86 CPUs
    handle tens of times slower; flushing them to zero changes nothing else (a run's curve is
    recorded with it: tests/test_reproducibility.py)."""
    import torch

    torch.set_flush_denormal(True)


def reproducibility_of(target: Path) -> cpu_paths.Reproducibility:
    """``train.reproducibility`` of the run that ``target`` (a run folder, or a checkpoint or
    model in one) belongs to; ``machine`` where no run's ``config.yaml`` says otherwise."""
    for folder in [target, *target.parents][:3]:  # run/, run/checkpoints/episode-N/, run/Reacher/
        config = folder / "config.yaml"
        if config.is_file():
            try:
                choice = (read_yaml(config).get("train") or {}).get("reproducibility")
            except (ConfigError, AttributeError):
                return "machine"  # the command itself reports a bad config.yaml
            return choice if choice in cpu_paths.CHOICES else "machine"
    return "machine"


def fail(message: str, code: int) -> int:
    print(f"error: {message}", file=sys.stderr)
    return code


def add_env_arguments(
    parser: argparse.ArgumentParser,
    env_param_help: str = "an environment parameter, e.g. goal_speed=2 (repeatable)",
) -> None:
    """The environment flags reacher-train and reacher-eval share (``env`` config section)."""
    group = parser.add_argument_group("environment (default: the MuJoCo stand-in)")
    player = group.add_mutually_exclusive_group()
    player.add_argument(
        "--unity-binary",
        metavar="PATH",
        help="train on this Unity build, ML-Agents Release 1 or later or 0.4 (the Udacity "
        "Reacher) (env.kind=unity, env.unity.binary)",
    )
    player.add_argument(
        "--unity-editor",
        action="store_true",
        help="train in the Unity Editor: wait on port 5004 for Play to be pressed "
        "(env.kind=unity with no env.unity.binary)",
    )
    group.add_argument(
        "--base-port",
        type=int,
        help="the build connects to base-port + worker-id (env.unity.base_port; default 5005, "
        "the Editor 5004)",
    )
    group.add_argument("--worker-id", type=int, help="env.unity.worker_id (default 0)")
    group.add_argument(
        "--num-envs",
        type=int,
        help="environments (builds, at worker ids worker-id .. worker-id + N - 1) stepped "
        "together for one learner, as mlagents-learn --num-envs (env.num_envs, default 1)",
    )
    group.add_argument(
        "--unity-bind",
        metavar="ADDRESS",
        help="the address to listen on for the build (env.unity.bind, default localhost); "
        "another one lets anyone who reaches the port pose as the build",
    )
    group.add_argument("--time-scale", type=float, help="Unity time scale (default 20)")
    graphics = group.add_mutually_exclusive_group()
    graphics.add_argument(
        "--no-graphics",
        dest="no_graphics",
        action="store_const",
        const=True,
        help="run the build headless, -nographics -batchmode (the default)",
    )
    graphics.add_argument(
        "--graphics",
        dest="no_graphics",
        action="store_const",
        const=False,
        help="let the build render",
    )
    group.add_argument(
        "--timeout-wait",
        type=int,
        help="seconds for the build to connect or answer (default 60; the Editor gets 600 to "
        "connect)",
    )
    group.add_argument(
        "--env-param",
        dest="env_params",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=env_param_help,
    )


def add_env_set_argument(parser: argparse.ArgumentParser) -> None:
    """``--set env.KEY=VALUE`` for the commands that run a trained policy: they may change the
    environment it runs in, nothing else (see :func:`env_set_overrides`)."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="env.KEY=VALUE",
        help="change the environment (repeatable)",
    )


def env_set_overrides(args: argparse.Namespace, prog: str) -> list[str]:
    """The ``--set`` items of :func:`add_env_set_argument`, refused outside the env section."""
    bad = [o for o in args.overrides if not o.startswith("env.")]
    if bad:
        raise ConfigError(f"{prog} only changes the env section, not {bad[0]!r}")
    return list(args.overrides)


def given(flags: dict[str, object]) -> list[str]:
    """``--set``-style overrides for the flags the user gave (None: left out)."""
    return [f"{key}={value}" for key, value in flags.items() if value is not None]


def env_overrides(args: argparse.Namespace) -> list[str]:
    flags = {
        "env.unity.binary": args.unity_binary,
        "env.unity.base_port": args.base_port,
        "env.unity.worker_id": args.worker_id,
        "env.num_envs": args.num_envs,
        "env.unity.bind": args.unity_bind,
        "env.unity.time_scale": args.time_scale,
        "env.unity.no_graphics": args.no_graphics,
        "env.unity.timeout_wait": args.timeout_wait,
    }
    overrides = given(flags)
    if args.unity_binary is not None:
        overrides.append("env.kind=unity")
    if args.unity_editor:
        overrides += ["env.kind=unity", "env.unity.binary=null"]
    for item in args.env_params:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--env-param expects KEY=VALUE, got {item!r}")
        overrides.append(f"env.params.{key}={value}")
    return overrides


# The errors a command reports in one line (their message says what to do), and their exit
# codes: 2 for what was asked (a configuration, a path, a port), 1 for what failed while doing
# it. Named by module and class, so that matching an error loads none of their modules; the
# first entry the error is an instance of wins (a build that dies mid-run is a failure, though
# build errors at the start are the user's to fix).
ERRORS: list[tuple[str, int]] = [
    ("reacher_agent.config.ConfigError", EXIT_USAGE),
    ("reacher_agent.run.folder.RunError", EXIT_USAGE),
    ("reacher_agent.run.folder.NoSuchTarget", EXIT_USAGE),
    ("reacher_agent.deploy.selection.SelectionError", EXIT_USAGE),
    ("unity_env.errors.BuildCrashed", EXIT_FAILED),
    ("unity_env.errors.UnityBuildError", EXIT_USAGE),
    ("unity_env.errors.EnvironmentCrashed", EXIT_FAILED),
    ("unity_env.errors.EnvironmentFault", EXIT_FAILED),
    ("reacher_agent.run.checkpoint.CheckpointError", EXIT_FAILED),
    ("reacher_agent.deploy.onnx_model.ExportError", EXIT_FAILED),
    ("builtins.OSError", EXIT_FAILED),  # a full disk, a lost folder
]
REPORT = 'docs/troubleshooting.md, "Reporting a problem"'


def exit_code(error: BaseException) -> int | None:
    """The exit code of an error in :data:`ERRORS`; None for an unexpected one."""
    names = {f"{c.__module__}.{c.__qualname__}" for c in type(error).__mro__}
    return next((code for name, code in ERRORS if name in names), None)


def report(error: Exception, prog: str, log_folder: Path | None = None, hint: str = "") -> int:
    """One line for ``error``, and its exit code. An unexpected error (a bug) also says where to
    report it, and its traceback goes into ``<log_folder>/<prog>-error.log`` (the run's folder;
    the temporary folder when there is none)."""
    code = exit_code(error)
    if code is not None:
        return fail(f"{error}{f'; {hint}' if hint else ''}", code)
    import tempfile
    import time
    import traceback

    folder = log_folder if log_folder is not None and log_folder.is_dir() else None
    log = (folder or Path(tempfile.gettempdir())) / f"{prog}-error.log"
    try:
        with log.open("a") as out:
            out.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} {prog} {sys.argv[1:]}\n")
            out.write("".join(traceback.format_exception(error)))
        kept = f"its traceback is in {log}"
    except OSError:
        kept = "its traceback could not be written: run it again with python -X dev"
    return fail(
        f"{prog} stopped on an unexpected error, {type(error).__name__}: {error}"
        f"{f'; {hint}' if hint else ''}. This is a bug in reacher-agent; {kept}. Please report "
        f"it with that file ({REPORT})",
        EXIT_FAILED,
    )


def run_entry(main: Callable[[], int]) -> None:
    """A console script: run ``main``, let a stop signal's handler finish, exit with the code.
    An error ``main`` did not report is reported here (:func:`report`), never a traceback."""
    from reacher_agent.host import stopping

    try:
        code = main()
    except Exception as error:
        code = report(error, Path(sys.argv[0]).name or "reacher-agent")
    if stopping.installed() is not None:
        stopping.installed().exiting()
    sys.exit(code)
