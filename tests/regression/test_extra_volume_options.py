"""[AL] 6.2, Figures 22 to 24: extra volumes in containers. Option A (hoses through the valve
block): with the gain tuned for the large volume, load-cell feedback goes unstable (the high
frequencies see the small chamber); load-pressure and mix feedback are stable; the EKF cleans
the fed-back force of pump pulsation and sensor noise. Option B (containers at the ports):
load-cell and mix feedback both stable."""

import numpy as np
import pytest

import twin


def test_option_a_load_cell_feedback_is_stopped_with_the_supervisor_armed(tmp_path):
    """With the supervisor armed the unstable loop is stopped before the DUT is hurt. At option
    A's designed gain (twin.analysis.filter_study) the load-cell loop is unstable from the start
    and grows fast enough that the instability monitor (the valve command saturating in
    alternate directions, 209 Hz, at 48 ms) stops the run before any trip (measured); the DUT's
    load stays below its limit either way."""
    out = twin.run("ema-option-a-loadcell", out_dir=tmp_path)
    s = out.summary
    assert s["status"] in ("tripped", "diverged"), s["message"]
    if s["status"] == "tripped":
        assert s["trips"][0]["cause"] in ("valve_monitor", "force_error", "force_limit")
    else:
        assert "force loop unstable" in s["message"]
    res = twin.load_results(tmp_path)
    assert np.max(np.abs(res["ema.dut_load"])) < s["safety"]["dut_force_limit_n"]


def test_option_a_load_cell_feedback_is_reported_unstable(tmp_path):
    # the supervisor off, to see the loop itself
    out = twin.run("ema-option-a-loadcell", {"safety.enabled": False}, out_dir=tmp_path)
    s = out.summary
    assert s["status"] == "diverged"
    msg = s["message"]
    assert "force loop unstable" in msg and "oscillation at" in msg and "Hz" in msg
    freq = float(msg.split("oscillation at")[1].split("Hz")[0])
    assert 100.0 < freq < 400.0  # above the hose resonance, where only the chamber is seen
    # the results up to the stop are kept and readable
    res = twin.load_results(tmp_path)
    assert res.time[-1] == pytest.approx(s["sim_time_s"], abs=0.06)
    assert np.all(np.isfinite(res["ema.force_meas"]))


# RMS force error / reference peak over the run after the DUT's step (measured: option A 10.1,
# 8.2, 8.3 % at its designed gain, option B 3.3 and 5.0 %; 10 mm step at 5e5 N/m)
TRACKING_MAX = {"ema-option-a-pressure": 0.12, "ema-option-a-mix": 0.10,
                "ema-option-a-mix-ekf": 0.10, "ema-option-b-loadcell": 0.05,
                "ema-option-b-mix": 0.06}  # fmt: skip


@pytest.mark.parametrize("name", sorted(TRACKING_MAX))
def test_stable_feedbacks_track(tmp_path, name):
    out = twin.run(name, out_dir=tmp_path)
    assert out.summary["status"] == "completed", out.summary["message"]
    m = out.summary["metrics"]
    assert m["force_error_rms_n"] < TRACKING_MAX[name] * m["force_ref_peak_n"]


def _hf(x, dt, window_s=0.005):
    n = round(window_s / dt)
    return x - np.convolve(x, np.ones(n) / n, mode="same")


@pytest.fixture(scope="module")
def ekf_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("ekf")
    with_ekf = twin.run("ema-option-a-mix-ekf", out_dir=d / "ekf").results
    without = twin.run("ema-option-a-mix-ekf", {"controller.feedback": "mix"}, d / "mix").results
    return with_ekf, without


def test_ekf_removes_high_frequency_content_with_little_lag(ekf_runs):
    """Measured: high-frequency (> ~100 Hz) RMS of the fed-back force 30.5 N (mix) -> 15.1 N
    (EKF), lag 0.2 ms."""
    r, r_mix = ekf_runs
    t = r.time
    dt = t[1] - t[0]
    sel = (t > 0.15) & (t < 0.29)
    before = np.std(_hf(r_mix["ema.force_feedback"], dt)[sel])
    after = np.std(_hf(r["ema.force_feedback"], dt)[sel])
    assert after < 0.6 * before
    a = r["ema.force_mix"][sel] - r["ema.force_mix"][sel].mean()
    b = r["ema.force_feedback"][sel] - r["ema.force_feedback"][sel].mean()
    lags = np.arange(-50, 51)
    cc = [np.dot(a[50:-50], np.roll(b, -k)[50:-50]) for k in lags]
    lag_s = lags[int(np.argmax(cc))] * dt
    assert 0.0 <= lag_s < 1e-3


def test_ekf_is_consistent(ekf_runs):
    """Normalised innovation squared against chi-square(1): mean near 1, 95 % below 3.84."""
    r, _ = ekf_runs
    nis = r["ema.ekf_nis"][r.time > 0.01]
    assert 0.5 < nis.mean() < 1.5
    assert 0.93 < np.mean(nis < 3.84) < 0.99


def test_same_seed_same_bits_other_seed_other_noise(tmp_path):
    a = twin.run("ema-option-a-mix-ekf", {"run.duration_s": 0.05}, tmp_path / "a").results
    b = twin.run("ema-option-a-mix-ekf", {"run.duration_s": 0.05}, tmp_path / "b").results
    c = twin.run("ema-option-a-mix-ekf", {"run.duration_s": 0.05, "run.seed": 2},
                 tmp_path / "c").results  # fmt: skip
    for key in a.channels:
        assert np.array_equal(a.channels[key], b.channels[key]), key
    assert not np.array_equal(a["ema.force_lc_meas"], c["ema.force_lc_meas"])
