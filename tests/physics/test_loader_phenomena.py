"""[CL]'s control-loader phenomena measured (issue 18; twin/analysis/loader.py): the
discretised error dynamics against the twin (tick for tick, and the Fig. 17 stability map
against the twin's verdicts), the limit cycle the current limit holds, the model stick after
a push (damping sweep against the describing function; all four pulse scenarios; the
transient is not chaotic), mismatched passive feel, and the analytic checks of the stick.

The numbers quoted in the docstrings are those measured when the tests were written
(``python scripts/loader_phenomena.py`` prints them all).
"""

import math

import numpy as np
import pytest

from twin.analysis import loader as la
from twin.analysis import loader_study as ls
from twin.config import load_scenario
from twin.controllers.loader import MODEL_STICK_TRAVEL_RAD


@pytest.fixture(scope="module")
def loop():
    return la.loader_loop(load_scenario(ls.VERDICT_SCENARIO))


# -- the error dynamics ------------------------------------------------------------------------
def test_the_loop_map_is_the_twin_tick_for_tick(loop):
    """The analysis' loop (LVDT and rate filters, observer, inversion, MuJoCo's implicitfast
    step of the stick), driven by the model stick and the pilot's torque the twin logged,
    gives the twin's stick angle and current: the map the stability analysis linearises is
    the twin's loop, not an approximation of it. Frictionless (friction is not linear)."""
    over = {**la.FRICTIONLESS, "run.duration_s": 0.4, "run.log_rate_hz": 10000.0}
    r = ls.run_stick("stick-weak-short", over)
    lp = la.loader_loop(r.scenario)
    arm = r.scenario.stations[0].stick.grip_arm_m
    tdd = r.ch["theta_model_rate"]
    acc = np.diff(np.r_[0.0, tdd]) / lp.dt_s  # the model's semi-implicit Euler, undone
    u = np.column_stack([r.ch["theta_model"], tdd, acc, r.ch["pilot_force_meas"] * arm,
                         r.ch["pilot_force"] * arm])  # fmt: skip
    s = lp.simulate(np.zeros(len(la.STATE)), u)
    # round-off only: the same arithmetic in another order (1e-12 of the 23 mrad peak)
    assert np.max(np.abs(s[:-1, 0] - r.ch["theta"])) < 1e-12
    assert np.max(np.abs(s[1:, 5] - r.ch["current"])) < 1e-9


def test_fig17_stability_map_and_the_twins_verdicts(loop):
    """[CL] Fig. 17 from the discretised error dynamics: stable where the spectral radius of
    the loop's map is below 1. The twin, run on a coarse (Kp, Kd) grid across the boundary
    (the script runs 22 x 18), agrees with every verdict outside the band where an unstable
    mode grows too slowly to reach the current limit within the run. [CL]'s gains are deep
    inside."""
    smap = ls.stability_map(kp_1_s2=np.logspace(1, 8, 8), kd_1_s=np.logspace(-1, 5, 7),
                            verdict_kp=(1e3, 1e5, 1e6, 1e7),
                            verdict_kd=(1.0, 200.0, 2.8e3, 4e4))  # fmt: skip
    agree, judged, _ = smap.agreement()
    assert judged >= 14 and agree == judged, [
        v for v in smap.verdicts if v["stable"] != v["predicted_stable"]
    ]
    verdicts = {(v["kp_1_s2"], v["kd_1_s"]): v["stable"] for v in smap.verdicts}
    assert any(verdicts.values()) and not all(verdicts.values())  # the grid crosses it
    assert float(loop.spectral_radius(400.0, 12.0)) < 1.0


def test_gains_scaled_from_the_papers_cross_the_boundary_where_predicted(loop):
    """Scaled along [CL]'s error damping ratio (Kp = 400 k^2, Kd = 12 k) the error dynamics
    turns unstable at k = 36.3 (predicted); the twin is stable at 0.8 k and unstable at
    1.25 k (growth 40 1/s, beyond the band)."""
    k = la.critical_ray_gain(loop)
    assert 10.0 < k < 100.0
    lo = ls.twin_verdict(400.0 * (0.8 * k) ** 2, 12.0 * 0.8 * k)
    hi = ls.twin_verdict(400.0 * (1.25 * k) ** 2, 12.0 * 1.25 * k)
    assert float(la.growth_rate(loop, hi["kp_1_s2"], hi["kd_1_s"])) > ls.VERDICT_BAND_1_S
    assert lo["stable"] and not hi["stable"]


