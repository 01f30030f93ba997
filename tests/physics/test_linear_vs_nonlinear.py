"""The linear station model against the nonlinear twin ([AL] Figure 3 loop; issue 4).

Stepped-sine identification of the nonlinear twin (twin.analysis.sweep) at the zero-load,
zero-speed point. Measured (friction off): within 0.07 dB and 1.6 deg up to 200 Hz; with the
seal friction on, the first-harmonic response drifts from the linear model above the loop's
bandwidth, where the closed-loop force amplitude falls and stiction matters relatively more
(0.6 dB / 2.8 deg at 100 Hz, 2.2 dB / 13.5 deg at 200 Hz).
"""

import numpy as np
import pytest

from twin.analysis.linear import disturbance_response, plant_response, station_mechanics
from twin.analysis.sweep import stepped_sine
from twin.config import load_scenario

# The linear model has no valve hysteresis: the shipped valve's 0.1 % play takes 2.6 dB and
# 20 deg off the first harmonic at 5 Hz (1.2 dB / 12 deg at 10 Hz) at the sweep's small
# amplitude (measured), so it is off here; the comparison is of the linearised plant with the
# nonlinear one it is linearised from.
LINEAR_VALVE = {"hydraulics.valve.hysteresis": 0.0}
NO_FRICTION = {
    **LINEAR_VALVE,
    "hydraulics.cylinder.seal_coulomb_force_n": 0.0,
    "hydraulics.cylinder.seal_static_force_n": 0.0,
}
DB_TOL, DEG_TOL = 1.0, 5.0  # issue 4


def _errors(meas, lin):
    return 20 * np.log10(np.abs(meas) / np.abs(lin)), np.degrees(np.angle(meas / lin))


@pytest.mark.parametrize(
    ("overrides", "f_max_hz"),
    [(NO_FRICTION, 200.0), (LINEAR_VALVE, 100.0)],
    ids=["frictionless", "seals"],
)
def test_command_path_agrees_up_to_200_hz(overrides, f_max_hz):
    f = np.array([5.0, 10.0, 20.0, 50.0, 100.0, 150.0, 200.0])
    f = f[f <= f_max_hz]
    sc = load_scenario("ema-locked-step", overrides)
    meas = stepped_sine("ema-locked-step", f, overrides=overrides).response
    lin = plant_response(sc.hydraulics, f, mech=station_mechanics(sc))
    db, deg = _errors(meas, lin)
    assert np.all(np.abs(db) < DB_TOL), db
    assert np.all(np.abs(deg) < DEG_TOL), deg


def test_al_model_misses_the_mechanical_compliance():
    """[AL]'s model (rigid piston) is 4.7 dB above the twin over the band: the load cell and
    structure are part of the force path's capacitance."""
    f = np.array([20.0, 50.0])
    sc = load_scenario("ema-locked-step", NO_FRICTION)
    meas = stepped_sine("ema-locked-step", f, overrides=NO_FRICTION).response
    db, _ = _errors(meas, plant_response(sc.hydraulics, f, model="al"))
    assert np.all((db < -4.0) & (db > -5.5)), db


def test_disturbance_path_with_the_dut_moving():
    over = {**NO_FRICTION, "reference.type": "steps", "reference.times_s": [0.0],
            "reference.force_n": [0.0]}  # fmt: skip
    f = np.array([2.0, 5.0, 10.0, 20.0, 50.0])
    sc = load_scenario("ema-dut-step", over)
    meas = stepped_sine("ema-dut-step", f, path="disturbance", overrides=over,
                        amplitude=0.5e-3).response  # fmt: skip
    lin = disturbance_response(sc.hydraulics, f, sc.controller.proportional_gain_1_n,
                               mech=station_mechanics(sc))  # fmt: skip
    db, deg = _errors(meas, lin)
    assert np.all(np.abs(db) < DB_TOL), db
    assert np.all(np.abs(deg) < DEG_TOL), deg
    # the P loop cannot reject the flow disturbance: |F/v| ~ A^2/K_c / (1 + L) ~ 1e5 N s/m
    assert np.all(np.abs(meas) > 5e4)
