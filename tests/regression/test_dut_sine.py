"""[AL] 6.3 Figures 26 and 28: sine inputs of the DUT at 0.2 and 1 Hz, load proportional to the
DUT position; with the feed-forward link the force tracks the reference on both sides.
Measured (twin, issue 3 note, the feed-forward told the plant's parameters, ideal valve): RMS
error / reference peak 1.0 % and 7.5 % (EMA 0.2 / 1 Hz), 1.6 % and 2.7 % (SHA 0.2 / 1 Hz);
without feed-forward 94 % and 445 % (EMA), 9 % and 41 % (SHA). Issue 17 (calibrated DUT models,
tuned link, the valve's null bias, asymmetry and hysteresis): 5.1 % and 11.5 % (EMA), 2.2 % and
4.2 % (SHA).
"""

import pytest

import twin

# force tracking with feed-forward: RMS error below 15 % of the reference peak (a 1 kN peak on
# the EMA side's basic volume: the valve's 0.1 % hysteresis alone is +-38 N of force error)
REL_RMS_MAX = 0.15


@pytest.mark.parametrize("name", ["ema-sine-0.2hz", "ema-sine-1hz", "sha-sine-0.2hz",
                                  "sha-sine-1hz"])  # fmt: skip
def test_force_tracks_reference_with_feed_forward(name, tmp_path):
    out = twin.run(name, out_dir=tmp_path)
    m = out.summary["metrics"]
    assert out.summary["status"] == "completed"
    assert m["force_error_rms_n"] / m["force_ref_peak_n"] < REL_RMS_MAX


@pytest.mark.parametrize("name", ["ema-sine-1hz", "sha-sine-1hz"])
def test_feed_forward_is_what_makes_it_track(name, tmp_path):
    with_ff = twin.run(name, out_dir=tmp_path / "ff").summary["metrics"]
    without = twin.run(name, {"feedforward.enabled": False}, tmp_path / "p").summary["metrics"]
    assert with_ff["force_error_rms_n"] < 0.2 * without["force_error_rms_n"]
