"""Crash-safe results (issue 9): a run killed with SIGKILL mid-run leaves a readable
``results.h5`` holding every row up to its last flushed chunk, bit-identical to the same rows of
an undisturbed run (same scenario, same seed); Ctrl-C (SIGINT) ends a run cleanly with the
status 'interrupted' in ``summary.json``."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import twin
from twin.io.results import load_results, read_summary

SCENARIO = "ema-locked-step"
CHUNK_S = 0.05  # compiled-loop chunk; the writer flushes every 4096 rows (0.41 s at 10 kHz)


def _start(out, duration_s: float) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "twin", "run", SCENARIO, "--out", str(out),
           "--set", f"run.duration_s={duration_s}", "--set", f"run.chunk_s={CHUNK_S}"]  # fmt: skip
    with open(out.parent / f"{out.name}.stderr", "wb") as err:  # the child keeps its own copy
        return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)


def _stderr(out) -> str:
    return (out.parent / f"{out.name}.stderr").read_text()


def _wait_for_rows(out, proc, min_rows: int, timeout_s: float = 120.0) -> int:
    """Poll the file as a SWMR reader while the run writes it."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        assert proc.poll() is None, _stderr(out)
        path = out / "results.h5"
        if path.exists():
            try:
                with h5py.File(path, "r", libver="latest", swmr=True) as f:
                    ds = f["time"]
                    ds.refresh()
                    if ds.shape[0] >= min_rows:
                        return ds.shape[0]
            except (OSError, KeyError):
                pass  # the writer has not finished creating the file yet
        time.sleep(0.05)
    raise AssertionError(f"no {min_rows} rows in {path} within {timeout_s} s")


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    out = tmp_path_factory.mktemp("killed")
    proc = _start(out, 600.0)  # 10 simulated minutes: it is killed long before the end
    seen = _wait_for_rows(out, proc, 2000)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    return out, seen


def test_results_of_a_killed_run_open_and_hold_the_flushed_rows(killed):
    out, seen = killed
    res = load_results(out)
    n = len(res.time)
    assert n >= seen  # at least what a reader saw before the kill
    dt = res.time[1] - res.time[0]
    assert np.all(np.diff(res.time) > 0)
    np.testing.assert_allclose(np.diff(res.time), dt, rtol=1e-9)
    for key, v in res.channels.items():
        assert len(v) == n, key
        assert np.all(np.isfinite(v)), key


def test_rows_of_a_killed_run_equal_an_undisturbed_run(killed, tmp_path):
    out, _ = killed
    res = load_results(out)
    n = len(res.time)
    dur = (n + 1) * (res.time[1] - res.time[0])
    ref = twin.run(SCENARIO, {"run.duration_s": round(dur, 9), "run.chunk_s": CHUNK_S}, tmp_path)
    for key in ("ema.force_meas", "ema.p_a", "ema.x_rod", "ema.spool"):
        np.testing.assert_array_equal(res[key], ref.results[key][:n], err_msg=key)


def test_ctrl_c_ends_a_run_cleanly(tmp_path):
    proc = _start(tmp_path, 600.0)
    _wait_for_rows(tmp_path, proc, 1000)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    assert "Traceback" not in _stderr(tmp_path), _stderr(tmp_path)
    s = read_summary(tmp_path / "summary.json")
    assert s["status"] == "interrupted"
    assert "interrupted" in s["message"]
    res = load_results(tmp_path)
    assert res.time[-1] == pytest.approx(s["sim_time_s"], abs=2 * CHUNK_S)


def test_lazy_results_read_the_same_data_as_eager(killed):
    out, _ = killed
    eager, lazy = load_results(out), load_results(out, lazy=True)
    assert list(lazy.channels) == list(eager.channels)
    for key in ("ema.force_meas", "ema.p_b"):
        np.testing.assert_array_equal(lazy[key], eager[key])
    with pytest.raises(twin.TwinError, match="no channel"):
        lazy["ema.nonexistent"]


def test_trips_of_a_killed_run_are_on_disk(tmp_path):
    """A trip streams to ``trips.jsonl`` when it happens: a run killed later still has it."""
    import json

    out = tmp_path / "tripped"
    cmd = [sys.executable, "-m", "twin", "run", SCENARIO, "--out", str(out),
           "--set", "run.duration_s=600.0", "--set", f"run.chunk_s={CHUNK_S}",
           "--set", 'events=[{kind="estop", time_s=0.02}]']  # fmt: skip
    with open(tmp_path / "tripped.stderr", "wb") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
    _wait_for_rows(out, proc, 5000)  # 0.5 s simulated: well past the trip at 0.02 s
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    lines = (out / "trips.jsonl").read_text().splitlines()
    trips = [json.loads(x) for x in lines]
    assert [(e["event"], e["cause"], e["time_s"]) for e in trips] == [("trip", "estop", 0.02)]
    assert not (out / "summary.json").exists() or read_summary(out)["status"] != "completed"
