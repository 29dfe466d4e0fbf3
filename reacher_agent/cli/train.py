"""``reacher-train``: a run on the stand-in or a build, started, continued or restarted."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from reacher_agent.cli import (
    EXIT_OK,
    EXIT_USAGE,
    add_env_arguments,
    env_overrides,
    fail,
    given,
    report,
    run_entry,
    set_up_process,
    set_up_torch_for_training,
)
from reacher_agent.config import (
    Config,
    ConfigError,
    apply_overrides,
    build_config,
    read_run_config,
    read_yaml,
)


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
        default=None,  # not given: the configuration's train.resume
        type=_resume_mode,
        metavar="auto",
        help="continue the run from its last checkpoint; --resume auto: continue it if it has "
        "one, else start it (over): the one command for a container that restarts",
    )
    parser.add_argument("--force", action="store_true", help="overwrite the run's previous results")
    parser.add_argument(
        "--initialize-from",
        metavar="RUN_ID",
        help="start the networks from that run's last checkpoint (a run id in --results-dir, "
        "or a run folder); the replay, optimizers and counters start fresh "
        "(train.initialize_from)",
    )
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
        "train.initialize_from": args.initialize_from,
    }
    return given(flags) + env_overrides(args)


def resume_mode(args: argparse.Namespace) -> bool | str:
    """``--resume`` (``True``) or ``--resume auto`` if given, else the ``train.resume`` of
    ``--config`` and ``--set`` (as mlagents-learn reads ``resume`` from its run configuration)."""
    if args.resume is not None:
        return args.resume
    base = read_yaml(args.config) if args.config is not None else {}
    return build_config(
        apply_overrides(base, [*args.overrides, *_flag_overrides(args)])
    ).train.resume


def resolve_train_config(args: argparse.Namespace) -> Config:
    """The config a run uses: a run that continues from a checkpoint starts from its saved
    ``config.yaml``; one that starts (over) from ``--config`` (without it, from a saved
    ``config.yaml`` if there is one, which an earlier start of the same command wrote).
    ``args.resume`` is the resolved mode (:func:`resume_mode`)."""
    # --resume auto with --initialize-from is one restarting command: the first start
    # initializes, a restart continues the run's own networks
    if args.resume is True and args.initialize_from is not None:
        raise ConfigError(
            "--resume continues the run with its own networks, and --initialize-from starts a "
            "run from another's: drop --initialize-from to continue it, or --resume to start it "
            f"anew from {args.initialize_from}'s"
        )
    saved = None
    if args.resume:
        from reacher_agent.run.folder import RunPaths, list_checkpoints

        run = RunPaths.of(args.results_dir, args.run_id)
        continues = bool(list_checkpoints(run.checkpoints))
        if run.config.exists() and (continues or args.config is None):
            saved = run.config
    if saved is not None:
        base = read_run_config(saved)
        if args.config is not None:
            print(f"note: --resume uses {saved}; --config {args.config} is ignored",
                  file=sys.stderr)  # fmt: skip
    else:
        base = read_yaml(args.config) if args.config is not None else {}
    return build_config(apply_overrides(base, [*args.overrides, *_flag_overrides(args)]))


def train_main(argv: Sequence[str] | None = None) -> int:
    args = train_parser().parse_args(argv)
    from reacher_agent.host import stopping

    stop = stopping.install()  # SIGTERM and SIGHUP do what Ctrl-C does
    try:
        args.resume = resume_mode(args)
        config = resolve_train_config(args)
    except ConfigError as error:
        return fail(str(error), EXIT_USAGE)
    set_up_process(config.train.reproducibility)
    from reacher_agent.run.folder import RunError, prepare_run

    try:
        prepared = prepare_run(args.results_dir, args.run_id, args.resume, args.force)
        paths = prepared.paths
    except RunError as error:
        return fail(str(error), EXIT_USAGE)
    print(f"run {args.run_id!r}: results in {paths.root}", file=sys.stderr)
    editor_port = None
    try:
        editor_port = _open_editor_port(config)
        # torch loads here: not for --help or a configuration error, and after the Editor's
        # port is open
        set_up_torch_for_training()
        from reacher_agent.run.wiring import train

        summary = train(config, paths, resume=prepared.resume, note=prepared.note,
                        editor_port=editor_port)  # fmt: skip
    except KeyboardInterrupt:  # before training began or after it ended: nothing to save
        print(f"{stop.name}: stopped; continue with --resume", file=sys.stderr)
        return stop.exit_code
    except Exception as error:  # metrics.jsonl, the recording: a full disk, a lost folder
        hint = _last_good(paths) if isinstance(error, OSError) else ""
        return report(error, "reacher-train", paths.root, hint)
    finally:
        if editor_port is not None:
            editor_port.close()  # the run's end closed it already, unless it failed before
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
    events = sorted(paths.root.glob("*/events.out.tfevents.*"))
    tensorboard = (
        f", {events[0].parent.name}/ (TensorBoard: tensorboard --logdir {paths.root.parent})"
        if events
        else ""
    )
    print(
        f"{summary.episodes} episodes, {solved}. Results in {paths.root}: config.yaml, "
        f"metrics.jsonl, checkpoints/ (last: {summary.last_checkpoint.name}){models}{recording}"
        f"{tensorboard}",
        file=sys.stderr,
    )
    if summary.final is not None:  # what it deployed, and how it scored: the last line
        print(summary.final.line(), file=sys.stderr)
    elif summary.interrupted:
        model = next(iter(sorted(paths.root.glob("*.onnx"))), paths.root / "Reacher.onnx")
        print(f"{model.name} is the policy of the last checkpoint, unscored (a stopped run holds "
              f"no final round): reacher-eval {model} --episodes 5 scores it, --resume "
              "continues the run", file=sys.stderr)  # fmt: skip
    return stop.exit_code if summary.interrupted else EXIT_OK


def _open_editor_port(config: Config):
    """A run in the Unity Editor listens, and says to press Play, before it loads the learner
    (seconds): a Play pressed meanwhile would find no trainer and run without one."""
    u = config.env.unity
    if config.env.kind != "unity" or u.binary is not None:
        return None
    from unity_env.trainer_side.port import open_editor_port

    return open_editor_port(u.base_port, u.bind, u.timeout_wait, u.protocol)


def _last_good(paths) -> str:
    from reacher_agent.run.checkpoint import list_checkpoints

    found = list_checkpoints(paths.checkpoints)
    if not found:
        return "no checkpoint was written: fix it and start the run again"
    return f"the last good checkpoint is {found[-1]}: fix it, then continue with --resume"


def entry() -> None:
    run_entry(train_main)
