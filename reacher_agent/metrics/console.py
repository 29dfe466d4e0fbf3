"""The terminal: a progress bar (tqdm) on a TTY, plain lines otherwise (logs, CI, Docker)."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any, TextIO

from tqdm import tqdm

# the events whose message the terminal shows (besides the episodes)
SHOWN = (
    "solved", "checkpoint", "interrupted", "note", "host", "environment", "profiling", "lesson",
    "pipeline",
)  # fmt: skip


class ConsoleSink:
    """Shows episodes as a progress bar, or one line each when ``stream`` is not a terminal.

    Args:
        total_episodes: the run's episode budget (the bar's length).
        start_episode: episodes already done (a resumed run).
        window: episodes in the trailing mean shown (``train.solved_window``).
        stream: where to write; standard error by default.
    """

    def __init__(
        self,
        total_episodes: int,
        start_episode: int = 0,
        window: int = 100,
        stream: TextIO | None = None,
    ) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.total = total_episodes
        self.trailing = f"avg{window}"
        self.bar = None
        if self.stream.isatty():
            self.bar = tqdm(
                total=total_episodes,
                initial=start_episode,
                unit="ep",
                file=self.stream,
                dynamic_ncols=True,
            )

    def write(self, record: Mapping[str, Any]) -> None:
        event = record.get("event")
        if event == "episode":
            self._episode(record)
        elif event in SHOWN:
            self._line(record.get("message", str(dict(record))))

    def _episode(self, r: Mapping[str, Any]) -> None:
        rate = r["decisions"] / max(r["episode_time"], 1e-9)
        if self.bar is not None:
            self.bar.set_postfix(
                {
                    "score": f"{r['score_mean']:.2f}",
                    self.trailing: f"{r['score_trailing_mean']:.2f}",
                    "steps_s": f"{rate:.0f}",
                },
                refresh=False,
            )
            self.bar.update(1)
            return
        t = r["time"]
        self._line(
            f"episode {r['episode']}/{self.total}  score {r['score_mean']:6.2f}  "
            f"{self.trailing} {r['score_trailing_mean']:6.2f}  {rate:5.0f} steps/s  "
            f"(env {t['env']:.1f}s, act {t['act']:.1f}s, learn {t['learn']:.1f}s)"
        )

    def _line(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(text, file=self.stream)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
