"""One run's channels in the formats other tools read: CSV (pandas), MATLAB ``.mat``
(:func:`scipy.io.savemat`) and netCDF-4 (xarray with h5netcdf), written by ``twin export``.

Every format holds ``time`` [s] and the chosen channels at full double precision, with their SI
units: the CSV in its header (``ema.force_meas [N]``), the MAT file as a ``units`` struct
beside the data (``ema.force_meas`` and ``units.ema.force_meas``), the netCDF file as the
variables' ``units`` attributes, one group per station as in ``results.h5``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from twin.core.errors import TwinError
from twin.io.results import Results

__all__ = ["FORMATS", "export_csv", "export_mat", "export_netcdf", "export_results"]


def _target(path: str | Path) -> Path:
    p = Path(path)
    if p.is_dir():
        raise TwinError(f"{str(p)!r} is a folder; give the file to write")
    if not p.parent.is_dir():
        raise TwinError(f"{str(p.parent)!r}: no such folder")
    return p


def export_csv(res: Results, path: str | Path, channels: Sequence[str] | None = None,
               station: str | None = None) -> Path:  # fmt: skip
    """CSV with a ``time [s]`` column and one ``KEY [UNIT]`` column per channel; floats are
    written with the shortest text that reads back to the same double (``pandas.read_csv``)."""
    p = _target(path)
    df = res.to_dataframe(channels, station)
    units = df.attrs["units"]
    df = df.rename(columns={c: f"{c} [{units[c]}]" for c in df.columns})
    df.index.name = "time [s]"
    df.to_csv(p, float_format=None)
    return p


def export_mat(res: Results, path: str | Path, channels: Sequence[str] | None = None,
               station: str | None = None) -> Path:  # fmt: skip
    """MATLAB file (format 5): ``time`` and one struct per station with its channels as column
    vectors, ``units`` the same structure holding the unit texts, ``attrs`` the run's
    attributes (``load('x.mat'); plot(time, ema.force_meas)``)."""
    from scipy.io import savemat

    p = _target(path)
    keys = res.select(channels, station)
    data: dict[str, object] = {"time": np.asarray(res.time)}
    units: dict[str, object] = {"time": "s"}
    for k in keys:
        group, name = k.split(".", 1)
        data.setdefault(group, {})[name] = np.asarray(res.channels[k])  # type: ignore[index]
        units.setdefault(group, {})[name] = res.units[k]  # type: ignore[index]
    data["units"] = units
    data["attrs"] = {k: v for k, v in res.attrs.items() if isinstance(v, str | int | float)}
    savemat(p, data, oned_as="column", long_field_names=True, do_compression=False)
    return p


def export_netcdf(res: Results, path: str | Path, channels: Sequence[str] | None = None,
                  station: str | None = None) -> Path:  # fmt: skip
    """netCDF-4 file (HDF5 underneath, through xarray and h5netcdf): ``time`` in the root group,
    each station's channels in its group on the ``time`` dimension, CF ``units``."""
    p = _target(path)
    keys = res.select(channels, station)
    import xarray as xr

    attrs = {k: v for k, v in res.attrs.items() if isinstance(v, str | int | float)}
    root = xr.Dataset(coords={"time": ("time", np.asarray(res.time),
                                       {"units": "s", "long_name": "simulation time"})},
                      attrs=attrs)  # fmt: skip
    root.to_netcdf(p, engine="h5netcdf", mode="w")
    for group in dict.fromkeys(k.split(".", 1)[0] for k in keys):
        sel = [k.split(".", 1)[1] for k in keys if k.split(".", 1)[0] == group]
        ds = res.to_xarray(sel, station=group)
        ds.attrs = {}
        ds.to_netcdf(p, engine="h5netcdf", mode="a", group=group)
    return p


#: ``twin export`` option -> writer
FORMATS = {"csv": export_csv, "mat": export_mat, "netcdf": export_netcdf}


def export_results(res: Results, fmt: str, path: str | Path,
                   channels: Sequence[str] | None = None,
                   station: str | None = None) -> Path:  # fmt: skip
    """Write ``res`` as ``fmt`` (a key of :data:`FORMATS`)."""
    if fmt not in FORMATS:
        raise TwinError(f"export format {fmt!r}: must be one of {list(FORMATS)}")
    return FORMATS[fmt](res, path, channels, station)
