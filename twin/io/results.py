"""Streaming results files and summaries.

``results.h5`` (HDF5, readable from MATLAB with ``h5read``, from Python with h5py, xarray
(``engine="h5netcdf"``) or :func:`load_results`): a ``time`` dataset (s) and one dataset per
channel at ``/<station>/<channel>``, each with ``unit`` and ``description`` attributes and their
CF names ``units`` and ``long_name``; ``time`` is the HDF5 dimension scale of every channel (so
netCDF tools and xarray see a ``time`` dimension). The file's attributes carry
``format_version`` (:data:`FORMAT_VERSION`), the scenario, the rates and the versions of the
twin and the libraries it ran on. Rows are appended in chunks at the log rate and the file is
flushed after every chunk (single-writer/multiple-reader mode), so memory stays flat and a killed
run leaves a readable file up to its last chunk; chunks can be compressed (``run.compression``).
``summary.json`` holds the metrics and how the run ended.

Format versions: ``1.0`` (no ``format_version`` attribute) had the datasets and ``unit``
attributes only; ``1.1`` adds the dimension scale, ``units``/``long_name``, the versions and
optional gzip compression (the datasets and their values are the same).
"""

from __future__ import annotations

import difflib
import errno
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from twin.core.errors import TwinError
from twin.io.h5open import LIBVER, open_h5, superblock_flags
from twin.io.rundir import repair_if_killed
from twin.io.summary import read_summary

__all__ = ["COMPRESSIONS", "FORMAT_VERSION", "Results", "ResultsWriter", "ensure_space",
           "load_results", "read_summary"]  # fmt: skip

#: Layout version of ``results.h5`` (major.minor; a minor step only adds).
FORMAT_VERSION = "1.1"
#: ``run.compression`` -> h5py filter options of each channel (gzip: readable by every HDF5
#: tool, MATLAB included; the byte shuffle before it packs doubles better).
COMPRESSIONS: dict[str, dict[str, Any]] = {
    "none": {},
    "gzip": {"compression": "gzip", "compression_opts": 4, "shuffle": True},
}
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
    compression : str
        A key of :data:`COMPRESSIONS` (``"none"``, ``"gzip"``).
    dimension_scales : bool
        Attach ``/time`` as every channel's dimension scale (default; off only to measure what
        it costs, ``scripts/results_cost.py``).
    """

    def __init__(
        self,
        path: Path,
        columns: Sequence[tuple[str, str, str, str]],
        attrs: dict[str, Any] | None = None,
        chunk_rows: int = 4096,
        compression: str = "none",
        dimension_scales: bool = True,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise TwinError(f"compression {compression!r}: must be one of {list(COMPRESSIONS)}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # a chunk cache of two chunks per dataset: the writer only ever touches the last chunk,
        # and HDF5's default (1 MiB per dataset) would hold ~50 MiB of finished chunks
        self._f = h5py.File(self.path, "w", libver=LIBVER, rdcc_nbytes=2 * 8 * chunk_rows)
        self._dsets = []
        filters = COMPRESSIONS[compression]
        for group, name, unit, desc in columns:
            key = f"{group}/{name}" if group else name
            ds = self._f.create_dataset(
                key, shape=(0,), maxshape=(None,), chunks=(chunk_rows,), dtype="f8",
                **filters,
            )  # fmt: skip
            ds.attrs["unit"] = unit
            ds.attrs["description"] = desc
            ds.attrs["units"] = unit  # CF
            ds.attrs["long_name"] = desc
            self._dsets.append(ds)
        if dimension_scales:
            _attach_time_scale(self._f)
        self._f.attrs["format_version"] = FORMAT_VERSION
        self._f.attrs["compression"] = compression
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


def _attach_time_scale(f: h5py.File) -> None:
    """Make ``/time`` the dimension scale of every other dataset (before SWMR starts: it writes
    attributes)."""
    if "time" not in f:
        return
    t = f["time"]
    t.make_scale("time")
    found: list[h5py.Dataset] = []
    f.visititems(
        lambda n, o: found.append(o) if isinstance(o, h5py.Dataset) and n != "time" else None
    )
    for ds in found:
        ds.dims[0].attach_scale(t)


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

    @property
    def stations(self) -> list[str]:
        """The channel groups (stations, ``flight``, ...) in file order."""
        return list(dict.fromkeys(k.split(".", 1)[0] for k in self.channels))

    def select(self, channels: Sequence[str] | None = None, station: str | None = None
               ) -> list[str]:  # fmt: skip
        """Full channel keys (``ema.force_meas``) of a selection: ``station`` keeps one group,
        ``channels`` names full keys or names within the group(s) (``force_meas``).

        Raises
        ------
        TwinError
            An unknown station or channel (with the known ones or a close match).
        """
        keys = list(self.channels)
        if station is not None:
            if station not in self.stations:
                raise TwinError(f"no station {station!r} in the results; stations: "
                                f"{', '.join(self.stations)}")  # fmt: skip
            keys = [k for k in keys if k.split(".", 1)[0] == station]
        if not channels:
            return keys
        out: list[str] = []
        for c in channels:
            hit = [k for k in keys if k == c or k.split(".", 1)[1] == c]
            if not hit:
                names = sorted({*keys, *(k.split(".", 1)[1] for k in keys)})
                near = difflib.get_close_matches(c, names, n=3, cutoff=0.6)
                hint = (f"; did you mean {', '.join(near)}?" if near
                        else f"; {len(names)} channels, e.g. {', '.join(names[:4])}")  # fmt: skip
                where = f" in station {station!r}" if station else ""
                raise TwinError(f"no channel {c!r}{where}{hint}")
            out += [k for k in hit if k not in out]
        return out

    def to_dataframe(self, channels: Sequence[str] | None = None, station: str | None = None):
        """The channels as a :class:`pandas.DataFrame` indexed by ``time`` [s], one column per
        channel (``ema.force_meas``; with ``station`` the short names); the SI units are in
        ``df.attrs["units"]``, the file's attributes in ``df.attrs["results"]``."""
        import pandas as pd

        keys = self.select(channels, station)
        name = (lambda k: k.split(".", 1)[1]) if station else (lambda k: k)
        df = pd.DataFrame({name(k): np.asarray(self.channels[k]) for k in keys},
                          index=pd.Index(self.time, name="time"))  # fmt: skip
        df.attrs["units"] = {"time": "s", **{name(k): self.units[k] for k in keys}}
        df.attrs["results"] = dict(self.attrs)
        return df

    def to_xarray(self, channels: Sequence[str] | None = None, station: str | None = None):
        """The channels as an :class:`xarray.Dataset` on a ``time`` coordinate [s], each
        variable with ``units`` and ``long_name`` (CF) and ``unit``; names as
        :meth:`to_dataframe`."""
        import xarray as xr

        keys = self.select(channels, station)
        name = (lambda k: k.split(".", 1)[1]) if station else (lambda k: k)
        data = {
            name(k): ("time", np.asarray(self.channels[k]),
                      {"units": self.units[k], "unit": self.units[k],
                       "long_name": self.descriptions.get(k, "")})
            for k in keys
        }  # fmt: skip
        attrs = {k: v for k, v in self.attrs.items() if isinstance(v, str | int | float)}
        return xr.Dataset(
            data,
            coords={"time": ("time", self.time, {"units": "s", "long_name": "simulation time"})},
            attrs=attrs,
        )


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
