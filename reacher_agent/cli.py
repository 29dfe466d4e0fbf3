"""Command lines: ``reacher-train``, ``-eval``, ``-select``, ``-export`` and ``-sweep``. Parses
arguments, builds a config, calls into :mod:`reacher_agent.train`; builds nothing else.

Flags follow ``mlagents-learn``. A flag that is not given leaves the configuration's value alone
(the defaults live in the configuration, not in the parser).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from reacher_agent.checkpoint import CheckpointError
from reacher_agent.config import Config, ConfigError, apply_overrides, build_config, read_yaml
from unity_env.arms import EnvironmentCrashed

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2  # a stopped run: 128 + the signal (stopping)
EVAL_SEED = 12345  # reacher-eval's environment seed, unless --seed says otherwise


def _fail(message: str, code: int) -> int:
    print(f"error: {message}", file=sys.stderr)
    return code


def add_env_arguments(parser: argparse.ArgumentParser) -> None:
    """The environment flags reacher-train and reacher-eval share (``env`` config section)."""
    group = parser.add_argument_group("environment (default: the MuJoCo stand-in)")
    group.add_argument(
        "--unity-binary",
        metavar="PATH",
        help="train on this Unity build (env.kind=unity, env.unity.binary)",
    )
    group.add_argument(
        "--base-port",
        type=int,
        help="the build connects to base-port + worker-id (env.unity.base_port, default 5005)",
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
        "--timeout-wait", type=int, help="seconds for the build to connect or answer (default 60)"
    )
    group.add_argument(
        "--env-param",
        dest="env_params",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an environment parameter, e.g. goal_speed=2 (repeatable)",
    )


def _given(flags: dict[str, object]) -> list[str]:
    """``--set``-style overrides for the flags the user gave (None: left out)."""
    return [f"{key}={value}" for key, value in flags.items() if value is not None]


def _env_overrides(args: argparse.Namespace) -> list[str]:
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
    overrides = _given(flags)
    if args.unity_binary is not None:
        overrides.append("env.kind=unity")
    for item in args.env_params:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--env-param expects KEY=VALUE, got {item!r}")
        overrides.append(f"env.params.{key}={value}")
    return overrides


def _resume_mode(value: str) -> str:
    if value != "auto":
        raise argparse.ArgumentTypeError(f"takes no value, or auto (not {value!r})")
    return value


def train_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-train",
        description="Train decentralized multi-arm DDPG/TD3 on the Reacher (stand-in by default).",
    )
    parser.add_argument(
        "--config",
        type=Path,
        help="YAML config (default: built-in defaults, the same as configs/reacher.yaml)",
    )
    parser.add_argument("--run-id", default="reacher", help="name of the run (default: reacher)")
    parser.add_argument(
        "--results-dir",
        type=Path,
        default=Path("results"),
        help="where runs are kept (default: results)",
    )
    parser.add_argument("--episodes", type=int, help="episode budget (train.episodes)")
    parser.add_argument("--seed", type=int, help="random seed (train.seed)")
    parser.add_argument("--device", help="auto, cpu, cuda or cuda:N (ddpg.device)")
    parser.add_argument(
        "--resume",
        nargs="?",
        const=True,
        default=False,
        type=_resume_mode,
        metavar="auto",
        help="continue the run from its last checkpoint; --resume auto: continue it if it has "
        "one, else start it (over): the one command for a container that restarts",
    )
    parser.add_argument("--force", action="store_true", help="overwrite the run's previous results")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="set any config value (repeatable)",
    )
    parser.add_argument(
        "--rerun",
        choices=["save", "spawn", "connect", "serve", "off"],
        help="where the Rerun recording goes (rerun.mode, default save: "
        "results/<run-id>/<run-id>.rrd)",
    )
    parser.add_argument("--rerun-url", help="the viewer --rerun connect streams to (rerun.url)")
    add_env_arguments(parser)
    return parser


def _flag_overrides(args: argparse.Namespace) -> list[str]:
    flags = {
        "train.episodes": args.episodes,
        "train.seed": args.seed,
        "ddpg.device": args.device,
        "rerun.mode": args.rerun,
        "rerun.url": args.rerun_url,
    }
    return _given(flags) + _env_overrides(args)


def resolve_train_config(args: argparse.Namespace) -> Config:
    """The config a run uses: a run that continues from a checkpoint starts from its saved
    ``config.yaml``; one that starts (over) from ``--config`` (without it, from a saved
    ``config.yaml`` if there is one, which an earlier start of the same command wrote)."""
    saved = None
    if args.resume:
        from reacher_agent.checkpoint import list_checkpoints
        from reacher_agent.paths import RunPaths

        run = RunPaths.of(args.results_dir, args.run_id)
        continues = bool(list_checkpoints(run.checkpoints))
        if run.config.exists() and (continues or args.config is None):
            saved = run.config
    if saved is not None:
        base = read_yaml(saved)
        if args.config is not None:
            print(f"note: --resume uses {saved}; --config {args.config} is ignored",
                  file=sys.stderr)  # fmt: skip
    else:
        base = read_yaml(args.config) if args.config is not None else {}
    return build_config(apply_overrides(base, [*args.overrides, *_flag_overrides(args)]))


def train_main(argv: Sequence[str] | None = None) -> int:
    args = train_parser().parse_args(argv)
    from reacher_agent import stopping

    stop = stopping.install()  # SIGTERM and SIGHUP do what Ctrl-C does
    # torch loads here, not for --help
    from reacher_agent.run import RunError, prepare_run
    from reacher_agent.train import train
    from unity_env.unity import UnityBuildError

    try:
        config = resolve_train_config(args)
        prepared = prepare_run(args.results_dir, args.run_id, args.resume, args.force)
        paths = prepared.paths
    except (ConfigError, RunError) as error:
        return _fail(str(error), EXIT_USAGE)
    print(f"run {args.run_id!r}: results in {paths.root}", file=sys.stderr)
    try:
        summary = train(config, paths, resume=prepared.resume, note=prepared.note)
    except KeyboardInterrupt:  # before training began or after it ended: nothing to save
        print(f"{stop.name}: stopped; continue with --resume", file=sys.stderr)
        return stop.exit_code
    except (CheckpointError, EnvironmentCrashed) as error:
        return _fail(str(error), EXIT_FAILED)
    except (RunError, UnityBuildError) as error:
        return _fail(str(error), EXIT_USAGE)
    except OSError as error:  # metrics.jsonl, the recording: a full disk, a lost folder
        return _fail(f"{error}; {_last_good(paths)}", EXIT_FAILED)
    solved = (
        f"solved at episode {summary.solved_episode}"
        if summary.solved_episode is not None
        else "not solved"
    )
    recording = (
        f", {paths.rerun.name} (open with: rerun {paths.rerun})" if (paths.rerun.exists()) else ""
    )
    models = "".join(
        f", {m.name} (the policy, for Unity)" for m in sorted(paths.root.glob("*.onnx"))
    )
    print(
        f"{summary.episodes} episodes, {solved}. Results in {paths.root}: config.yaml, "
        f"metrics.jsonl, checkpoints/ (last: {summary.last_checkpoint.name}){models}{recording}",
        file=sys.stderr,
    )
    return stop.exit_code if summary.interrupted else EXIT_OK


def _last_good(paths) -> str:
    from reacher_agent.checkpoint import list_checkpoints

    found = list_checkpoints(paths.checkpoints)
    if not found:
        return "no checkpoint was written: fix it and start the run again"
    return f"the last good checkpoint is {found[-1]}: fix it, then continue with --resume"


def eval_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-eval",
        description="Run a trained policy deterministically (no noise, no learning).",
    )
    parser.add_argument(
        "target",
        type=Path,
        metavar="RUN_DIR_CHECKPOINT_OR_ONNX",
        help="a run folder (its last checkpoint), a checkpoint folder, or an exported .onnx "
        "model (run by onnxruntime, on its run's environment if it sits in a run folder)",
    )
    parser.add_argument("--episodes", type=int, default=1, help="episodes to run (default: 1)")
    parser.add_argument("--seed", type=int, default=EVAL_SEED, help="environment seed")
    parser.add_argument("--device", help="auto, cpu, cuda or cuda:N")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="env.KEY=VALUE",
        help="change the environment (repeatable)",
    )
    add_env_arguments(parser)
    return parser


def eval_main(argv: Sequence[str] | None = None) -> int:
    args = eval_parser().parse_args(argv)
    from reacher_agent import stopping

    stop = stopping.install()
    from reacher_agent.checkpoint import find_checkpoint
    from reacher_agent.onnx_model import ExportError
    from reacher_agent.paths import RunPaths
    from reacher_agent.train import evaluate_checkpoint, evaluate_model
    from unity_env.unity import UnityBuildError

    if args.episodes < 1:
        return _fail("--episodes must be at least 1", EXIT_USAGE)
    try:
        flags = [f"ddpg.device={args.device}"] if args.device else []
        bad = [o for o in args.overrides if not o.startswith("env.")]
        if bad:
            raise ConfigError(f"reacher-eval only changes the env section, not {bad[0]!r}")
        overrides = [*args.overrides, *_env_overrides(args), *flags]
        if args.target.suffix == ".onnx":
            if not args.target.is_file():
                raise FileNotFoundError(f"{args.target} does not exist")
            run = RunPaths.holding(args.target)
            base = read_yaml(run.config) if run is not None else {}
            config = build_config(apply_overrides(base, overrides))
            scores = evaluate_model(config, args.target, args.episodes, args.seed)
            what = f"model {args.target}"
        else:
            checkpoint, run = find_checkpoint(args.target)
            config = build_config(apply_overrides(read_yaml(run.config), overrides))
            scores = evaluate_checkpoint(config, checkpoint, args.episodes, args.seed)
            what = f"checkpoint {checkpoint}"
    except KeyboardInterrupt:
        print(f"{stop.name}: evaluation stopped", file=sys.stderr)
        return stop.exit_code
    except (ConfigError, FileNotFoundError, UnityBuildError) as error:
        return _fail(str(error), EXIT_USAGE)
    except (CheckpointError, EnvironmentCrashed, ExportError) as error:
        return _fail(str(error), EXIT_FAILED)
    print(what)
    for episode, per_arm in enumerate(scores, start=1):
        arms = " ".join(f"{s:.2f}" for s in per_arm)
        print(f"episode {episode}: mean {per_arm.mean():.2f}  per arm: {arms}")
    print(f"mean over {len(scores)} episodes and {scores.shape[1]} arms: {scores.mean():.2f}")
    return EXIT_OK


def select_parser() -> argparse.ArgumentParser:
    from reacher_agent.selection import SELECT_EPISODES, SELECT_SEED  # no heavy imports

    parser = argparse.ArgumentParser(
        prog="reacher-select",
        description="Score a run's saved policies (checkpoint.keep_models keeps every "
        "checkpoint's; the last checkpoints' count too) on the same deterministic episodes, "
        "and deploy the best as the run's Reacher.onnx; selection.json keeps every score.",
    )
    parser.add_argument("run", type=Path, metavar="RUN_DIR", help="a run folder")
    parser.add_argument(
        "--episodes",
        type=int,
        default=SELECT_EPISODES,
        help=f"episodes of all the arms per model (default: {SELECT_EPISODES})",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=SELECT_SEED,
        help=f"environment seed (default: {SELECT_SEED}; reacher-eval's default, {EVAL_SEED}, "
        "then judges the choice on other goals)",
    )
    parser.add_argument(
        "--every", type=int, help="only the models of episodes that are multiples of this"
    )
    parser.add_argument(
        "--dry-run", action="store_true", help="print the scores; leave Reacher.onnx as it is"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="env.KEY=VALUE",
        help="change the environment (repeatable)",
    )
    add_env_arguments(parser)
    return parser


def select_main(argv: Sequence[str] | None = None) -> int:
    args = select_parser().parse_args(argv)
    from reacher_agent import stopping

    stop = stopping.install()
    from reacher_agent import selection
    from reacher_agent.onnx_model import ExportError
    from reacher_agent.paths import RunPaths
    from reacher_agent.run import held_by
    from reacher_agent.train import evaluate_models
    from unity_env.unity import UnityBuildError

    run = RunPaths(args.run)
    try:
        if args.episodes < 1 or (args.every is not None and args.every < 1):
            raise ConfigError("--episodes and --every must be at least 1")
        if not run.config.is_file():
            raise ConfigError(f"{args.run} is not a run folder (it has no config.yaml)")
        bad = [o for o in args.overrides if not o.startswith("env.")]
        if bad:
            raise ConfigError(f"reacher-select only changes the env section, not {bad[0]!r}")
        holder = held_by(run)
        if holder is not None and not args.dry_run:
            raise ConfigError(
                f"{run.root} is still training (process {holder}), and will write its own "
                "Reacher.onnx when it ends: select after that, or score with --dry-run"
            )
        config = build_config(
            apply_overrides(read_yaml(run.config), [*args.overrides, *_env_overrides(args)])
        )
        saved = selection.saved_models(run, args.every)
        if not saved:
            every = f" at multiples of {args.every} episodes" if args.every else ""
            raise selection.SelectionError(
                f"{run.root} has no saved model{every}: train it with "
                "--set checkpoint.keep_models=true to keep every checkpoint's"
            )
        print(f"scoring {len(saved)} models of {run.root}, {args.episodes} episodes each "
              f"(seed {args.seed})", file=sys.stderr)  # fmt: skip

        def score(models: list[Path]) -> list[float]:
            means = evaluate_models(config, models, args.episodes, args.seed)
            return [float(m.mean()) for m in means]

        chosen = selection.select(saved, score)
    except KeyboardInterrupt:
        print(f"{stop.name}: selection stopped; Reacher.onnx is unchanged", file=sys.stderr)
        return stop.exit_code
    except (ConfigError, selection.SelectionError, UnityBuildError) as error:
        return _fail(str(error), EXIT_USAGE)
    except (EnvironmentCrashed, ExportError) as error:
        return _fail(str(error), EXIT_FAILED)
    print(selection.format_table(chosen))
    best = f"episode {chosen.best.episode} ({chosen.best_score:.2f})"
    if args.dry_run:
        print(f"best: {best}; nothing written (--dry-run)")
        return EXIT_OK
    settings = {"episodes": args.episodes, "seed": args.seed, "every": args.every}
    target = selection.deploy(run, chosen, settings)
    print(
        f"deployed {target}: the model of {best}; scores in {run.selection}. This score is the "
        f"best of {len(saved)}: judge it on other goals with reacher-eval {target} --episodes 5"
    )
    return EXIT_OK


def export_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-export",
        description="Write a trained policy as an ML-Agents ONNX model for a Unity project "
        "(Behavior Parameters > Model).",
    )
    parser.add_argument(
        "target",
        type=Path,
        metavar="RUN_DIR_OR_CHECKPOINT",
        help="a run folder (its last checkpoint) or a checkpoint folder",
    )
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        help="the .onnx file to write (default: <Behavior>.onnx in the run or checkpoint "
        "folder, e.g. results/<run-id>/Reacher.onnx)",
    )
    return parser


def export_main(argv: Sequence[str] | None = None) -> int:
    args = export_parser().parse_args(argv)
    from reacher_agent.checkpoint import STATE_FILE, find_checkpoint
    from reacher_agent.onnx_model import ExportError, check_model
    from reacher_agent.train import export_checkpoint

    try:
        checkpoint, run = find_checkpoint(args.target)
        config = build_config(read_yaml(run.config))
        folder = None if (args.target / STATE_FILE).exists() else run.root
        written = export_checkpoint(config, checkpoint, args.output, folder)
        info = check_model(written)
    except (ConfigError, FileNotFoundError) as error:
        return _fail(str(error), EXIT_USAGE)
    except (CheckpointError, ExportError) as error:
        return _fail(str(error), EXIT_FAILED)
    size = written.stat().st_size / 1024
    print(
        f"wrote {written} ({size:.0f} KiB; {info.obs_size} observations, {info.act_size} "
        f"actions, opset {info.opset}) from {checkpoint}"
    )
    return EXIT_OK


def sweep_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-sweep",
        description="Run a grid of reacher-train runs on Ray (a local instance by default), or "
        "summarize one: reacher-sweep summarize RESULTS_DIR.",
    )
    parser.add_argument("sweep_file", type=Path, metavar="SWEEP.yaml", help="the sweep file")
    parser.add_argument(
        "--results-dir",
        type=Path,
        default=Path("results"),
        help="trials go to <results-dir>/<sweep name>/<trial>/ (default: results)",
    )
    parser.add_argument(
        "--address",
        help="an existing Ray cluster (ray start --head ...), e.g. 10.0.0.5:6379; "
        "default: a local Ray instance",
    )
    return parser


def summarize_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-sweep summarize",
        description="The paper's table (and a long run's figures) from a sweep's results.",
    )
    parser.add_argument(
        "results",
        type=Path,
        nargs="+",
        metavar="RESULTS_DIR",
        help="results/<sweep name>; several: one table of their trials (a study's settings run "
        "as sweeps of their own), paired by seed",
    )
    parser.add_argument(
        "--against",
        action="append",
        default=[],
        metavar="GROUP",
        help="also compare every group with this one, paired by seed, as with vanilla "
        "(e.g. 'variant=three_points'; repeatable)",
    )
    parser.add_argument("--episodes", type=int, help="read only the first N episodes of each")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="write the curves' plot")
    parser.add_argument("--title", default=None, help="the plot's title")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the table as JSON")
    parser.add_argument("--per-seed", action="store_true", help="also a row per run (Markdown)")
    parser.add_argument(
        "--rounds", action="store_true", help="also a row per profiling round (Markdown)"
    )
    return parser


def sweep_main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["summarize"]:
        return summarize_main(argv[1:])
    args = sweep_parser().parse_args(argv)
    from reacher_agent import stopping
    from reacher_agent.sweep import run_sweep

    stop = stopping.install()  # the running trials save a checkpoint and stop
    try:
        return run_sweep(args.sweep_file, args.results_dir, args.address)
    except ConfigError as error:
        return _fail(str(error), EXIT_USAGE)
    except KeyboardInterrupt:
        return stop.exit_code


def summarize_main(argv: Sequence[str]) -> int:
    args = summarize_parser().parse_args(argv)
    import json

    from reacher_agent.study import (
        format_rounds,
        format_seeds,
        format_table,
        plot,
        summarize,
        unfinished_trials,
    )

    for folder in args.results:
        if not folder.is_dir():
            return _fail(f"{folder} is not a folder", EXIT_USAGE)
    try:
        table = summarize(args.results, args.episodes, args.against)
    except (ValueError, ConfigError) as error:
        return _fail(str(error), EXIT_USAGE)
    print(format_table(table))
    left_out = [name for folder in args.results for name in unfinished_trials(folder)]
    if left_out:
        print(f"left out, not finished yet: {', '.join(left_out)}")
    if args.per_seed:
        print(format_seeds(table))
    if args.rounds:
        print(format_rounds(table))
    if args.plot:
        names = " + ".join(folder.name for folder in args.results)
        plot(table, args.plot, args.title or f"{names}: mean +- std over seeds")
        print(f"plot: {args.plot}")
    if args.json:
        plain = {
            k: {key: v for key, v in row.items() if key != "curves"} for k, row in table.items()
        }
        args.json.write_text(json.dumps(plain, indent=1))
    return EXIT_OK


def _entry(main) -> None:
    from reacher_agent import stopping

    code = main()
    if stopping.installed() is not None:
        stopping.installed().exiting()
    sys.exit(code)


def train_entry() -> None:
    _entry(train_main)


def eval_entry() -> None:
    _entry(eval_main)


def select_entry() -> None:
    _entry(select_main)


def export_entry() -> None:
    _entry(export_main)


def sweep_entry() -> None:
    _entry(sweep_main)
