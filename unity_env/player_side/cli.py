"""``reacher-standin-build``: the stand-in build, a program that the trainer launches as a Unity
build and that speaks the ML-Agents wire protocol as a Unity player does, backed by the MuJoCo
stand-in. With it, the whole Unity path (launch, handshake, side channels, steps, close,
crash) runs for real without a Unity build.

    reacher-standin-build --install builds/standin       # lays down builds/standin/Reacher.x86_64
    reacher-train --unity-binary builds/standin/Reacher.x86_64

It speaks communication API 1.5.0 (a current player, :mod:`unity_env.player_side.api1`, port
from ``--mlagents-port``) or with ``--protocol api4`` ML-Agents 0.4's API-4, as the 2018 Udacity
Reacher does (:mod:`unity_env.player_side.api4`, port from ``--port``, 5005 by default).

With ``--editor`` it plays the Unity Editor instead of a build: started by hand after the
trainer, on port 5004 unless told otherwise (an ML-Agents 0.4 Editor: 5005, as a 0.4 build);
Ctrl-C or SIGTERM is the Stop button (it tells the trainer with status 400, as the Editor's
Academy does, and exits).
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import signal
import stat
import sys
from collections.abc import Sequence
from pathlib import Path

from unity_env.player_side.loop import StopPressed, log


def install(directory: Path, protocol: str = "api1", num_arms: int = 20) -> Path:
    """Lay down an executable ``Reacher.x86_64`` in ``directory`` that starts this build,
    speaking ``protocol`` (``api4``: as the 2018 Udacity build, an ML-Agents 0.4 player), with
    ``num_arms`` arms (the Udacity builds: 20, or 1)."""
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / "Reacher.x86_64"
    speaks = " --protocol api4" if protocol == "api4" else ""
    if num_arms != 20:
        speaks += f" --num-arms {num_arms}"
    target.write_text(
        "#!/bin/sh\n"
        "# The reacher-agent stand-in build: launch it as a Unity Reacher build.\n"
        f'exec {shlex.quote(sys.executable)} -m unity_env.player_side.cli{speaks} "$@"\n'
    )
    target.chmod(target.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return target


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="reacher-standin-build",
        description="A stand-in Unity Reacher build (MuJoCo physics, the ML-Agents protocol).",
    )
    parser.add_argument("--mlagents-port", type=int, help="the trainer's port (Unity's flag)")
    parser.add_argument("--port", type=int, help="the trainer's port (ML-Agents 0.4's flag)")
    parser.add_argument(
        "--protocol",
        choices=["api1", "api4"],
        default="api1",
        help="speak communication API 1.5.0 (a current player, the default) or ML-Agents "
        "0.4's API-4 (the Udacity Reacher)",
    )
    parser.add_argument(
        "--report-version",
        metavar="VERSION",
        help="the version to report (1.5.0 or API-4 by default): how the trainer answers a "
        "player of another ML-Agents",
    )
    parser.add_argument(
        "--editor",
        action="store_true",
        help="play the Unity Editor: started by hand after the trainer (port 5004 unless "
        "given); Ctrl-C or SIGTERM presses Stop",
    )
    parser.add_argument("-logFile", "-logfile", dest="log_file", help="where to write the log")
    parser.add_argument("-nographics", action="store_true", help="accepted; always headless")
    parser.add_argument("-batchmode", action="store_true", help="accepted; always batch")
    parser.add_argument("--num-arms", type=int, default=20, help="arms in the scene (20)")
    parser.add_argument(
        "--install",
        type=Path,
        metavar="DIR",
        help="write DIR/Reacher.x86_64, an executable that starts this build (with --protocol "
        "api4, as an ML-Agents 0.4 player)",
    )
    # A Unity player ignores command-line arguments it does not know; so does this one.
    args, unknown = parser.parse_known_args(argv)
    args.unknown = unknown
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if args.install is not None:
        print(install(args.install, args.protocol, args.num_arms))
        return 0
    port = args.port if args.protocol == "api4" else args.mlagents_port
    if port is None and args.protocol == "api4":
        port = 5005  # a 0.4 player's default, the Editor's too (CommunicatorParameters.port)
    elif port is None and args.editor:
        port = 5004  # the Editor's training port (ML-Agents' Academy.k_EditorTrainingPort)
    elif port is None:
        print("error: --mlagents-port is required (UnityEnvironment passes it)", file=sys.stderr)
        return 2
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if args.log_file:
        Path(args.log_file).parent.mkdir(parents=True, exist_ok=True)
        handlers = [logging.FileHandler(args.log_file)]
    logging.basicConfig(level=logging.INFO, handlers=handlers,
                        format="%(asctime)s %(name)s: %(message)s")  # fmt: skip
    log.info("reacher stand-in build, pid %d, args %s", os.getpid(), sys.argv[1:])
    if args.unknown:
        log.info("ignored arguments: %s", args.unknown)
    if args.editor:
        for stop in (signal.SIGINT, signal.SIGTERM):
            signal.signal(stop, _press_stop)
    if args.protocol == "api4":
        from unity_env.player_side.api4 import Api4Player as player
    else:
        from unity_env.player_side.api1 import Api1Player as player
    return player(port, args.num_arms, args.report_version).run()


def _press_stop(signum, frame) -> None:
    raise StopPressed()


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry()
