"""``reacher-export``: a checkpoint's policy as an ML-Agents ONNX model."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from reacher_agent.cli import EXIT_OK, report, run_entry, set_up_process
from reacher_agent.config import build_config, read_run_config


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
    set_up_process()  # writes the weights: no figure depends on the code paths
    from reacher_agent.deploy.onnx_model import check_model
    from reacher_agent.deploy.policies import export_checkpoint
    from reacher_agent.run.checkpoint import STATE_FILE, find_checkpoint

    try:
        checkpoint, run = find_checkpoint(args.target)
        config = build_config(read_run_config(run.config))
        folder = None if (args.target / STATE_FILE).exists() else run.root
        written = export_checkpoint(config, checkpoint, args.output, folder)
        info = check_model(written)
    except Exception as error:
        return report(error, "reacher-export")
    size = written.stat().st_size / 1024
    print(
        f"wrote {written} ({size:.0f} KiB; {info.obs_size} observations, {info.act_size} "
        f"actions, opset {info.opset}) from {checkpoint}"
    )
    return EXIT_OK


def entry() -> None:
    run_entry(export_main)
