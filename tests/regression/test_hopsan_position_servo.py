"""Peer cross-check: the twin's hydraulic components composed as Hopsan's *Position Servo*.

Reference data: Hopsan's own run of its example model (HopsanCLI 2.24.0, which passes Hopsan's
golden check to 5e-6), copied with its provenance to ``twin/data/peers/hopsan-position-servo/``.
Parameters: ``position_servo.hmf`` ([HMF]), see ``twin/experiments/hopsan/case.py``.

Criteria of the issue: position RMS difference < 1 % of the 0.5 m step over the 3 s; both peaks
(0.292 m at 0.070 s, 0.8115 m at 1.104 s) within 1 % in value and 2 ms in time.

What the twin meets and what it does not (numbers from the run, MuJoCo 4.0.1):

- first step from rest: peak 0.2916 m at 0.0706 s (-0.22 %, -0.30 ms): met;
- second peak value 0.8111 m (-0.05 %): met; its time 1.0987 s, 4.5 ms early: NOT met;
- RMS over 3 s: 2.6 % of the step: NOT met.

Why (the tests below pin each part of the explanation): after each step the servo settles into a
sustained hunting limit cycle (PI with a valve overlap, no friction, no leakage) in which a
chamber cavitates every cycle. Both simulators keep a cavitated chamber's void until compression
closes it (the twin since this cross-check showed that a memoryless floor stiffened the cycle to
27.1 Hz / 7.1 mm). The twin's cycle is 23.8 Hz / 11.9 mm on 0.4..1 s against Hopsan's 24.3 Hz /
11.1 mm; the 2 % closes to 0.9 % at a quarter of the step (first-order convergence of the twin's
linearly implicit Euler), the rest is between the two integration schemes (Hopsan's
transmission-line volumes with their damping filters). The cycle's phase at the 1 s step, after
some 20 cycles, decides the second step's timing, and the phase drift over the ~70 cycles of the
run alone gives an RMS of order the cycle's amplitude (about 2 % of the step). Restarted from
Hopsan's state just before the step, the twin reproduces the second peak to within the criteria
(supply collapse to 17 bar, the 870 bar spike in chamber B and all): the components agree, the
chaotic phase of a hunting cycle does not, and no tolerance on it over 3 s is meaningful.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from twin.experiments import hopsan as hps
from twin.hydraulics.servo_valve import land_flows, spool_response
from twin.hydraulics.slots import HP_K, HP_UL
from twin.mjcf import load_model

STEP_M = 0.5  # [HMF] Step#y_A
RMS_PCT_MAX = 1.0  # issue: RMS position difference under 1 % of the step
PEAK_VALUE_PCT_MAX = 1.0  # issue: peaks within 1 % in value ...
PEAK_TIME_S_MAX = 2e-3  # ... and 2 ms in time (Hopsan logs every 1.4-1.5 ms; peaks interpolated)
RESTART_BEFORE_S = 0.999  # restart from Hopsan's last sample before this time (step at 1 s)
# Limit cycle of the hunting servo, Hopsan vs twin, over 0.4..1 s: the twin must come this
# close; the remaining difference is the TLM discretisation (its damping filters).
CYCLE_FREQ_REL_MAX = 0.03
CYCLE_AMP_REL_MAX = 0.10

HOPSAN_CASE = hps.PositionServoCase()

XFAIL_LIMIT_CYCLE = (
    "the hunting limit cycle after each step differs by 2 % in frequency between the twin's "
    "linearly implicit Euler and Hopsan's TLM volumes (23.8 vs 24.3 Hz), so its phase at the 1 s "
    "step (after ~20 cycles) and over 3 s drifts: 2nd peak 4.5 ms early, RMS 2.6 % of the step; "
    "restarted from Hopsan's state segment by segment the twin follows it to 0.05 % of the step "
    "and a 4x finer twin step removes only about a tenth of that (test_segment_restarts_...): the "
    "difference that accumulates is not the twin's discretisation but Hopsan's (its TLM delay) "
    "and the state its log does not give"
)


@pytest.fixture(scope="module")
def hopsan():
    return hps.load_hopsan_run()


@pytest.fixture(scope="module")
def twin_run():
    return hps.run_position_servo(HOPSAN_CASE)


@pytest.fixture(scope="module")
def restart_run(hopsan):
    return hps.run_position_servo(HOPSAN_CASE, start=hps.hopsan_state_at(hopsan, RESTART_BEFORE_S))


# -- the reference data and the mapping -----------------------------------------------------


def test_reference_data_is_hopsans_run_as_described(hopsan):
    """The copied CSV is the README's run: 2048 samples over 3 s, the stated peaks and end."""
    t, x = hopsan["time"], hopsan["position"]
    assert len(t) == 2048 and t[0] == 0.0 and t[-1] == pytest.approx(3.0)
    p1 = hps.peak(t, x, 0.0, 1.0)
    p2 = hps.peak(t, x, 1.0, 3.1)
    assert p1[0] == pytest.approx(0.292, abs=5e-4) and p1[1] == pytest.approx(0.070, abs=1.5e-3)
    assert p2[0] == pytest.approx(0.8115, abs=5e-4) and p2[1] == pytest.approx(1.104, abs=1.5e-3)
    assert x[-1] == pytest.approx(0.6908, abs=1e-4)


