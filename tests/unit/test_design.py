"""Control design on the linearised station (issue 4): operating-point grid, volume study."""

import itertools

import numpy as np
import pytest

from twin.analysis.design import loop_gain_grid, volume_study, with_total_volume
from twin.analysis.linear import operating_point
from twin.config import load_scenario

PL = np.array([-150e5, -100e5, -50e5, 0.0, 50e5, 100e5, 150e5])
V = np.array([-0.2, -0.1, -0.02, 0.0, 0.02, 0.1, 0.2])
SYMMETRIC = {"hydraulics.valve.flow_gain_asymmetry": 0.0, "hydraulics.valve.null_bias": 0.0}


def test_zero_load_zero_speed_is_the_highest_loop_gain_unless_overrun():
    """[AL] 5.1: zero load and speed is the worst case, i.e. the highest loop gain (at the
    60 Hz crossover). True at zero speed for every load and whenever load and motion agree
    (P_L v >= 0). Where the load overruns the piston (P_L v < 0: the DUT pushing the load
    cylinder into its pressurised chamber, the air-load system's usual state) the valve sees
    Ps - Pt + |P_L| and the gain rises by sqrt((Ps - Pt + |P_L|) / (Ps - Pt)): up to +1.8 dB
    at 150 bar, which the design margin has to cover. On the symmetric valve; the shipped
    valve's flow gain asymmetry s makes the null's side (the negative one, where the leakage
    lands balance) 1 - s of the other: see the next test."""
    sc = load_scenario("ema-locked-step", SYMMETRIC)
    g = loop_gain_grid(sc, sc.controller.proportional_gain_1_n, PL, V)
    g0 = g[3, 3]
    for i, pl in enumerate(PL):
        for j, v in enumerate(V):
            if (i, j) == (3, 3):
                continue
            if pl * v >= 0:
                assert g[i, j] < g0
            else:
                sup = sc.hydraulics.supply
                drop = sup.supply_pressure_pa - sup.return_pressure_pa
                expected = np.sqrt((drop + abs(pl)) / drop)
                assert g[i, j] / g0 == pytest.approx(expected, rel=0.03)


def test_asymmetric_valve_raises_the_gain_off_null_by_its_asymmetry():
    """The shipped valve: at zero load and speed the spool sits on the side of its weaker lands
    (the leakage imbalance of the asymmetry puts the null there), so an operating point on the
    other side has up to 1/(1 - s) more loop gain than the design point (0.45 dB for s = 5 %)."""
    sc = load_scenario("ema-locked-step")
    s = sc.hydraulics.valve.flow_gain_asymmetry
    sym = loop_gain_grid(load_scenario("ema-locked-step", SYMMETRIC),
                         sc.controller.proportional_gain_1_n, PL, V)  # fmt: skip
    g = loop_gain_grid(sc, sc.controller.proportional_gain_1_n, PL, V)
    ratio = (g / g[3, 3]) / (sym / sym[3, 3])
    assert np.nanmax(ratio) == pytest.approx(1.0 / (1.0 - s), rel=0.01)
    assert np.nanmin(ratio) == pytest.approx(1.0, abs=0.01)


def test_operating_point_spool_passes_the_flow():
    sc = load_scenario("ema-locked-step")
    op = operating_point(sc.hydraulics, 50e5, 0.1)
    assert 0.0 < op.spool < 1.0
    assert op.kv_n == pytest.approx(0.00194 * op.kq_m3_s / op.kc_m3_s_pa)


def test_with_total_volume():
    p = with_total_volume(load_scenario("ema-locked-step").hydraulics, 10e-3)
    assert operating_point(p).volume_m3 == pytest.approx(10e-3)


def test_volume_study_equal_margins_gain_scales_and_dut_error_falls(tmp_path):
    """[AL] 5.2 Figure 13: larger volumes lower w_s and allow a proportionally larger gain at
    the same margins; the DUT-step force error falls accordingly."""
    rows = volume_study(load_scenario("ema-locked-step"), run_dir=tmp_path)
    pm = [r["phase_margin_deg"] for r in rows]
    gm = [r["gain_margin_db"] for r in rows]
    assert np.ptp(pm) < 0.1 and np.ptp(gm) < 0.2
    vols = np.array([r["volume_m3"] for r in rows])
    gains = np.array([r["gain_1_n"] for r in rows])
    ws = np.array([r["ws_rad_s"] for r in rows])
    # above the basic volume the oil dominates the capacitance: gain ~ V, w_s ~ 1 / V
    assert gains[3] / gains[1] == pytest.approx(vols[3] / vols[1], rel=0.05)
    assert ws[1] / ws[3] == pytest.approx(vols[3] / vols[1], rel=0.05)
    err = [r["dut_step_force_error_peak_n"] for r in rows]
    assert all(b < a for a, b in itertools.pairwise(err))
    assert err[-1] < 0.05 * err[0]
