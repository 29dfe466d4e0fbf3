"""Rerun: return curves, profiling decisions, learning, throughput and the arms in 3D.

With :mod:`reacher_agent.metrics.rerun_live` (the viewer process, the live stream), the only
module that imports ``rerun``. It is a metrics sink like the others
(``write(record)``), so the training loop does not know Rerun exists. Sinks:

- ``save``: ``results/<run-id>/<run-id>.rrd``, to open later with ``rerun FILE``;
- ``spawn``: also a local viewer;
- ``connect``: also a viewer elsewhere, at ``rerun.url`` (``rerun+http://HOST:9876/proxy``);
- ``serve``: also hosts the web viewer (``rerun.web_port``) and its data (``rerun.grpc_port``)
  on ``rerun.bind`` (loopback by default; ``0.0.0.0`` in a container with published ports).

The default blueprint is sent with the recording. Time lines: ``episode`` and ``env_step``.
rerun's gRPC client logs each failed attempt to reach a viewer that is not there; the console
scripts filter those out (``RUST_LOG``, :func:`reacher_agent.cli.set_up_process`), and the sink
says so once itself, at its close.
"""

from __future__ import annotations

import subprocess
import sys
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any
from urllib.parse import quote

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from reacher_agent.metrics.rerun_live import LiveStream, Streams, start_web_viewer, stop_group
from unity_env.geometry import arm_points
from unity_env.geometry import goal_radius as radius_of_goal
from unity_env.spec import HAND_RADIUS

APPLICATION_ID = "reacher-agent"
CANDIDATE_COLORS = {"old": [150, 150, 150], "new": [66, 133, 244], "mix": [244, 160, 0]}
FINAL_COLORS = {"accepted": [150, 150, 150], "last": [66, 133, 244]}
ARM_SPACING = 30.0  # how far apart the arms are drawn (the observations are per arm)


SCORE_MARGIN = 2.5  # points of score above 40 and below 0 in the profiling view
# the profiling views' episodes: from 0 to 10 past the time cursor (the latest, when following)
ROUNDS_AXIS = rrb.TimeAxis(
    view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.absolute(seq=0),
        end=rrb.TimeRangeBoundary.cursor_relative(seq=10),
    )
)


def blueprint(num_arms: int, conditions: bool = False, voters: int = 5) -> rrb.Blueprint:
    """What a user sees first: returns, per-arm returns, profiling, learning, throughput, the
    arms in 3D; with ``conditions``, the environment parameters that vary and their lessons;
    the ballots' axis holds ``voters`` votes."""
    varying = [rrb.TimeSeriesView(origin="/conditions", name="Environment parameters")]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/returns", name="Returns"),
                rrb.Horizontal(
                    # each round's candidates scored (points: rounds are 50 episodes apart,
                    # nothing lies between them) with their voters' lowest and highest, the
                    # winner crossed, on the score's own scale with a margin, and from episode
                    # 0 to a little past the latest: a run's first rounds sit inside the plot,
                    # not on its edges (the axis fitted to two rounds put them there, clipped)
                    rrb.TimeSeriesView(
                        origin="/profiling",
                        name="Profiling rounds",
                        axis_x=ROUNDS_AXIS,
                        axis_y=rrb.ScalarAxis(range=(-SCORE_MARGIN, 40.0 + SCORE_MARGIN)),
                    ),
                    rrb.TimeSeriesView(
                        origin="/profiling_ballots",
                        name="Ballots",
                        axis_x=ROUNDS_AXIS,
                        axis_y=rrb.ScalarAxis(range=(-0.5, voters + 0.5)),
                    ),
                    column_shares=[2, 1],
                ),
                rrb.Horizontal(
                    rrb.TimeSeriesView(origin="/learning/critic_loss", name="Critic loss"),
                    rrb.TimeSeriesView(origin="/learning/actor_loss", name="Actor loss"),
                    rrb.TimeSeriesView(origin="/learning/q", name="Mean Q"),
                    rrb.TimeSeriesView(origin="/throughput/decisions_per_s", name="Decisions/s"),
                    rrb.TimeSeriesView(origin="/throughput/seconds", name="Seconds per episode"),
                ),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/arm_returns", name=f"Per-arm returns ({num_arms})"),
                *(varying if conditions else []),
                rrb.Spatial3DView(origin="/scene", name="Arms"),
                rrb.TextLogView(origin="/events", name="Events"),
            ),
        ),
        collapse_panels=True,
    )


