"""``metrics.jsonl``: one JSON object per line, appended and flushed record by record."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

VISUAL_ONLY = ("frame",)  # records that carry arrays for drawing, not metrics
# names that earlier versions wrote, and what they are called now
RENAMED = {"score_avg100": "score_trailing_mean"}


class MetricsWriteError(OSError):
    """metrics.jsonl could not be written (a full disk); the message says which file."""


class JsonlSink:
    """Appends each record as a line of JSON to ``path`` and flushes it.

    Args:
        path: the file (appended to).
        lines: lines already in it (a resumed run); :attr:`lines` counts on from there, so a
            checkpoint knows where the file stood.
    """

    def __init__(self, path: Path, lines: int = 0) -> None:
        self.path = Path(path)
        self.lines = lines
        self._failed = False
        try:
            self._file = open(self.path, "a", encoding="utf-8")
        except OSError as error:
            raise MetricsWriteError(f"cannot write {self.path}: {error.strerror}") from None

    def write(self, record: Mapping[str, Any]) -> None:
        if record.get("event") in VISUAL_ONLY:
            return
        try:
            self._file.write(json.dumps(record, separators=(",", ":")) + "\n")
            self._file.flush()
        except OSError as error:
            self._failed = True
            raise MetricsWriteError(f"cannot write {self.path}: {error.strerror}") from None
        self.lines += 1

    def close(self) -> None:
        try:
            self._file.close()
        except OSError:
            if not self._failed:  # a failure already reported is not reported twice
                raise


def read_records(path: Path, event: str | None = None) -> list[dict[str, Any]]:
    """The records of a metrics file, optionally only those of one ``event``; records written
    by earlier versions come with today's names (:data:`RENAMED`)."""
    records = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.strip():
                record = json.loads(line)
                for old, new in RENAMED.items():
                    if old in record and new not in record:
                        record[new] = record.pop(old)
                if event is None or record.get("event") == event:
                    records.append(record)
    return records


def truncate_lines(path: Path, keep: int) -> None:
    """Keep the first ``keep`` lines of ``path`` (a resumed run continues from there)."""
    path = Path(path)
    if not path.exists():
        return
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    if len(lines) > keep:
        path.write_text("".join(lines[:keep]), encoding="utf-8")