def test_large_gains_scenario_is_outside_the_region_and_the_limit_holds_a_cycle(loop):
    """stick-large-gains (Kp 1e6, Kd 600) is predicted unstable; the twin's error grows
    until the 12 A limit holds it in a limit cycle whose frequency and error amplitude the
    saturation's describing function predicts (measured 131.6 Hz, 0.72 mrad against 137.3
    Hz, 0.68 mrad). The describing function keeps the first harmonic of a current that is
    nearly a square wave, so 10 % on frequency and 20 % on amplitude."""
    g = load_scenario("stick-large-gains").stations[0].loader
    assert float(la.growth_rate(loop, g.kp_1_s2, g.kd_1_s)) > ls.VERDICT_BAND_1_S
    cyc = la.saturated_cycle(loop.with_gains(g.kp_1_s2, g.kd_1_s))
    tw = ls.saturated_cycle_twin(g.kp_1_s2, g.kd_1_s)
    assert tw["saturated"] > 0.5
    assert tw["frequency_hz"] == pytest.approx(cyc.frequency_hz, rel=0.10)
    assert tw["error_amplitude_rad"] == pytest.approx(cyc.error_amplitude_rad, rel=0.20)
    # stable gains have no such cycle
    assert la.saturated_cycle(loop) is None


# -- the model stick after a push --------------------------------------------------------------
#: the decay rate's tolerance: 5 % plus 0.003 1/s, a third of the aircraft loop's own 0.009
#: 1/s (its describing function at the trim leaves out the aircraft's drift over the run:
#: qbar moves by up to 3 % in 4 s)
DECAY_REL, DECAY_ABS_1_S = 0.05, 0.003


@pytest.mark.parametrize(
    ("kh", "cd", "force"),
    [(0.0, 0.0, 10.0), (0.0, 0.0, 30.0), (1.0e-4, 0.0, 10.0), (0.0, 0.1, 10.0)],
    ids=["undamped-10N", "undamped-30N", "elevator-damping", "stick-damping"],
)
def test_damping_sweep_against_the_describing_function(kh, cd, force):
    """The model stick after a 0.1 s push: decay rate (c + c_H)/(2 J_d) with c_H the
    aircraft loop's damping measured on JSBSim (1.0e-3 N m s/rad at 6.43 Hz), frequency from
    the cubic spring's describing function, amplitude from the push; the plant following it
    with the current limit's describing function (saturating above 0.13 rad). Measured:
    decay 0.0106 / 0.0099 / 0.562 / 0.869 1/s against 0.0088 / 0.0088 / 0.562 / 0.871."""
    r = ls.damping_case(kh, cd, force)
    assert r["decay_twin_1_s"] == pytest.approx(
        r["decay_pred_1_s"], rel=DECAY_REL, abs=DECAY_ABS_1_S)  # fmt: skip
    assert r["sustained_twin"] == r["sustained_pred"] == (kh == 0.0 and cd == 0.0)
    # the frequency to 0.2 % (the aircraft's qbar taken as the run's mean over the window)
    assert r["frequency_twin_hz"] == pytest.approx(r["frequency_pred_hz"], rel=2e-3)
    if r["sustained_twin"]:
        # the amplitude the push leaves an undamped oscillator: 2 % (the grip sensor's 200 Hz
        # filter, the cubic spring)
        assert r["amplitude_first_rad"] == pytest.approx(r["amplitude_pred_rad"], rel=0.02)
        # the plant under the current limit: 5 % (friction, not in the describing function)
        assert r["plant_late_rad"] == pytest.approx(r["plant_pred_rad"], rel=0.05)
        assert (r["saturated_late"] > 0.3) == r["saturated_pred"] == (force > 20.0)


def test_the_describing_function_finds_no_limit_cycle_within_the_stops():
    """The aircraft loop damps the undamped stick mode (c_H = +1.0e-3 N m s/rad at 6.42 Hz)
    up to 8.73 Hz, where its phase crosses zero; the hardening cubic would bring the stick
    there only at 4.6 rad, beyond the 0.35 rad stops: no amplitude within them balances the
    damping, so no limit cycle, only the slowly decaying oscillation the sweep measures."""
    sc = load_scenario("stick-low-damping")
    assert la.model_stick_prediction(sc, 0.1).aircraft_damping_n_m_s_rad > 0.0
    lc = la.limit_cycle_search(sc)
    assert lc["frequency_hz"] > lc["stick_frequency_hz"]
    assert lc["amplitude_rad"] > MODEL_STICK_TRAVEL_RAD


