"""[AL] 6.1.3, Figures 20 and 21, and the SHA model's command delay: the feed-forward link tuned
by the twin, its DUT models made wrong on purpose, the delay. Short runs and coarse grids here;
scripts/feedforward_studies.py prints the full tables (numbers in the closing note of issue 17).
"""

import numpy as np
import pytest

from twin.analysis.feedforward_study import delay_table, mismatch_table, tune_feedforward
from twin.config.parts import TUNED_FEEDFORWARD
from twin.controllers.feedforward import fit_inverse_flow
from twin.hydraulics.circuit import CircuitParams


@pytest.fixture(scope="module")
def tuning(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune")
    over = {"run.duration_s": 2.1}
    return {side: tune_feedforward(f"{side}-ff-tuning", out / side, overrides=over, gain=1.0,
                                   bias=0.0, settle_s=0.1, iterations=2)
            for side in ("ema", "sha")}  # fmt: skip


@pytest.mark.parametrize("side", ["ema", "sha"])
def test_fig20_tuning_minimises_the_feedback_command(tuning, side):
    """[AL] Figure 20: 'the feedback signal is close to zero'. From the untuned link (gain 1,
    bias 0) the tuning cuts the RMS feedback command by more than a third and leaves it a small
    part of the valve command (measured here 1.7 and 1.6 times smaller; the full tuning,
    scripts/feedforward_tuning.py: EMA 2.6 % -> 1.5 % of the valve command, SHA 10.2 % ->
    6.3 %) and the force error with it; a further step changes nothing (a fixed point)."""
    t = tuning[side]
    first, last = t.first, t.last
    print(side, [(r["gain"], r["bias"], r["u_fb_rms"] / r["u_rms"]) for r in t.rows])
    assert last["u_fb_rms"] < 0.67 * first["u_fb_rms"]
    assert last["u_fb_rms"] < 0.1 * last["u_rms"]
    assert last["force_error_rms_n"] < 0.67 * first["force_error_rms_n"]
    assert abs(t.rows[-1]["gain"] - t.rows[-2]["gain"]) < 5e-3


@pytest.mark.parametrize("side", ["ema", "sha"])
def test_tuned_bias_finds_the_valves_hydraulic_null(tuning, side):
    """[AL] 6.1.3: 'slightly biased to compensate for a small asymmetry in the servo valve'. The
    tuned link's command at zero flow, gain x c0 + bias, is the valve's hydraulic null -b to
    within the valve's hysteresis and the cubic's error near its kinked null (the shipped,
    fully tuned values too)."""
    p = CircuitParams()
    fit = fit_inverse_flow(p)
    tol = p.valve.hysteresis + fit.max_error
    for gain, bias in ((tuning[side].gain, tuning[side].bias), TUNED_FEEDFORWARD[side]):
        u0 = gain * fit.coefficients[0] + bias
        assert u0 == pytest.approx(-p.valve.null_bias, abs=tol), (side, gain, bias)


@pytest.fixture(scope="module")
def mismatch(tmp_path_factory):
    out = tmp_path_factory.mktemp("mismatch")
    ema = mismatch_table("ema-dut-step-ff", out / "ema", model="ema", errors=(-0.3, 0.1, 0.3))
    sha = mismatch_table("sha-dut-step-ff", out / "sha", model="sha", errors=(-0.3, 0.3),
                         parameters=(("bandwidth", "natural_frequency_rad_s"),))  # fmt: skip
    return ema, sha


def _cell(rows, label, e):
    return next(r for r in rows if r["parameter"] == label and r["error"] == e)


def test_fig21_mismatch_orderings_and_sizes(mismatch):
    """[AL] Figure 21: a wrong speed estimate costs force accuracy at low load. EMA step at
    1e5 N/m: an inertia 30 % high more than doubles the calibrated model's peak error (measured
    2.9 -> 8.0 kN) and the error grows with it (+10 %: 4.7 kN); the model's viscous friction
    hardly matters (+-30 %: within 5 %); a bandwidth 30 % high costs more than 30 % low. SHA
    step at 2e6 N/m: the error falls as the model's bandwidth rises (the calibrated model, fitted
    on its own loop, is slower than the real-time estimate wants)."""
    ema, sha = mismatch
    base = ema[0]["force_error_peak_n"]
    up10, up30 = _cell(ema, "inertia", 0.1), _cell(ema, "inertia", 0.3)
    assert up30["force_error_peak_n"] > 2.0 * base
    assert up30["force_error_peak_n"] > up10["force_error_peak_n"] > base
    for e in (-0.3, 0.3):
        assert _cell(ema, "friction", e)["force_error_peak_n"] == pytest.approx(base, rel=0.05)
    assert (_cell(ema, "bandwidth", 0.3)["force_error_rms_n"]
            > _cell(ema, "bandwidth", -0.3)["force_error_rms_n"])  # fmt: skip
    s0 = sha[0]["force_error_rms_n"]
    lo, hi = _cell(sha, "bandwidth", -0.3), _cell(sha, "bandwidth", 0.3)
    assert lo["force_error_rms_n"] > s0 > hi["force_error_rms_n"]


def test_sha_command_delay_table(tmp_path):
    """[AL] 6.1.3: 5 ms of command delay improved the SHA side, its model's speed estimate being
    slightly ahead. In the twin: on a 1 Hz sine 5 ms is better than none (measured RMS 228 ->
    191 N), on the DUT step every delay makes it worse (529 -> 626 N at 5 ms): the calibrated
    model leads the SHA in a sine, not after a step."""
    rows = delay_table(tmp_path, delays_s=(0.0, 0.005, 0.01))
    err = {(r["scenario"], r["delay_s"]): r["force_error_rms_n"] for r in rows}
    step = [err[("sha-dut-step-ff", d)] for d in (0.0, 0.005, 0.01)]
    sine = [err[("sha-sine-1hz", d)] for d in (0.0, 0.005, 0.01)]
    assert step[0] < step[1] < step[2]
    assert sine[1] < sine[0] and sine[1] < sine[2]
    assert np.argmin(sine) == 1
