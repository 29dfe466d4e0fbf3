"""The live side of the Rerun sink (:mod:`reacher_agent.metrics.rerun_sink`, which imports
this module after setting rerun's log filter): the web viewer process ``serve`` starts and
stops, and the stream to a viewer, connected without holding up the run.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import rerun as rr
import rerun.blueprint as rrb


def viewer_binary() -> str:
    """The viewer binary in the wheel (the ``rerun`` console script is a Python wrapper that
    runs it as a child of its own: stopping the wrapper would leave the viewer running)."""
    import rerun_cli

    binary = Path(rerun_cli.__file__).parent / "rerun"
    return str(binary) if binary.exists() else "rerun"


def _die_with_parent() -> None:
    """In the viewer's process: end with the run, even a run killed with ``kill -9``."""
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def start_web_viewer(bind: str, grpc_port: int, web_port: int, keep: bool) -> subprocess.Popen:
    """The viewer binary from the wheel, hosting the web viewer and its gRPC data server on
    ``bind`` (the SDK's own ``serve_grpc`` always listens on every interface), in a process
    group of its own, so that closing the sink stops it and all it started."""
    cmd = [viewer_binary(), "--serve-web", "--bind", bind, "--port", str(grpc_port),
           "--web-viewer-port", str(web_port)]  # fmt: skip
    tie = None if keep or sys.platform != "linux" else _die_with_parent
    server = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True, preexec_fn=tie)  # fmt: skip
    host = "127.0.0.1" if bind in ("0.0.0.0", "::") else bind
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise RuntimeError(
                f"the Rerun web viewer could not start on {bind}:{web_port}/{grpc_port} "
                f"(exit code {server.returncode}); are the ports free? (rerun.web_port, "
                f"rerun.grpc_port)"
            )
        try:
            with socket.create_connection((host, grpc_port), timeout=0.5):
                return server
        except OSError:
            time.sleep(0.1)
    stop_group(server)
    raise RuntimeError(f"the Rerun web viewer did not come up on {bind}:{grpc_port} in 30 s")


def stop_group(process: subprocess.Popen, wait: float = 5.0) -> None:
    """SIGTERM to the process's group, SIGKILL if it is still there after ``wait``."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(process.pid, sig)
        except ProcessLookupError:
            return
        try:
            process.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


class LiveStream:
    """The live viewer's recording stream, connected in a thread of its own: rerun's
    ``set_sinks`` waits up to 5 s for a gRPC viewer that is not listening (yet, or at all;
    rerun-io/rerun#12620), which would hold up the run's start. The calls made meanwhile are
    kept and replayed in order once it has returned (after that the SDK itself buffers for a
    viewer that comes later). Only the training thread calls ``log`` and ``set_time``."""

    def __init__(
        self, application_id: str, recording_id: str, url: str, default_blueprint: rrb.Blueprint
    ) -> None:
        self.stream = rr.RecordingStream(application_id, recording_id=recording_id)
        sink = rr.GrpcSink(url)  # a malformed url fails here, in the caller's thread
        self._backlog: list[tuple[str, tuple, dict]] | None = []
        self._connecting = threading.Thread(
            target=self.stream.set_sinks, args=(sink,),
            kwargs={"default_blueprint": default_blueprint}, daemon=True,
        )  # fmt: skip
        self._connecting.start()

    def connected(self, wait: float = 0.0) -> bool:
        """Whether ``set_sinks`` has returned (waiting at most ``wait`` seconds); if it has, the
        backlog has gone to the stream."""
        self._connecting.join(wait)
        if self._connecting.is_alive():
            return False
        if self._backlog is not None:
            backlog, self._backlog = self._backlog, None
            for method, args, kwargs in backlog:
                getattr(self.stream, method)(*args, **kwargs)
        return True

    def _call(self, method: str, args: tuple, kwargs: dict) -> None:
        if self._backlog is not None and not self.connected():
            self._backlog.append((method, args, kwargs))
        else:
            getattr(self.stream, method)(*args, **kwargs)

    def log(self, *args: Any, **kwargs: Any) -> None:
        self._call("log", args, kwargs)

    def set_time(self, *args: Any, **kwargs: Any) -> None:
        self._call("set_time", args, kwargs)

    def flush(self, timeout_sec: float = 5.0) -> None:
        """Everything logged so far handed to the viewer; RuntimeError if it could not be."""
        deadline = time.monotonic() + timeout_sec
        if not self.connected(wait=timeout_sec):
            raise RuntimeError("not connected to the viewer")
        self.stream.flush(timeout_sec=max(0.0, deadline - time.monotonic()))

    def disconnect(self) -> None:
        self.stream.disconnect()


class Streams:
    """``log`` and ``set_time`` to the file's recording stream and, if there is one, the live
    viewer's: two streams of one recording id, so that a viewer that is not there (or goes
    away) never costs the file anything."""

    def __init__(self, file: rr.RecordingStream, live: LiveStream | None) -> None:
        self.all = [file] if live is None else [file, live]

    def log(self, *args: Any, **kwargs: Any) -> None:
        for stream in self.all:
            stream.log(*args, **kwargs)

    def set_time(self, *args: Any, **kwargs: Any) -> None:
        for stream in self.all:
            stream.set_time(*args, **kwargs)
