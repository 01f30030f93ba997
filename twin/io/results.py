"""Streaming results files and summaries.

``results.h5`` (HDF5, readable from MATLAB with ``h5read`` and from Python with h5py or
:func:`load_results`, which also gives a pandas-ready dict): a ``time`` dataset (s) and one
dataset per channel at ``/<station>/<channel>``, each with ``unit`` and ``description``
attributes. Rows are appended in chunks at the log rate and the file is flushed after every chunk
(single-writer/multiple-reader mode), so memory stays flat and a killed run leaves a readable file
up to its last chunk. ``summary.json`` holds the metrics and how the run ended.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from twin.core.errors import TwinError

__all__ = [
    "Results",
    "ResultsWriter",
    "TripLog",
    "load_results",
    "read_summary",
    "write_summary",
]


class ResultsWriter:
    """Append-only HDF5 writer of fixed channel sets.

    Parameters
    ----------
    path : Path
        File to create (overwritten).
    columns : sequence of (group, name, unit, description)
        One entry per column of the rows passed to :meth:`append`; ``group`` "" for ``time``.
    attrs : dict
        File attributes (scenario name, steps, rates).
    chunk_rows : int
        HDF5 chunk length.
    """

    def __init__(
        self,
        path: Path,
        columns: Sequence[tuple[str, str, str, str]],
        attrs: dict[str, Any] | None = None,
        chunk_rows: int = 4096,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # a chunk cache of two chunks per dataset: the writer only ever touches the last chunk,
        # and HDF5's default (1 MiB per dataset) would hold ~50 MiB of finished chunks
        self._f = h5py.File(self.path, "w", libver="latest", rdcc_nbytes=2 * 8 * chunk_rows)
        self._dsets = []
        for group, name, unit, desc in columns:
            key = f"{group}/{name}" if group else name
            ds = self._f.create_dataset(
                key, shape=(0,), maxshape=(None,), chunks=(chunk_rows,), dtype="f8"
            )
            ds.attrs["unit"] = unit
            ds.attrs["description"] = desc
            self._dsets.append(ds)
        for k, v in (attrs or {}).items():
            self._f.attrs[k] = v
        self._f.swmr_mode = True
        self.rows = 0  # rows on disk
        self._buf = np.zeros((len(self._dsets), chunk_rows))
        self._nbuf = 0

    def append(self, block: np.ndarray) -> None:
        """Append rows (n, ncolumns); every full chunk is written and flushed to disk."""
        i = 0
        n = block.shape[0]
        cap = self._buf.shape[1]
        while i < n:
            take = min(cap - self._nbuf, n - i)
            self._buf[:, self._nbuf : self._nbuf + take] = block[i : i + take].T
            self._nbuf += take
            i += take
            if self._nbuf == cap:
                self.flush()

    def flush(self) -> None:
        """Write the buffered rows and flush the file (readable after a crash up to here)."""
        n = self._nbuf
        if n == 0:
            return
        a, b = self.rows, self.rows + n
        mspace = h5py.h5s.create_simple((n,))
        for j, ds in enumerate(self._dsets):
            ds.id.set_extent((b,))
            fspace = ds.id.get_space()
            fspace.select_hyperslab((a,), (n,))
            # low-level write: the high-level selection machinery costs more than the data
            ds.id.write(mspace, fspace, np.ascontiguousarray(self._buf[j, :n]))
        self.rows = b
        self._nbuf = 0
        self._f.flush()

    def close(self) -> None:
        if self._f.id.valid:
            self.flush()
            self._f.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class Results:
    """Channels of a run as arrays, with their units."""

    time: np.ndarray
    channels: Mapping[str, np.ndarray]
    units: dict[str, str]
    descriptions: dict[str, str]
    attrs: dict[str, Any]

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "time":
            return self.time
        try:
            return self.channels[key]
        except KeyError:
            raise TwinError(
                f"no channel {key!r}; channels are 'time' and {sorted(self.channels)}"
            ) from None

    def unit(self, key: str) -> str:
        return "s" if key == "time" else self.units[key]

    def as_dict(self) -> dict[str, np.ndarray]:
        """Flat dict for ``pandas.DataFrame(results.as_dict())``."""
        return {"time": self.time, **self.channels}


class _LazyChannels(Mapping):
    """Channels read from the file on first access (and kept): a summary of a long run reads
    the few channels its metrics use, not the whole file."""

    def __init__(self, path: Path, keys: list[str], n: int) -> None:
        self._path, self._keys, self._n = path, keys, n
        self._cache: dict[str, np.ndarray] = {}

    def __getitem__(self, key: str) -> np.ndarray:
        if key not in self._cache:
            if key not in self._keys:
                raise KeyError(key)
            with h5py.File(self._path, "r", libver="latest", swmr=True) as f:
                self._cache[key] = f[key.replace(".", "/")][: self._n]
        return self._cache[key]

    def __iter__(self):
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)


def load_results(path: str | Path, lazy: bool = False, until_s: float | None = None) -> Results:
    """Read ``results.h5`` (or a run directory containing it); ``lazy`` reads each channel only
    when it is first used; ``until_s`` keeps the rows before that time."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.h5"
    if not p.exists():
        raise TwinError(f"no results file at {p}")
    lengths: dict[str, int] = {}
    units: dict[str, str] = {}
    descs: dict[str, str] = {}
    with h5py.File(p, "r", libver="latest", swmr=True) as f:
        time = f["time"][()]
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}

        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Dataset) and name != "time":
                key = name.replace("/", ".")
                lengths[key] = obj.shape[0]
                units[key] = str(obj.attrs.get("unit", ""))
                descs[key] = str(obj.attrs.get("description", ""))

        f.visititems(visit)
        # rows every channel holds (a killed run may leave the last flush partly written)
        n = min([len(time), *lengths.values()])
        if until_s is not None:
            n = min(n, int(np.searchsorted(time[:n], until_s, side="left")))
        if lazy:
            channels: Mapping[str, np.ndarray] = _LazyChannels(p, list(lengths), n)
        else:
            channels = {k: f[k.replace(".", "/")][:n] for k in lengths}
    return Results(time[:n], channels, units, descs, attrs)


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write ``summary.json`` atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(_clean(summary), indent=2, sort_keys=False) + "\n")
    tmp.replace(path)


def read_summary(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    if p.is_dir():
        p = p / "summary.json"
    return json.loads(p.read_text())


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
        with h5py.File(results_path, "a", libver="latest") as f:
            f.attrs["status"] = status
            f.attrs["trips"] = json.dumps(self.entries)
