"""Calibration of the feed-forward's DUT models ([AL] 6.1, issue 3): recovers known parameters
from noisy data, from a start at least 30 % off, with Complex-RF and with a scipy optimiser.

Records: the twin's ``*-calibration-steps`` scenarios (steps of both signs and several
amplitudes, DUT under a position-proportional load), position noise 5 um (seeded).
"""

import numpy as np
import pytest

import twin
from twin.actuators.ema import EMAParams
from twin.analysis.calibration import CalibrationData
from twin.analysis.dut_calibration import calibrate_dut, data_from_results, model_params
from twin.controllers.feedforward import simulate_dut_model
from twin.mjcf import load_model

NOISE_M = 5e-6
# starts >= 30 % off the twin's own values (EMAParams, SHA controller and valve) ...
START = {
    "ema": {
        "rotor_inertia_kg_m2": 2.8e-3,
        "viscous_friction_n_m_s": 1.3e-3,
        "torque_constant_n_m_a": 0.65,
    },
    "sha": {
        "position_gain_1_m": 120.0,
        "natural_frequency_rad_s": 260.0,
        "damping_ratio": 1.2,
        "valve_max": 0.65,
        "valve_min": -1.3,
    },
}
# ... and >= 30 % off the known parameters of the recovery test
START_KNOWN = {
    "ema": {"rotor_inertia_kg_m2": 1.9e-3, "viscous_friction_n_m_s": 1.3e-3,
            "torque_constant_n_m_a": 0.75},
    "sha": {"position_gain_1_m": 105.0, "natural_frequency_rad_s": 220.0, "damping_ratio": 1.0,
            "valve_max": 0.5, "valve_min": -1.25},
}  # fmt: skip


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    out = {}
    for side in ("ema", "sha"):
        run = twin.run(f"{side}-calibration-steps", out_dir=tmp_path_factory.mktemp(side))
        assert run.summary["status"] == "completed"
        out[side] = data_from_results(run.out_dir)
    return out


def _noisy(d, x, seed):
    rng = np.random.default_rng(seed)
    return CalibrationData.from_arrays(
        time_s=d.time_s, position_command_m=d.position_command_m,
        position_m=x + rng.normal(0.0, NOISE_M, x.size), force_n=d.force_n,
    )  # fmt: skip


TRUE_EMA = {"rotor_inertia_kg_m2": 3.0e-3, "viscous_friction_n_m_s": 4.0e-3,
            "torque_constant_n_m_a": 1.2}  # fmt: skip
TRUE_SHA = {"position_gain_1_m": 160.0, "natural_frequency_rad_s": 150.0, "damping_ratio": 0.7,
            "valve_max": 0.8, "valve_min": -0.9}  # fmt: skip
# tolerances: J and K_t are set by the current-limited accelerations and the load term (well
# conditioned); B changes the response by ~1 % at top speed (loosely conditioned)
TOL_EMA = {
    "rotor_inertia_kg_m2": 0.03,
    "viscous_friction_n_m_s": 0.25,
    "torque_constant_n_m_a": 0.03,
}
TOL_SHA = {"position_gain_1_m": 0.05, "natural_frequency_rad_s": 0.10, "damping_ratio": 0.10,
           "valve_max": 0.03, "valve_min": 0.03}  # fmt: skip


@pytest.mark.parametrize(
    ("side", "method"),
    [("ema", "differential-evolution"), ("sha", "complex-rf"), ("sha", "differential-evolution")],
)  # fmt: skip
def test_recovers_known_model_parameters(records, side, method):
    """(On the 5-parameter SHA model a local Nelder-Mead from this start stalls with the damping
    on its bound, RMS 280 um: the global methods are the ones to use there. On the EMA record a
    single Complex-RF run stalls on a worse point for 4 of 6 seeds, RMS 2e-5 to 1.5e-4 m, while
    differential evolution found the parameters from 4 of 4, and a local Nelder-Mead stops in the
    valley where J, K_t and B scale together (J +3.4 %, K_t +3.6 %, B -39 %, measured): see
    twin.analysis.dut_calibration.calibrate_from_scenario.)"""
    true, tol = (TRUE_EMA, TOL_EMA) if side == "ema" else (TRUE_SHA, TOL_SHA)
    d = records[side]
    for key, v in START_KNOWN[side].items():
        assert abs(v / true[key] - 1) >= 0.3
    x, _ = simulate_dut_model(side, model_params(side, true), d.time_s, d.position_command_m,
                              d.force_n)  # fmt: skip
    # Complex-RF: three starts (one run recovered the SHA from 1 of 4 seeds, three from 4 of 4)
    starts = 3 if method == "complex-rf" else 1
    res = calibrate_dut(side, _noisy(d, x, 7), start=START_KNOWN[side], method=method,
                        max_evals=3000, rng=np.random.default_rng(3),
                        n_starts=starts)  # fmt: skip
    if side == "sha" and method == "complex-rf":
        # the record fixes w and delta along a valley (measured: Complex-RF stops at w +15 %,
        # delta +16 % with the RMS error 1.4 times the noise; differential evolution at the true
        # values): the well-conditioned parameters are held to their tolerances, w and delta
        # to 20 %
        tol = {**tol, "natural_frequency_rad_s": 0.2, "damping_ratio": 0.2}
    for key, v in true.items():
        assert res.params[key] == pytest.approx(v, rel=tol[key]), (key, res.params)
    assert res.rms_error_m < 1.5 * NOISE_M  # down to the noise


