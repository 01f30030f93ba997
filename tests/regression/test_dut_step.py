"""[AL] 5.2 Figures 12b and 14, DUT steps of 10 mm with the load proportional to the DUT position:
the SHA side tracks well, the EMA side is badly hit by the flow disturbance with the basic volume
and much better with 2.5 L per chamber and with the feed-forward link; the disturbance matters
most at low force. The ordering is asserted, not the exact numbers (twin numbers in the closing
note of issue 3)."""

import pytest

from twin.analysis.studies import dut_step_table


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    rows = dut_step_table(tmp_path_factory.mktemp("dutstep"))
    assert all(r["status"] == "completed" for r in rows)
    return {(r["case"], r["feedforward"]): r for r in rows}


def _rel(row):
    return row["force_error_peak_n"] / row["force_ref_peak_n"]


SHA = "SHA, 2e6 N/m"
EMA = "EMA basic volume, 1e5 N/m"
EMA_V = "EMA 2.5 L/chamber, 1e5 N/m"
EMA_VH = "EMA 2.5 L/chamber, 5e5 N/m"


def test_ema_basic_volume_badly_hit(table):
    assert _rel(table[(EMA, False)]) > 5.0  # error many times the reference itself


def test_sha_side_tracks_far_better_than_ema_basic(table):
    assert _rel(table[(SHA, False)]) < _rel(table[(EMA, False)]) / 10


def test_volumes_much_better(table):
    assert (
        table[(EMA_V, False)]["force_error_peak_n"]
        < 0.25 * table[(EMA, False)]["force_error_peak_n"]
    )


@pytest.mark.parametrize("case", [SHA, EMA, EMA_V, EMA_VH])
def test_feed_forward_at_least_halves_the_peak_error(table, case):
    assert (
        table[(case, True)]["force_error_peak_n"] < 0.5 * table[(case, False)]["force_error_peak_n"]
    )


def test_disturbance_matters_most_at_low_force(table):
    assert _rel(table[(EMA_VH, False)]) < 0.5 * _rel(table[(EMA_V, False)])


def test_sha_side_tracks_well_with_the_feed_forward(table):
    """[AL] 5.2: 'the performance on the SHA side is satisfying'. With the calibrated link the
    SHA side's peak error is a small part of its reference (measured 13 %, RMS 5.4 %; without
    the link 49 %)."""
    r = table[(SHA, True)]
    assert r["force_error_peak_n"] < 0.2 * r["force_ref_peak_n"]
    assert r["force_error_rms_n"] < 0.08 * r["force_ref_peak_n"]
