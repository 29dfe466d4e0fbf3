"""Stopping a run the way its user (or ``docker stop``, Kubernetes, systemd, a batch scheduler)
asks: Ctrl-C, SIGTERM and SIGHUP all do what Ctrl-C does in Python, raise
:class:`KeyboardInterrupt` where the run is (mid-episode, mid-round), so that it saves a
checkpoint, closes what it opened and exits with ``128 + the signal's number``.

A checkpoint being written is not cut short: a signal that arrives inside
:meth:`Stop.protected` waits until the block ends. Signals after the first are told to wait;
they never interrupt the saving.

    stop = install()               # once, by the command line
    try:
        with protected():          # wherever a checkpoint is written
            write_checkpoint()
    except KeyboardInterrupt:
        ...                        # save, close; exit with stop.exit_code
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StopRequested(KeyboardInterrupt):
    """A signal asked the run to stop."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class Stop:
    """The process's answer to SIGINT, SIGTERM and SIGHUP (see the module docstring)."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._depth = 0  # inside protected() blocks
        self._deferred = False

    @classmethod
    def install(cls) -> Stop:
        stop = cls()
        for signum in SIGNALS:
            # also when the shell started us with SIGINT ignored (a background job)
            signal.signal(signum, stop._handle)
        return stop

    @property
    def exit_code(self) -> int:
        return 128 + (self.signum or signal.SIGINT)

    @property
    def name(self) -> str:
        return signal.Signals(self.signum or signal.SIGINT).name

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None:
            print(
                f"{signal.Signals(signum).name}: still stopping (saving a checkpoint); "
                "it takes a few seconds",
                file=sys.stderr,
                flush=True,
            )
            return
        self.signum = signum
        if self._depth:
            self._deferred = True  # raised once the checkpoint is written
            return
        raise StopRequested(signum)

    def exiting(self) -> None:
        """The process is about to exit: once stopped, further signals are ignored (Python
        drops its handlers while it shuts down, and a signal then would kill it)."""
        if self.signum is not None:
            for signum in SIGNALS:
                signal.signal(signum, signal.SIG_IGN)

    @contextmanager
    def protected(self) -> Iterator[None]:
        """A block (a checkpoint's write) that a signal does not cut short."""
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
        if self._depth == 0 and self._deferred:
            self._deferred = False
            raise StopRequested(self.signum)


_installed: Stop | None = None  # signal handlers are the process's: so is this


def install() -> Stop:
    """Handle SIGINT, SIGTERM and SIGHUP in this process (the main thread) from now on."""
    global _installed
    _installed = Stop.install()
    return _installed


def protected():
    """The installed :class:`Stop`'s :meth:`~Stop.protected` block (nothing without one)."""
    return _installed.protected() if _installed is not None else nullcontext()


def installed() -> Stop | None:
    """The :class:`Stop` installed in this process, if any."""
    return _installed
