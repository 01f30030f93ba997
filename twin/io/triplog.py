"""The trip log of a run: the supervisors' trips and resets, streamed to ``trips.jsonl``."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from twin.io.h5open import LIBVER

__all__ = ["TripLog"]


class TripLog:
    """A run's supervisor trips and resets: entry dicts in order, streamed to ``trips.jsonl``
    as they arrive (one JSON line each, fsynced, so a killed run keeps them) and, at the end,
    stored with the run's status in the attributes of ``results.h5``.

    The compiled loops write fixed-size log arrays; :meth:`collect` turns their new rows into
    entries and notes once when the array was full and later rows were dropped.
    """

    def __init__(self, path: Path, station: str = "") -> None:
        self.path = Path(path)
        self.path.write_text("")
        self.entries: list[dict[str, Any]] = []
        self._read = 0
        self._full = False
        self._station = station

    def collect(self, rows: np.ndarray, written: int, entry) -> None:
        """Append the rows ``rows[read:written]`` (``written`` may exceed the array: the
        loop counts what it dropped) converted by ``entry(row) -> dict``."""
        cap = rows.shape[0]
        new = [entry(r) for r in rows[self._read : min(written, cap)]]
        self._read = min(written, cap)
        if written > cap and not self._full:
            self._full = True
            new.append({
                "event": "log_full", "time_s": float("nan"), "station": self._station,
                "cause": f"trip log full: {cap} entries kept, later ones dropped",
                "sensor": "", "value": float("nan"), "limit": float("nan"),
            })  # fmt: skip
        if not new:
            return
        self.entries.extend(new)
        with open(self.path, "a") as f:
            for e in new:
                f.write(json.dumps(e) + "\n")
            f.flush()
            os.fsync(f.fileno())

    @property
    def trips(self) -> list[dict[str, Any]]:
        """The trip entries (resets and notes left out)."""
        return [e for e in self.entries if e["event"] == "trip"]

    def store(self, results_path: Path, status: str) -> None:
        """The run's status and every entry as attributes of its results file."""
        with h5py.File(results_path, "a", libver=LIBVER) as f:
            f.attrs["status"] = status
            f.attrs["trips"] = json.dumps(self.entries)
