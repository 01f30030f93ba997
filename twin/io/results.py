"""Streaming results files and summaries.

``results.h5`` (HDF5, readable from MATLAB with ``h5read`` and from Python with h5py or
:func:`load_results`, which also gives a pandas-ready dict): a ``time`` dataset (s) and one
dataset per channel at ``/<station>/<channel>``, each with ``unit`` and ``description``
attributes. Rows are appended in chunks at the log rate and the file is flushed after every chunk
(single-writer/multiple-reader mode), so memory stays flat and a killed run leaves a readable file
up to its last chunk. ``summary.json`` holds the metrics and how the run ended.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from twin.core.errors import TwinError
from twin.io.h5open import open_h5, superblock_flags
from twin.io.rundir import repair_if_killed
from twin.io.summary import read_summary

__all__ = ["Results", "ResultsWriter", "ensure_space", "load_results", "read_summary"]

#: Free space kept beyond a write, for the file's metadata at its close [bytes] (assumed: HDF5
#: metadata of a few hundred datasets is well below 1 MiB).
SPACE_MARGIN = 1 << 20


def ensure_space(path: Path, nbytes: int) -> None:
    """Raise ``OSError(ENOSPC)`` unless the file system of ``path`` has ``nbytes`` plus
    :data:`SPACE_MARGIN` free (for the writing user)."""
    try:
        st = os.statvfs(Path(path).parent)
    except OSError:
        return
    free = st.f_bavail * st.f_frsize
    if free < nbytes + SPACE_MARGIN:
        raise OSError(
            errno.ENOSPC,
            f"No space left on device ({free / 2**20:.2f} MiB free, "
            f"{(nbytes + SPACE_MARGIN) / 2**20:.2f} MiB needed for the next chunk)",
            str(path),
        )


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
        self.failed: OSError | None = None  # the write error that stopped the writer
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
        """Write the buffered rows and flush the file (readable after a crash up to here).

        A write error (a full disk) is raised once; the writer then writes nothing more, so
        that the rows flushed before it stay readable."""
        n = self._nbuf
        if n == 0 or self.failed is not None:
            return
        try:
            self._write(n)
        except OSError as e:
            self.failed = e
            raise

    def _write(self, n: int) -> None:
        # HDF5 does not survive a full disk (a failed chunk write leaves the file unclosable and
        # the process crashes at exit): a write that would not fit is refused before it starts
        ensure_space(self.path, len(self._dsets) * 8 * self._buf.shape[1])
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
        """Flush what is buffered and close; after a write error, close without writing (an
        error of the close itself is dropped: the file holds what was flushed before)."""
        if not self._f.id.valid:
            return
        try:
            self.flush()
        finally:
            try:
                self._f.close()
            except (OSError, RuntimeError):
                # HDF5 reports a failed write at close as RuntimeError
                if self.failed is None:
                    raise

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
            try:
                with open_h5(self._path) as f:
                    self._cache[key] = f[key.replace(".", "/")][: self._n]
            except OSError as e:
                raise TwinError(f"{self._path}: channel {key!r} cannot be read: "
                                f"{str(e).splitlines()[0]}") from None  # fmt: skip
        return self._cache[key]

    def __iter__(self):
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)


def load_results(path: str | Path, lazy: bool = False, until_s: float | None = None) -> Results:
    """Read ``results.h5`` (or a run directory containing it); ``lazy`` reads each channel only
    when it is first used; ``until_s`` keeps the rows before that time. A run still writing, or
    killed, is read up to its last flushed chunk; a truncated or corrupt file is a one-line
    :class:`TwinError`, never a wait."""
    p = Path(path)
    if p.is_dir():
        p = p / "results.h5"
    if not p.exists():
        raise TwinError(f"no results file at {p}")
    if superblock_flags(p) > 0:
        repair_if_killed(p.parent)  # a killed run's file opens in every tool from here on
    lengths: dict[str, int] = {}
    units: dict[str, str] = {}
    descs: dict[str, str] = {}
    with open_h5(p) as f:
        if not isinstance(f.get("time"), h5py.Dataset):
            raise TwinError(f"{p}: not a results file of the twin (no 'time' dataset)")
        try:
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
        except OSError as e:
            raise TwinError(f"{p}: cannot be read (truncated or corrupt): "
                            f"{str(e).splitlines()[0]}") from None  # fmt: skip
    return Results(time[:n], channels, units, descs, attrs)