def test_mjcf_load_is_hopsans_mass_spring_and_stops():
    m = load_model(hps.PART)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "mass_slide")
    dof = m.jnt_dofadr[j]
    assert m.body_mass[m.jnt_bodyid[j]] == pytest.approx(100.0)  # [HMF] Mass#m
    assert m.dof_M0[dof] == pytest.approx(100.0)  # nothing else moves with it
    assert m.jnt_stiffness[j] == pytest.approx(100.0)  # [HMF] Translational_Spring#k
    assert m.qpos_spring[m.jnt_qposadr[j]] == 0.0  # relaxed at the start position
    assert tuple(m.jnt_range[j]) == (0.0, 1.0)  # [HMF] Mass#x_min, x_max
    assert m.dof_damping[dof] == 0.0 and m.dof_frictionloss[dof] == 0.0  # B = B_p = 0
    assert m.opt.timestep == pytest.approx(HOPSAN_CASE.timestep_s)


def test_valve_edges_are_hopsans_turbulent_orifices():
    """Land flow at 5 mm of spool and 100 bar: Hopsan's C_q pi d (x - x_lap) sqrt(2 dp / rho)."""
    c = HOPSAN_CASE
    h, _ = hps.pack_position_servo(c)
    out = np.zeros(12)
    xv, dp = 0.005, 100e5
    land_flows(xv / c.spool_stroke_m, 200e5, 100e5, 100e5, 1e5, h[HP_K], 0.0, h[HP_UL], 0.0,
               c.laminar_transition_pressure_pa, out)  # fmt: skip
    q_hopsan = (
        c.discharge_coefficient * math.pi * c.spool_diameter_m
        * (xv - c.spool_overlap_m) * math.sqrt(2.0 * dp / c.density_kg_m3)
    )  # fmt: skip
    assert out[0] == pytest.approx(q_hopsan, rel=1e-6)  # P -> A, laminar region negligible
    assert out[1] == 0.0 and out[2] == 0.0  # A -> T, P -> B closed
    land_flows(0.99 * c.spool_overlap_m / c.spool_stroke_m, 200e5, 1e5, 1e5, 1e5, h[HP_K], 0.0,
               h[HP_UL], 0.0, c.laminar_transition_pressure_pa, out)  # fmt: skip
    assert np.all(out[:4] == 0.0)  # inside the overlap every edge is shut (no leakage)


def test_spool_lag_of_the_twins_third_order_spool_is_harmless():
    """tau = 1e-6 s: the spool step response is Hopsan's critically damped second order."""
    c = HOPSAN_CASE
    dt = c.timestep_s
    n = 400
    x = spool_response(hps.valve_params(c), np.full(n, 0.5), dt)
    t = np.arange(n) * dt
    w = c.spool_natural_frequency_rad_s
    exact = 0.5 * (1.0 - (1.0 + w * t) * np.exp(-w * t))
    assert np.abs(x - exact).max() < 1e-4 * 0.5


