"""The shared trip log of both supervisors (:class:`twin.io.triplog.TripLog`)."""

import json

import numpy as np

from twin.io.triplog import TripLog


def _entry(r):
    return {"event": "trip", "time_s": float(r[0]), "station": "x", "cause": "estop",
            "sensor": "", "value": float(r[1]), "limit": 0.0}  # fmt: skip


def test_rows_stream_once_and_a_full_log_says_so_once(tmp_path):
    rows = np.zeros((3, 2))
    rows[:, 0] = (0.1, 0.2, 0.3)
    log = TripLog(tmp_path / "trips.jsonl")
    log.collect(rows, 1, _entry)
    log.collect(rows, 1, _entry)  # nothing new: nothing appended
    assert [e["time_s"] for e in log.entries] == [0.1]
    log.collect(rows, 5, _entry)  # the loop wrote 5, the array holds 3
    log.collect(rows, 7, _entry)
    assert [e["event"] for e in log.entries] == ["trip", "trip", "trip", "log_full"]
    assert [e["time_s"] for e in log.trips] == [0.1, 0.2, 0.3]
    lines = (tmp_path / "trips.jsonl").read_text().splitlines()
    assert len(lines) == 4
    assert json.loads(lines[2]) == log.entries[2]