def layout(num_arms: int) -> np.ndarray:
    """Where arm ``i`` is drawn: a square grid in the x-z plane."""
    side = int(np.ceil(np.sqrt(num_arms)))
    i = np.arange(num_arms)
    return np.stack([(i % side) * ARM_SPACING, np.zeros(num_arms), (i // side) * ARM_SPACING], 1)


class RerunSink:
    """Streams the training records to Rerun; every mode also keeps the ``.rrd`` file.

    Args:
        mode: ``save``, ``spawn``, ``connect`` or ``serve``.
        recording_id: the recording's id; a resumed run passes the same one.
        num_arms: arms in the environment (names of the per-arm series).
        path: the ``.rrd`` file.
        url: the viewer to stream to (``connect``).
        bind: the address ``serve`` listens on (loopback unless told otherwise).
        web_port, grpc_port: the ports ``serve`` opens (``spawn`` uses ``grpc_port``).
        goal_radius: drawn size of the goals.
        solved_score, window: the solved line, and how many episodes the trailing mean takes
            (``train.solved_score``, ``train.solved_window``).
        history: records already in metrics.jsonl (a resumed run logs them again, so that the
            recording holds the whole run).
        keep_viewer: ``serve``: leave the web viewer running after the run.
        conditions: some environment parameters vary by episode: a view of their values and
            lessons (``conditions/``).
        voters: profiling's voters (the ballots' axis holds as many votes).
    """

    def __init__(
        self,
        mode: str,
        recording_id: str,
        num_arms: int,
        path: Path,
        url: str | None = None,
        bind: str = "127.0.0.1",
        web_port: int = 9090,
        grpc_port: int = 9876,
        goal_radius: float = 2.5,
        solved_score: float = 30.0,
        window: int = 100,
        history: Iterable[Mapping[str, Any]] = (),
        keep_viewer: bool = False,
        conditions: bool = False,
        voters: int = 5,
    ) -> None:
        self.num_arms = num_arms
        self.goal_radius = goal_radius
        self.solved_score = solved_score
        self.window = window
        self.origins = layout(num_arms)
        self.viewer_url: str | None = None
        self.path = Path(path)
        self.keep_viewer = keep_viewer
        self._server: subprocess.Popen | None = None
        live_url = None
        if mode == "spawn":
            rr.spawn(port=grpc_port, connect=False)  # a window of the user's: it stays open
            live_url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
        elif mode == "connect":
            live_url = url
        elif mode == "serve":
            self._server = start_web_viewer(bind, grpc_port, web_port, keep_viewer)
            host = "127.0.0.1" if bind in ("0.0.0.0", "::") else bind
            live_url = f"rerun+http://{host}:{grpc_port}/proxy"
            self.viewer_url = f"http://{host}:{web_port}/?url={quote(live_url, safe='')}"
        elif mode != "save":
            raise ValueError(f"unknown rerun mode {mode!r}")
        self.live_url = live_url
        self.file = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
        try:
            self.file.set_sinks(
                rr.FileSink(str(path)), default_blueprint=blueprint(num_arms, conditions, voters)
            )
        except Exception as error:  # the SDK raises its own errors for an unwritable file
            self._stop_viewer()
            raise OSError(f"cannot write the Rerun recording {path}: {error}") from None
        self.live = None
        if live_url is not None:
            self.live = LiveStream(
                APPLICATION_ID, recording_id, live_url, blueprint(num_arms, conditions, voters)
            )
        self.rec = Streams(self.file, self.live)
        self._static_styles()
        for record in history:
            self.write(record)

    def _static_styles(self) -> None:
        log = self.rec.log
        log("returns/episode_mean", rr.SeriesLines(names="episode mean", colors=[66, 133, 244],
                                                   widths=2.0), static=True)  # fmt: skip
        log("returns/trailing_mean", rr.SeriesLines(names=f"trailing-{self.window} mean",
            colors=[15, 157, 88], widths=2.5), static=True)  # fmt: skip
        log("returns/solved", rr.SeriesLines(names=f"solved ({self.solved_score:g})",
            colors=[219, 68, 55]), static=True)  # fmt: skip
        names = [f"arm {i}" for i in range(self.num_arms)]
        log("arm_returns", rr.SeriesLines(names=names), static=True)
        for name, color in CANDIDATE_COLORS.items():
            log(f"profiling/score/{name}",
                rr.SeriesPoints(names=name, colors=color, marker_sizes=4), static=True)  # fmt: skip
            # its voters' spread (lowest and highest voter's mean over its E rollouts), under
            # the candidate's own name: one legend entry each, the legend small enough to
            # leave the rounds in view
            for end, marker in (("lowest", "down"), ("highest", "up")):
                log(f"profiling/voters/{name}/{end}", rr.SeriesPoints(
                    names=name, colors=color, markers=marker, marker_sizes=3),
                    static=True)  # fmt: skip
            log(f"profiling_ballots/{name}", rr.SeriesPoints(names=f"ballots {name}",
                colors=color, marker_sizes=4), static=True)  # fmt: skip
        log("profiling/winner", rr.SeriesPoints(names="winner", colors=[0, 0, 0], markers="cross",
                                                marker_sizes=8), static=True)  # fmt: skip
        for name, color in FINAL_COLORS.items():  # the run's last round (final_round)
            log(f"profiling/final/{name}", rr.SeriesPoints(names=f"final: {name}", colors=color,
                markers="diamond", marker_sizes=6), static=True)  # fmt: skip
        for key in ("critic_loss", "actor_loss", "q"):
            log(f"learning/{key}", rr.SeriesLines(names=key), static=True)
        for part, color in (("env", [66, 133, 244]), ("act", [244, 160, 0]),
                            ("learn", [219, 68, 55])):  # fmt: skip
            log(f"throughput/seconds/{part}", rr.SeriesLines(names=part, colors=color), static=True)

    # -- the sink interface ------------------------------------------------------------------

    def write(self, record: Mapping[str, Any]) -> None:
        event = record.get("event")
        if event == "episode":
            self._episode(record)
        elif event == "profiling":
            self._profiling(record)
        elif event == "frame":
            self._frame(record)
        elif event == "final":
            self._final(record)
        elif "message" in record:
            if "episode" in record:
                self.rec.set_time("episode", sequence=int(record["episode"]))
            level = rr.TextLogLevel.WARN if event == "interrupted" else rr.TextLogLevel.INFO
            self.rec.log("events", rr.TextLog(str(record["message"]), level=level))

    def close(self) -> None:
        """Complete the file; then hand what the live viewer has not taken yet to it, if it is
        there (waiting at most a few seconds; a viewer that is gone gets one warning); then
        stop the web viewer this sink started, unless asked to keep it."""
        try:
            self.file.flush()
            self.file.disconnect()
        except RuntimeError as error:  # the SDK's own error type for a failed write
            raise OSError(f"cannot write the Rerun recording {self.path}: {error}") from None
        finally:
            if self.live is not None:
                self._close_live()
            self._stop_viewer()

    def _close_live(self, seconds: float = 3.0) -> None:
        live, failed = self.live, []

        def finish() -> None:
            try:
                live.flush(timeout_sec=seconds)  # waits for the connection too
                live.disconnect()
            except RuntimeError as error:
                failed.append(error)

        closer = threading.Thread(target=finish, daemon=True)
        closer.start()
        closer.join(seconds + 1.0)
        if closer.is_alive() or failed:
            # rerun waits at exit for every stream's sinks; this one would only wait for a
            # viewer that is gone
            rr.unregister_shutdown()
            print(
                f"warning: the Rerun viewer at {self.live_url} could not be reached; the "
                f"recording is complete in {self.path} (open it with: rerun {self.path})",
                file=sys.stderr,
                flush=True,
            )

    def _stop_viewer(self) -> None:
        if self._server is None:
            return
        if self.keep_viewer:
            print(
                f"the Rerun web viewer keeps running (process {self._server.pid}, "
                f"{self.viewer_url}); stop it with: kill {self._server.pid}",
                file=sys.stderr,
                flush=True,
            )
        else:
            stop_group(self._server)
        self._server = None

    # -- records -----------------------------------------------------------------------------

    def _at(self, episode: int, env_step: int) -> None:
        self.rec.set_time("episode", sequence=episode)
        self.rec.set_time("env_step", sequence=env_step)

    def _episode(self, r: Mapping[str, Any]) -> None:
        self._at(int(r["episode"]), int(r["env_steps"]))
        log = self.rec.log
        log("returns/episode_mean", rr.Scalars(r["score_mean"]))
        log("returns/trailing_mean", rr.Scalars(r["score_trailing_mean"]))
        log("returns/solved", rr.Scalars(self.solved_score))
        log("arm_returns", rr.Scalars(np.asarray(r["scores"], dtype=np.float64)))
        for key, value in r.get("losses", {}).items():
            log(f"learning/{key}", rr.Scalars(value))
        seconds = max(r["episode_time"], 1e-9)
        log("throughput/decisions_per_s", rr.Scalars(r["decisions"] / seconds))
        for part, value in r["time"].items():
            log(f"throughput/seconds/{part}", rr.Scalars(value))
        for key, value in r.get("env_params", {}).items():  # the parameters that vary
            log(f"conditions/{key}", rr.Scalars(value))
        for key, lesson in r.get("lessons", {}).items():
            log(f"conditions/lesson/{key}", rr.Scalars(lesson))

    def _profiling(self, r: Mapping[str, Any]) -> None:
        self.rec.set_time("episode", sequence=int(r["episode"]))
        log = self.rec.log
        overall = {name: float(np.mean(means)) for name, means in r["scores"].items()}
        for name, value in overall.items():
            log(f"profiling/score/{name}", rr.Scalars(value))
            means = r["scores"][name]  # each voter's mean over its E rollouts
            log(f"profiling/voters/{name}/lowest", rr.Scalars(float(min(means))))
            log(f"profiling/voters/{name}/highest", rr.Scalars(float(max(means))))
            log(f"profiling_ballots/{name}", rr.Scalars(r["ballots"][name]))
        log("profiling/winner", rr.Scalars(overall[r["winner"]]))
        log("profiling/decision", rr.TextLog(str(r["winner"])))
        log("events", rr.TextLog(str(r.get("message", f"winner {r['winner']}"))))

    def _final(self, r: Mapping[str, Any]) -> None:
        """The run's last round: each candidate's score at the last episode, the deployed one
        marked as a round's winner is."""
        self.rec.set_time("episode", sequence=int(r["episode"]))
        for c in r["candidates"]:  # the earlier checkpoints' (profiling off) by their episode
            name = c["name"] if c["name"] in FINAL_COLORS else f"{c['name']}_{c['episode']}"
            self.rec.log(f"profiling/final/{name}", rr.Scalars(c["score"]))
        self.rec.log("profiling/winner", rr.Scalars(r["score"]))
        self.rec.log("events", rr.TextLog(str(r["message"])))

    def _frame(self, r: Mapping[str, Any]) -> None:
        self._at(int(r["episode"]), int(r["env_step"]))
        g = arm_points(r["obs"])
        origin = self.origins[: len(r["obs"])]
        strips = np.stack([g["shoulder"], g["elbow"], g["hand"]], axis=1) + origin[:, None, :]
        log = self.rec.log
        log("scene/links", rr.LineStrips3D(strips, radii=0.5, colors=[66, 133, 244]))
        log(
            "scene/hands",
            rr.Points3D(g["hand"] + origin, radii=HAND_RADIUS, colors=[240, 240, 240]),
        )
        size = r.get("env_params", {}).get("goal_size")  # when it varies by episode
        radius = self.goal_radius if size is None else radius_of_goal(size)
        log("scene/goals", rr.Points3D(g["goal"] + origin, radii=radius,
                                       colors=[15, 157, 88, 120]))  # fmt: skip
        log("scene/anchors", rr.Points3D(origin, radii=0.5, colors=[120, 120, 120]))