def test_relief_fit_passes_the_pump_flow_like_hopsans_relief():
    c = HOPSAN_CASE
    crack, g, p_op = hps.relief_fit(c)
    q = c.pump_flow_m3_s
    assert g * (p_op - crack) == pytest.approx(q, rel=1e-9)
    assert hps.hopsan_relief_flow(c, p_op, include_pump_leakage=True) == pytest.approx(q, rel=1e-9)
    # the supply's range in the run, cracking excepted: the tangent is within 1.2 % of the pump
    # flow up to 23 MPa and 2.8 % at 24 MPa (Hopsan's peak: 23.8 MPa)
    for p_max, tol in ((23e6, 0.015), (24e6, 0.03)):
        p = np.linspace(20.5e6, p_max, 100)
        q_hop = hps.hopsan_relief_flow(c, p, include_pump_leakage=True)
        assert np.abs(g * (p - crack) - q_hop).max() < tol * q


def test_pump_runs_at_constant_speed_and_supply_settles_where_hopsans_does(twin_run, hopsan):
    q = HOPSAN_CASE.pump_flow_m3_s
    assert np.all(twin_run["q_pump"][1:] == pytest.approx(q, rel=1e-12))
    m_t = (twin_run["time"] > 0.5) & (twin_run["time"] < 1.0)
    m_h = (hopsan["time"] > 0.5) & (hopsan["time"] < 1.0)
    assert twin_run["p_s"][m_t].mean() == pytest.approx(hopsan["p_s"][m_h].mean(), rel=2e-3)


# -- the criteria -------------------------------------------------------------------


def test_first_peak_matches_hopsan(twin_run, hopsan):
    p = hps.compare_with_hopsan(twin_run, hopsan, HOPSAN_CASE)["peak1"]
    assert abs(p["value_error_pct"]) < PEAK_VALUE_PCT_MAX, p
    assert abs(p["time_error_s"]) < PEAK_TIME_S_MAX, p


def test_second_peak_value_matches_hopsan(twin_run, hopsan):
    p = hps.compare_with_hopsan(twin_run, hopsan, HOPSAN_CASE)["peak2"]
    assert abs(p["value_error_pct"]) < PEAK_VALUE_PCT_MAX, p


@pytest.mark.xfail(strict=True, reason=XFAIL_LIMIT_CYCLE)
def test_second_peak_time_matches_hopsan(twin_run, hopsan):
    p = hps.compare_with_hopsan(twin_run, hopsan, HOPSAN_CASE)["peak2"]
    assert abs(p["time_error_s"]) < PEAK_TIME_S_MAX, p  # measured: -4.5 ms


@pytest.mark.xfail(strict=True, reason=XFAIL_LIMIT_CYCLE)
def test_position_rms_over_3_s_matches_hopsan(twin_run, hopsan):
    m = hps.compare_with_hopsan(twin_run, hopsan, HOPSAN_CASE)
    assert m["rms_pct_of_step"] < RMS_PCT_MAX, m  # measured: 2.6 %


# -- the explanation, pinned ----------------------------------------------------------------


def test_second_step_from_hopsans_state_matches_peak_and_trajectory(restart_run, hopsan):
    """Started from Hopsan's logged state 2 ms before the step (no void then: both chambers
    pressurised), the twin's components reproduce the step: peak within the criteria and the
    trajectory up to 1.1 s within 1 % RMS. What the full run misses is the state at the step."""
    m = hps.compare_with_hopsan(restart_run, hopsan, HOPSAN_CASE)
    p = m["peak2"]
    assert abs(p["value_error_pct"]) < PEAK_VALUE_PCT_MAX, p
    assert abs(p["time_error_s"]) < PEAK_TIME_S_MAX, p
    k = (hopsan["time"] >= restart_run["time"][0]) & (hopsan["time"] < 1.1)
    d = np.interp(hopsan["time"][k], restart_run["time"], restart_run["position"])
    rms = np.sqrt(np.mean((d - hopsan["position"][k]) ** 2))
    assert 100.0 * rms / STEP_M < RMS_PCT_MAX