def test_ema_fit_to_the_twin_is_the_twins_ema(records):
    """Fitted to the twin's own MuJoCo EMA: K_t is the motor's and J the rotor's plus what the
    screw reflects of the rods and the surface (the load cell sees none of that inertia). The
    [AL] model has no position-sensor lag; the twin's EMA closes its loop through a 500 Hz
    position sensor, which the fit absorbs as extra inertia: measured +5.5 % on J (+2.8 % with
    an ideal sensor), hence 8 %."""
    p = EMAParams()
    m = load_model("ema_station")
    names = ["dut_rod", "load_rod", "load_load_cell"]
    import mujoco

    masses = sum(m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)] for n in names)
    surf = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "surface")
    hinge_inertia = m.body_inertia[surf][1] + m.body_mass[surf] * 0.0  # mass-balanced surface
    reflected_kg = masses + hinge_inertia / 0.16**2
    c = p.screw_lead_m / (2 * np.pi)
    j_eff = p.rotor_inertia_kg_m2 + reflected_kg * c**2
    d = records["ema"]
    res = calibrate_dut("ema", _noisy(d, d.position_m, 11), start=START["ema"], max_evals=1500)
    assert res.params["torque_constant_n_m_a"] == pytest.approx(p.torque_constant_n_m_a, rel=0.03)
    assert res.params["rotor_inertia_kg_m2"] == pytest.approx(j_eff, rel=0.08)
    assert res.rms_error_m < 5e-5


def test_sha_fit_to_the_twin_finds_its_loop_gain_and_valve_limits(records):
    """The SHA's own valve (the shipped servo valve's null bias b and flow gain asymmetry s):
    the model's valve limits see them, their ratio is (1 + b) / ((1 - b)(1 - s)) to the
    calibration's accuracy (measured 1.080 against 1.063)."""
    from twin.actuators.sha import SHAServoValveParams

    v = SHAServoValveParams()
    d = records["sha"]
    res = calibrate_dut("sha", _noisy(d, d.position_m, 13), start=START["sha"],
                        method="differential-evolution", max_evals=3000)  # fmt: skip
    assert res.params["position_gain_1_m"] == pytest.approx(185.0, rel=0.05)
    ratio = res.params["valve_max"] / -res.params["valve_min"]
    expected = (1 + v.null_bias) / ((1 - v.null_bias) * (1 - v.flow_gain_asymmetry))
    assert ratio == pytest.approx(expected, rel=0.03)
    assert res.rms_error_m < 5e-5


def test_shipped_models_are_what_twin_calibrate_fits(tmp_path):
    """The station parts' DUT models (twin/config/parts.py) are the calibration of the shipped
    records, not the plant: calibrating again from the uncalibrated start reproduces them
    (the records depend a little on the model through the feed-forward's load tracking, so the
    shipped values are a fixed point of record -> fit: measured within 1 % for J, K_t, K_p and
    the valve limits; B alternates between 8.2e-3 and 8.9e-3 N m s/rad from one iteration to
    the next, and the SHA's w and delta move by up to 4 %: flat directions of the cost, RMS
    within 0.1 % along them), and they differ from the plant's parameters."""
    tol = {"viscous_friction_n_m_s": 0.1, "natural_frequency_rad_s": 0.06,
           "damping_ratio": 0.06}  # fmt: skip
    from twin.analysis.dut_calibration import calibrate_from_scenario
    from twin.config.parts import CALIBRATED_EMA_MODEL, CALIBRATED_SHA_MODEL

    for model, shipped in (("ema", CALIBRATED_EMA_MODEL), ("sha", CALIBRATED_SHA_MODEL)):
        res, toml = calibrate_from_scenario(model, tmp_path / model)
        assert f"[feedforward.{model}_model]" in toml and "calibrated:" in toml
        for key, v in shipped.items():
            assert res.params[key] == pytest.approx(v, rel=tol.get(key, 0.01)), (model, key)
    p = EMAParams()
    assert CALIBRATED_EMA_MODEL["viscous_friction_n_m_s"] != p.viscous_friction_n_m_s
    assert CALIBRATED_EMA_MODEL["rotor_inertia_kg_m2"] != p.rotor_inertia_kg_m2