@pytest.fixture(scope="module")
def pulses():
    """The four pulse scenarios as shipped (nominal damping) and without elevator and stick
    damping (the supervisor off: the strong short push on the undamped stick trips it on
    stick rate)."""
    out = {}
    for name in ("stick-weak-short", "stick-strong-short", "stick-weak-long",
                 "stick-strong-long"):  # fmt: skip
        sc = load_scenario(name)
        nominal = ls.run_stick(name)
        undamped = ls.damping_case(0.0, 0.0, sc.stations[0].pilot.force_n, scenario=name,
                                   duration_s=sc.run.duration_s + 1.0)  # fmt: skip
        out[name] = (nominal, undamped)
    return out


@pytest.mark.parametrize("name", ["stick-weak-short", "stick-strong-short", "stick-weak-long",
                                  "stick-strong-long"])  # fmt: skip
def test_pulse_scenarios_decay_with_damping_and_sustain_without(pulses, name):
    """[CL]: short pushes end in limit cycles (Figs 4 to 8), long ones decay exponentially
    (Figs 9 to 11). The twin: with the nominal damping all four decay (the stick mode is
    overdamped, zeta 3.6; what is left late is the aircraft's slow motion, below 1 % of the
    undamped case's oscillation) and the plant follows; without damping all four sustain an
    oscillation at the stick mode's frequency (the run's qbar in the describing function):
    the push's length does not decide, the damping does. Measured late amplitudes, nominal /
    undamped: 6.6e-7 / 0.092, 4.0e-6 / 0.28, 8.5e-5 / 0.032, 5.5e-4 / 0.27 rad. (The long
    pushes' amplitude is not predicted: over 2 s the aircraft's response to the held elevator
    moves the stick's equilibrium and qbar.)"""
    nominal, undamped = pulses[name]
    t, td = nominal.t, nominal.ch["theta_model"]
    late = t > t[-1] - 0.5
    osc = 0.5 * np.ptp(td[late] - np.mean(td[late]))
    assert nominal.summary["status"] == "completed"
    assert osc < 0.01 * undamped["amplitude_late_rad"]
    # the plant follows (the weak short push's 4.2 %: the friction observer's lag where the
    # stick reverses; 0.5, 1.0 and 0.3 % for the others)
    m = nominal.summary["metrics"]
    assert m["tracking_error_rms_rad"] < 0.05 * m["stick_peak_rad"]
    assert undamped["sustained_twin"] and undamped["sustained_pred"]
    assert undamped["frequency_twin_hz"] == pytest.approx(undamped["frequency_pred_hz"],
                                                          rel=3e-3)  # fmt: skip
    # the plant follows under the current limit as the describing function says
    assert undamped["plant_late_rad"] == pytest.approx(undamped["plant_pred_rad"], rel=0.08)
    if "short" in name:
        # the amplitude the push leaves (the strong one via the model stick's stops)
        assert undamped["amplitude_first_rad"] == pytest.approx(
            undamped["amplitude_pred_rad"], rel=0.02)  # fmt: skip


def test_the_transient_before_the_sustained_oscillation_is_not_chaotic():
    """[CL] reports chaos before the limit cycle. The twin (stick-low-damping, 30 N for 0.1 s,
    no elevator or stick damping): a line spectrum (> 99.9 % of the variance at 6.43 Hz and
    its harmonics, model, plant and current), two runs whose pushes differ by 1e-9 do not
    separate exponentially (a chaotic oscillation would at a rate of the order of its own 2 pi
    f0 = 40 1/s; the estimate is below 1 % of it) and the Poincare section of the plant
    converges to one point (a period-1 cycle at the current limit)."""
    tr = ls.transient("stick-low-damping", {"run.duration_s": 3.0})
    assert min(tr["line_fraction"].values()) > 0.999
    rate = 2 * math.pi * tr["f0_hz"]
    for dv in (tr["div_plant"], tr["div_model"]):
        assert dv.exponent_1_s < 0.01 * rate
        assert dv.d_env.max() < 1e3 * dv.epsilon  # still of the order of the perturbation
    assert tr["section_spread_rad"] < 0.01 * tr["plant_amplitude_rad"]


