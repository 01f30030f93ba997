"""Pilot control loader ([CL], issue 7): passive stick against K1, K2 and the inertia;
model following by dynamic inversion; friction estimates; noise and gain robustness; the
phenomena measured against predictions are in test_loader_phenomena.py (issue 18)."""

import mujoco
import numpy as np
import pytest
import scipy.optimize

import twin
from twin.mjcf import load_model

FRICTIONLESS = {"friction.coulomb_n_m": 0.0, "friction.static_n_m": 0.0,
                "friction.viscous_n_m_s_rad": 0.0}  # fmt: skip
OPEN = {"loader.mode": "open_loop", "loader.friction_compensation": "none",
        "pilot.open_loop_current_a": 0.0}  # fmt: skip


def _j_plant():
    from twin.controllers.loader import StickParams

    m = load_model("stick")
    dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "stick_pitch")]
    s = StickParams()
    return float(m.dof_M0[dof] + s.motor_inertia_kg_m2 * s.gear_ratio**2)


def test_passive_stick_static_deflection(tmp_path):
    """A steady 20 N at the 0.5 m grip, motor off, no friction: K1 theta + K2 theta^3 = 10 N m."""
    over = {**FRICTIONLESS, **OPEN, "pilot.force_n": 20.0, "pilot.start_s": 0.0,
            "pilot.duration_s": 10.0, "run.duration_s": 3.0}  # fmt: skip
    res = twin.run("stick-weak-long", over, tmp_path).results
    theta = res["stick.theta"][-1]
    expected = scipy.optimize.brentq(lambda t: 30 * t + 5 * t**3 - 10.0, 0, 1)
    assert theta == pytest.approx(expected, rel=1e-3)


def test_passive_stick_natural_frequency(tmp_path):
    """A short push, motor off, no friction and no damper: rings at sqrt(K1 / J) (small
    amplitude, K2 theta^2 << K1)."""
    over = {**FRICTIONLESS, **OPEN, "stick.damping_n_m_s_rad": 0.0, "pilot.force_n": 2.0,
            "pilot.start_s": 0.0, "pilot.duration_s": 0.01, "run.duration_s": 3.0}  # fmt: skip
    res = twin.run("stick-weak-long", over, tmp_path).results
    th = res["stick.theta"]
    t = res.time
    sel = t > 0.05
    zc = np.flatnonzero(np.diff(np.sign(th[sel])) > 0)
    f = (len(zc) - 1) / (t[sel][zc[-1]] - t[sel][zc[0]])
    assert f == pytest.approx(np.sqrt(30.0 / _j_plant()) / (2 * np.pi), rel=0.01)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("stick")
    names = [
        "stick-weak-long",
        "stick-weak-short",
        "stick-strong-long",
        "stick-noise-low",
        "stick-noise-mid",
        "stick-noise-high",
        "stick-large-gains",
        "stick-mismatched-feel",
    ]
    return {n: twin.run(n, out_dir=d / n) for n in names}


def test_plant_follows_the_model(runs):
    m = runs["stick-weak-long"].summary["metrics"]
    assert m["tracking_error_rms_rad"] < 0.02 * m["stick_peak_rad"]


def test_long_acting_force_gives_an_exponentially_stable_response(runs):
    res = runs["stick-weak-long"].results
    t, th = res.time, res["stick.theta"]
    after = t > 2.4  # the push ends at 2.2 s
    env = [np.max(np.abs(th[(t > a) & (t < a + 0.4)])) for a in (2.4, 2.8, 3.2)]
    assert env[2] < env[1] < env[0]
    assert np.max(np.abs(th[after][-200:])) < 0.05 * np.max(np.abs(th))


def test_observer_finds_the_coulomb_friction(runs):
    """[CL] Figs 14, 15: the observer gets Coulomb friction right (measured 0.613 N m against
    0.6 N m while sliding)."""
    m = runs["stick-weak-long"].summary["metrics"]
    assert m["friction_estimate_mean_abs_moving_n_m"] == pytest.approx(m["true_coulomb_n_m"],
                                                                       rel=0.10)  # fmt: skip


def test_friction_table_from_open_loop_identification(tmp_path):
    from twin.config import load_scenario
    from twin.experiments.stick import identify_friction_table

    table = identify_friction_table(load_scenario("stick-weak-long"))
    fast = np.abs(table[0]) > 0.2
    # sliding well above the Stribeck speed: the Coulomb level (0.6 N m) plus viscous
    assert np.median(np.abs(table[1][fast])) == pytest.approx(0.6, rel=0.25)


def test_noise_shows_in_the_current_not_in_the_tracking(runs):
    cur = [runs[f"stick-noise-{n}"].summary["metrics"]["current_rms_a"]
           for n in ("low", "mid", "high")]  # fmt: skip
    err = [runs[f"stick-noise-{n}"].summary["metrics"]["tracking_error_rms_rad"]
           for n in ("low", "mid", "high")]  # fmt: skip
    assert cur[0] < cur[1] < cur[2]
    assert max(err) < 2e-3


def test_too_large_gains_drive_the_amplifier_into_a_limit_cycle(runs):
    """[CL] Fig 17: with Kp 1e6, Kd 600 (outside the stable region the discretised error
    dynamics predicts; tests/physics/test_loader_phenomena.py) the error grows until the
    current limit bounds it to a chatter at the amplifier's limit (measured 9.5 A RMS)."""
    m = runs["stick-large-gains"].summary["metrics"]
    assert m["current_rms_a"] > 0.7 * 12.0


