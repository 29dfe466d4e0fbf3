"""Metrics sinks. Each has one interface, ``write(record)`` with ``record["event"]`` naming what it
is (``episode``, ``solved``, ``checkpoint``, ...), and ``close()``; :class:`Sinks` fans out.

``frame`` records carry the arms' observations (an array) for visual sinks; the others skip
them."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any, Protocol


class MetricsSink(Protocol):
    def write(self, record: Mapping[str, Any]) -> None: ...
    def close(self) -> None: ...


class Sinks:
    """Writes every record to each of ``sinks``, in order."""

    def __init__(self, sinks: Iterable[MetricsSink]) -> None:
        self.sinks = list(sinks)

    def write(self, record: Mapping[str, Any]) -> None:
        for sink in self.sinks:
            sink.write(record)

    def close(self) -> None:
        """Close every sink, even when one fails to (the first failure is raised after)."""
        failures = []
        for sink in self.sinks:
            try:
                sink.close()
            except Exception as error:
                failures.append(error)
        if failures:
            raise failures[0]
