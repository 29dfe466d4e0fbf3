"""Ports for tests, immune to a second copy of the suite running at once (a developer's and CI's,
two branches): each comes from the kernel (a bind to port 0 gives one nothing uses now) and is
reserved for this test process by an exclusive lock file in a folder every copy shares, so two
suites never hand out the same port."""

import fcntl
import socket
import tempfile
from pathlib import Path

LOCKS = Path(tempfile.gettempdir()) / "reacher-agent-test-ports"
_held = []  # lock files kept open: the reservations last as long as this process


def _reserve(port: int) -> bool:
    LOCKS.mkdir(exist_ok=True)
    file = open(LOCKS / f"{port}.lock", "w")
    try:
        fcntl.flock(file, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        file.close()
        return False
    _held.append(file)
    return True


def is_free(port: int) -> bool:
    """Whether nothing listens on ``port`` of 127.0.0.1 now."""
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_port(count: int = 1) -> int:
    """The first of ``count`` consecutive free ports, reserved for this test process."""
    while True:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            first = s.getsockname()[1]
        ports = range(first, first + count)
        if all(is_free(p) for p in ports) and all(_reserve(p) for p in ports):
            return first