# -- mismatched passive feel ------------------------------------------------------------------
@pytest.fixture(scope="module")
def mismatch():
    return {(x, c): ls.mismatch_case(x, c) for x in (1.0, 8.0) for c in ("observer", "none")}


@pytest.mark.parametrize("comp", ["observer", "none"])
def test_mismatched_feel_saturates_the_motor_and_the_stick_stops_following(mismatch, comp):
    """[CL]: the plant's passive feel unlike the aircraft stick's gives poor tracking and high
    current. The loader's stick with 8 times the aircraft's K1, K2, C under a 60 N push: the
    inversion knows its stick, but cancelling its springs needs more current than the 12 A
    (needed peak 29.9 A) and the stick falls behind: 83 / 86 mrad RMS against 1.0 / 26 mrad
    matched (observer / none; without the observer the uncompensated 0.6 N m friction alone
    costs 26 mrad at Kp 400). The twin's current and saturated time follow the current
    needed to track the model exactly, clipped at the limit (RMS within 10 %; saturated
    within 10 points)."""
    ok, bad = mismatch[(1.0, comp)], mismatch[(8.0, comp)]
    assert ok["saturated"] == 0.0 and bad["saturated"] > 0.3
    assert bad["error_rms_rad"] > 3.0 * ok["error_rms_rad"]
    assert bad["error_rms_rad"] > 0.05
    for r in (ok, bad):
        assert r["current_rms_a"] == pytest.approx(r["current_need_rms_a"], rel=0.10)
        assert abs(r["saturated"] - r["saturated_need"]) < 0.10
    if comp == "observer":
        assert ok["error_rms_rad"] < 2e-3


# -- analytic checks ---------------------------------------------------------------------------
def test_passive_damping_ratio_from_the_log_decrement():
    """Motor off, no friction, C = 0.4 N m s/rad: the log decrement's damping ratio against
    C / (2 sqrt(K1 J)) (0.151593 against 0.151620). MuJoCo's implicit damper shifts it by
    O(omega h) (the exact discrete value 0.1515934 is matched to 1e-5): 1e-3."""
    row = ls.check_log_decrement()
    assert row["twin"] == pytest.approx(row["analytic"], rel=1e-3)
    assert row["twin"] == pytest.approx(row["discrete"], rel=1e-5)


def test_friction_observer_step_response():
    """The compiled observer on a stick sliding at 0.2 rad/s when a 0.6 N m friction
    appears: exactly the first-order discrete law T_c (1 - (1 - L h)^n), and within
    T_c L h / (2 e) (1 + L h) of T_c (1 - e^(-L t)) (the Euler discretisation of the observer's
    low-pass; 1.67e-3 N m at L = 150 rad/s)."""
    sc = load_scenario("stick-weak-long")
    lo = sc.stations[0].loader.observer_bandwidth_rad_s
    h = sc.run.physics_dt_s
    t, y = la.observer_step(sc, 0.6, 5.0 / lo)
    n = np.arange(len(t))
    assert np.max(np.abs(y - 0.6 * (1.0 - (1.0 - lo * h) ** n))) < 1e-9
    bound = 0.6 * lo * h / (2 * math.e) * (1 + lo * h)
    assert np.max(np.abs(y - 0.6 * (1.0 - np.exp(-lo * t)))) < bound
    assert y[-1] == pytest.approx(0.6 * (1.0 - math.exp(-5.0)), rel=1e-2)


def test_tracking_error_of_a_small_sine_is_the_linear_prediction():
    """The undamped model stick rings after a 2 N push as a 19 mrad sine at 6.43 Hz; the
    frictionless plant's tracking error is 4.27 % of it at 51 degrees lead, the linear
    prediction's (error_response) to 0.15 %. 1 %: the model's oscillation is not an exact
    steady sine (it decays at 0.01 1/s, its mean follows the aircraft)."""
    r = ls.sine_tracking()
    assert abs(r["twin"] - r["predicted"]) < 0.01 * abs(r["predicted"])
    assert 0.01 < abs(r["predicted"]) < 0.1