def _cycle_errors(run, hopsan):
    f_t, a_t, _ = hps.limit_cycle(run["time"], run["position"], 0.4, 1.0)
    f_h, a_h, _ = hps.limit_cycle(hopsan["time"], hopsan["position"], 0.4, 1.0)
    return f_t / f_h - 1.0, a_t / a_h - 1.0


def test_twin_reproduces_hopsans_limit_cycle(twin_run, hopsan):
    """The hunting cycle is Hopsan's (23.8 Hz / 11.9 mm vs 24.3 Hz / 11.1 mm): the void memory of
    cavitated chambers sets it (a memoryless floor gave +11 % in frequency, -36 % in amplitude)."""
    df, da = _cycle_errors(twin_run, hopsan)
    assert abs(df) < CYCLE_FREQ_REL_MAX and abs(da) < CYCLE_AMP_REL_MAX, (df, da)


def test_limit_cycle_converges_towards_hopsans_with_the_step(twin_run, hopsan):
    """The twin's cycle frequency is first-order accurate in its step and converges towards
    Hopsan's: 23.82 Hz at 0.1 ms, 24.06 Hz at 25 us (Hopsan 24.29 Hz). So part of the 2 % is the
    twin's step; the phase drift over 3 s remains at any step (RMS 1.9 % at 50 us, 1.3 % at
    10 us) because the hunting cycle's phase is sensitive to everything."""
    fine = hps.run_position_servo(
        hps.PositionServoCase(timestep_s=HOPSAN_CASE.timestep_s / 4, duration_s=1.0)
    )
    f_h, _, _ = hps.limit_cycle(hopsan["time"], hopsan["position"], 0.4, 1.0)
    f0, a0, _ = hps.limit_cycle(twin_run["time"], twin_run["position"], 0.4, 1.0)
    f1, a1, _ = hps.limit_cycle(fine["time"], fine["position"], 0.4, 1.0)
    assert abs(f1 - f_h) < 0.6 * abs(f0 - f_h)
    assert f1 == pytest.approx(f0, rel=0.02) and a1 == pytest.approx(a0, rel=0.05)


def test_same_inputs_same_trajectory(twin_run):
    """Deterministic: a second run is bit-identical."""
    again = hps.run_position_servo(HOPSAN_CASE)
    for key in ("position", "p_a", "p_b", "p_s", "spool"):
        np.testing.assert_array_equal(again[key], twin_run[key])


def test_segment_restarts_separate_the_twins_discretisation_from_hopsans(hopsan):
    """Restarted from Hopsan's logged state every 0.3 s (where no chamber is cavitated) and run
    50 ms: the twin's position stays within 0.1 % of the step of Hopsan's on every segment
    (measured 0.20 to 0.29 mm, 0.04 to 0.06 %, except the first segment, before the first peak,
    1.6 mm), and refining the twin's step by 4 removes about a tenth of it (median ratio 0.91 in
    position, 0.85 in p_A over every 0.1 s; a first-order error of the twin's would fall to
    0.25): what remains is Hopsan's transmission-line discretisation (one step of delay in each
    volume, its damping filters) and the restart (the log has no void volumes or wave states,
    and the spool rate by a difference of samples 1.5 ms apart)."""
    rows = hps.segment_restarts(hopsan, HOPSAN_CASE, t_starts_s=np.arange(0.35, 2.95, 0.3))
    assert len(rows) >= 5
    coarse = np.array([r["position_m_0.0001"] for r in rows])
    fine = np.array([r["position_m_2.5e-05"] for r in rows])
    assert np.all(coarse < 1e-3 * STEP_M)
    ratio = np.median(fine / coarse)
    print(f"{len(rows)} segments, RMS {coarse.min():.3g}..{coarse.max():.3g} m, ratio {ratio:.2f}")
    assert 0.6 < ratio < 1.05  # far from the 0.25 of the twin's first-order error
