"""results.h5 opens in the tools users have (issue 16): xarray sees a ``time`` dimension, the
CF ``units`` sit beside ``unit``, the versions are in the file and the summary; ``twin export``
writes CSV, MAT and netCDF that read back to the same doubles; gzip compression changes the
file, not its values."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pandas as pd
import pytest
import scipy.io
import xarray as xr

import twin
from twin.cli import main
from twin.io.results import FORMAT_VERSION


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmt") / "run"
    twin.run("ema-locked-step", {"run.duration_s": 0.03}, out)
    return out


def test_xarray_opens_the_station_group_on_a_time_dimension(run_dir):
    with xr.open_dataset(run_dir / "results.h5", engine="h5netcdf", group="ema") as ds:
        assert dict(ds.sizes) == {"time": 300}
        assert ds["force_meas"].dims == ("time",)
        assert ds["force_meas"].attrs["units"] == "N"
        assert ds["force_meas"].attrs["unit"] == "N"
        with h5py.File(run_dir / "results.h5", "r") as f:
            np.testing.assert_array_equal(ds["force_meas"].values, f["ema/force_meas"][()])
    with xr.open_dataset(run_dir / "results.h5", engine="h5netcdf") as root:
        assert root["time"].attrs["units"] == "s"
        assert root.sizes["time"] == 300


def test_versions_and_format_in_file_and_summary(run_dir):
    summ = json.loads((run_dir / "summary.json").read_text())
    v = summ["versions"]
    for k in ("twin", "mujoco", "jsbsim", "numba", "python"):
        assert v[k] and v[k] != "unknown", k
    assert summ["results_format_version"] == FORMAT_VERSION
    with h5py.File(run_dir / "results.h5", "r") as f:
        assert f.attrs["format_version"] == FORMAT_VERSION
        for k in ("twin", "mujoco", "jsbsim", "numba"):
            assert f.attrs[f"version_{k}"] == v[k]
        if "git_commit" in v:
            assert f.attrs["version_git_commit"] == v["git_commit"]


def test_export_mat_reads_back_with_loadmat(run_dir, tmp_path):
    out = tmp_path / "run.mat"
    assert main(["export", str(run_dir), "--mat", str(out)]) == 0
    m = scipy.io.loadmat(out, simplify_cells=True)
    res = twin.load_results(run_dir)
    np.testing.assert_array_equal(m["time"], res.time)
    for key, values in res.channels.items():
        group, name = key.split(".", 1)
        np.testing.assert_array_equal(m[group][name], values, err_msg=key)
        assert m["units"][group][name] == res.units[key]


def test_export_csv_reads_back_with_pandas(run_dir, tmp_path):
    out = tmp_path / "run.csv"
    assert main(["export", str(run_dir), "--csv", str(out), "--station", "ema",
                 "--channels", "force_meas", "p_a", "x_rod"]) == 0  # fmt: skip
    df = pd.read_csv(out)
    assert list(df.columns) == ["time [s]", "force_meas [N]", "p_a [Pa]", "x_rod [m]"]
    res = twin.load_results(run_dir)
    np.testing.assert_array_equal(df["time [s]"].to_numpy(), res.time)
    for name, unit in (("force_meas", "N"), ("p_a", "Pa"), ("x_rod", "m")):
        np.testing.assert_array_equal(df[f"{name} [{unit}]"].to_numpy(), res[f"ema.{name}"])


def test_export_netcdf_and_to_xarray(run_dir, tmp_path):
    out = tmp_path / "run.nc"
    assert main(["export", str(run_dir), "--netcdf", str(out), "--channels", "ema.spool"]) == 0
    res = twin.load_results(run_dir)
    with xr.open_dataset(out, engine="h5netcdf", group="ema") as ds:
        assert list(ds.data_vars) == ["spool"]
        np.testing.assert_array_equal(ds["spool"].values, res["ema.spool"])
    ds = res.to_xarray(station="ema")
    np.testing.assert_array_equal(ds["time"].values, res.time)
    assert ds["force_meas"].attrs["units"] == "N"
    df = res.to_dataframe(["force_ref"], station="ema")
    assert df.attrs["units"] == {"time": "s", "force_ref": "N"}


def test_export_refuses_unknown_channels_on_one_line(run_dir, tmp_path, capsys):
    code = main(["export", str(run_dir), "--csv", str(tmp_path / "x.csv"), "--channels",
                 "force_mea"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "force_meas" in err  # did you mean
    assert not (tmp_path / "x.csv").exists()


def test_gzip_compression_keeps_every_value(run_dir, tmp_path):
    out = twin.run("ema-locked-step", {"run.duration_s": 0.03, "run.compression": "gzip"},
                   tmp_path / "gz")  # fmt: skip
    with h5py.File(out.out_dir / "results.h5", "r") as fz, \
         h5py.File(run_dir / "results.h5", "r") as fp:  # fmt: skip
        assert fz.attrs["compression"] == "gzip"
        assert fz["ema/force_meas"].compression == "gzip"
        assert fp["ema/force_meas"].compression is None
        names: list[str] = []
        fp.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert len(names) > 30
        for n in names:
            np.testing.assert_array_equal(fz[n][()], fp[n][()], err_msg=n)