def test_mismatched_passive_feel_tracks_poorly_with_high_current(runs, tmp_path):
    """[CL]: the loader's stick with 8 times the aircraft stick's K1, K2 and C (the inversion
    knowing it): under the 60 N push the motor would need up to 30 A to cancel the stiffer
    springs; at its 12 A limit the stick falls behind. Measured 83 mrad RMS and 9.1 A RMS
    (55 % of the time at the limit) against 1.0 mrad and 6.5 A matched."""
    matched = twin.run("stick-mismatched-feel", {"stick.k1_n_m_rad": 30.0,
                                                 "stick.k2_n_m_rad3": 5.0,
                                                 "stick.damping_n_m_s_rad": 4.0},
                       tmp_path).summary["metrics"]  # fmt: skip
    bad = runs["stick-mismatched-feel"].summary["metrics"]
    assert bad["tracking_error_rms_rad"] > 20.0 * matched["tracking_error_rms_rad"]
    assert bad["current_rms_a"] > 1.2 * matched["current_rms_a"]
    assert bad["current_peak_a"] == pytest.approx(12.0) and matched["current_peak_a"] < 12.0


def _friction_errors(res, fric):
    w = res["stick.theta_rate"]
    est = res["stick.friction_estimate"]
    tc, ts, ws = fric.coulomb_n_m, fric.static_n_m, fric.stribeck_velocity_rad_s
    true = (tc * np.sign(w) + (ts - tc) * np.exp(-((w / ws) ** 2))
            * np.tanh(w / fric.smoothing_velocity_rad_s) + fric.viscous_n_m_s_rad * w)  # fmt: skip
    out = {}
    for name, lo, hi in (("stribeck", 0.002, ws), ("sliding", 4 * ws, 10.0)):
        sel = (np.abs(w) > lo) & (np.abs(w) < hi)
        out[name] = np.mean(np.abs(est[sel])) / np.mean(np.abs(true[sel])) - 1.0
    return out


@pytest.mark.parametrize("comp", ["observer", "table"])
def test_friction_estimates_coulomb_right_stiction_less_so(tmp_path, comp):
    """[CL] Figs 14, 15: both estimates get the sliding (Coulomb) friction right; at low speed,
    where static and Stribeck friction act, both under-estimate it, the table (a smooth
    interpolation through zero speed) much more. Measured: observer -6.5 % sliding, -26 % at
    low speed; table +0.4 % and -88 %."""
    from twin.config import load_scenario

    sc = load_scenario("stick-weak-long")
    res = twin.run("stick-weak-long", {"loader.friction_compensation": comp,
                                       "pilot.force_n": 15.0}, tmp_path).results  # fmt: skip
    err = _friction_errors(res, sc.friction)
    assert abs(err["sliding"]) < 0.10
    assert err["stribeck"] < -0.15


def test_low_elevator_damping_short_push_ends_in_a_limit_cycle(tmp_path):
    """[CL] Figs 4 to 8: with no damping in the model's elevator and stick, a short push leaves
    the model oscillating (decaying only through the aircraft loop, about 1 % per second) and
    the current-limited plant in a periodic cycle at its limit. The transient before it is
    not chaotic (tests/physics/test_loader_phenomena.py: line spectrum, no divergence of
    nearby runs, a one-point Poincare section)."""
    res = twin.run("stick-low-damping", out_dir=tmp_path).results
    t, th = res.time, res["stick.theta"]
    early = 0.5 * np.ptp(th[(t > 1.0) & (t < 2.0)])
    late = 0.5 * np.ptp(th[(t > 5.0) & (t < 6.0)])
    assert late > 0.05 and late > 0.8 * early
    assert np.max(np.abs(res["stick.current"][t > 5.0])) == pytest.approx(12.0)


def test_open_loop_hysteresis_is_the_gearbox_friction(tmp_path):
    """[CL] Fig 19: open loop (sine current, no pilot) the torque the motor spends beyond the
    passive feel, against the stick angle, is a hysteresis loop whose area is the friction's
    work per cycle, 4 T_c A (Coulomb) + pi b omega A^2 (viscous) for an amplitude A (the
    Stribeck excess adds a little at the reversals)."""
    from twin.config import load_scenario

    sc = load_scenario("stick-weak-long")
    over = {**OPEN, "pilot.force_n": 0.0, "pilot.open_loop_current_a": 3.0,
            "pilot.open_loop_frequency_hz": 0.5, "run.duration_s": 4.0}  # fmt: skip
    res = twin.run("stick-weak-long", over, tmp_path).results
    t = res.time
    sel = (t >= 2.0) & (t < 4.0)  # one full period after the start-up
    th = res["stick.theta"][sel]
    s = sc.stick
    w = res["stick.theta_rate"][sel]
    # beyond the feel's spring and damper (the inertia does no net work over a cycle)
    net = (res["stick.servo_torque"][sel] - s.k1_n_m_rad * th - s.k2_n_m_rad3 * th**3
           - s.damping_n_m_s_rad * w)  # fmt: skip
    area = abs(np.sum(0.5 * (net[1:] + net[:-1]) * np.diff(th)))
    amp = 0.5 * np.ptp(th)
    omega = 2 * np.pi * 0.5
    f = sc.friction
    expected = 4 * f.coulomb_n_m * amp + np.pi * f.viscous_n_m_s_rad * omega * amp**2
    assert area == pytest.approx(expected, rel=0.25)


def test_the_stick_flies_the_aircraft(runs):
    """The model stick moves the c172p's elevator in JSBSim: a 2 s push forward pitches the
    aircraft down."""
    res = runs["stick-weak-long"].results
    pitch = res["stick.theta_aircraft"]
    assert res["stick.elevator"].max() > 0.01
    assert pitch[-1] < pitch[0] - 0.01
