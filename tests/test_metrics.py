"""The sinks' shared plumbing: metrics.jsonl's line count and write failures, and closing every
sink even when one fails."""

import pytest

from reacher_agent.metrics import Sinks
from reacher_agent.metrics.jsonl import JsonlSink, MetricsWriteError, read_records


def test_jsonl_counts_its_lines_and_skips_frames(tmp_path):
    sink = JsonlSink(tmp_path / "m.jsonl", lines=3)
    sink.write({"event": "episode", "episode": 1})
    sink.write({"event": "frame", "obs": [[0.0]]})  # for visual sinks only
    sink.close()
    assert sink.lines == 4 and len(read_records(tmp_path / "m.jsonl")) == 1


def test_old_metric_names_are_read_as_todays(tmp_path):
    (tmp_path / "m.jsonl").write_text('{"event":"episode","score_avg100":1.5}\n')
    assert read_records(tmp_path / "m.jsonl")[0] == {"event": "episode", "score_trailing_mean": 1.5}


def test_a_full_disk_says_which_file(tmp_path):
    sink = JsonlSink("/dev/full")  # every write: No space left on device
    with pytest.raises(MetricsWriteError, match="cannot write /dev/full: No space left"):
        sink.write({"event": "episode"})
    sink.close()  # reported once, not again
    with pytest.raises(MetricsWriteError, match="cannot write .*nowhere/m.jsonl"):
        JsonlSink(tmp_path / "nowhere" / "m.jsonl")


class Closing:
    def __init__(self, log, fails=False):
        self.log, self.fails = log, fails

    def write(self, record):
        pass

    def close(self):
        self.log.append(self)
        if self.fails:
            raise OSError("viewer gone")


def test_every_sink_closes_even_when_one_fails():
    log = []
    sinks = [Closing(log), Closing(log, fails=True), Closing(log)]
    with pytest.raises(OSError, match="viewer gone"):
        Sinks(sinks).close()
    assert log == sinks
