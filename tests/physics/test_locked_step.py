"""Locked DUT, force steps ([AL] 5.2, Figure 12a): response time, P-loop steady state,
convergence with the physics step, determinism."""

import numpy as np
import pytest

from twin.hydraulics.steady import locked_steady_state_error

AL_RESPONSE_S = 3.5e-3  # [AL] 5.2: "a similar response time of around 3.5 ms" on both sides
# The twin gives t63 = 3.0 to 3.3 ms (see the closing note of issue 2): its linear design has
# 60 deg phase margin and 125 Hz bandwidth; [AL] ran the nonlinear model at the same gain and
# found it "somewhat longer than anticipated". 25 % covers that without accepting a 2x error.
AL_RESPONSE_TOL = 0.25
SS_TOL_N = 5.0  # steady-state error vs. friction-free P-loop prediction: seal stiction (300 N
# breakaway) leaves a few N of force held by the seals; measured |diff| < 1.5 N
CONVERGENCE_TOL = 0.02  # max force difference / step size when the physics step is halved
T63_TOL = 0.02  # relative change of t63 when the physics step is halved
OVERSHOOT_TOL_PCT = 1.0  # change of overshoot [percentage points] when it is halved


@pytest.fixture(scope="module")
def locked(tmp_path_factory):
    from twin.config import load_scenario
    from twin.experiments import create_experiment

    sc = load_scenario("ema-locked-step")
    out = create_experiment(sc).run(tmp_path_factory.mktemp("locked"))
    return sc, out.results, out.summary


def test_response_time_near_al(locked):
    _, _, summ = locked
    for step in summ["metrics"]["steps"]:
        assert step["t63_s"] == pytest.approx(AL_RESPONSE_S, rel=AL_RESPONSE_TOL)
        assert step["overshoot_pct"] < 15.0


def test_steady_state_error_as_p_loop_predicts(locked):
    sc, _, summ = locked
    for step in summ["metrics"]["steps"]:
        pred = locked_steady_state_error(
            sc.hydraulics, sc.controller.proportional_gain_1_n, step["target_n"]
        )
        assert pred == pytest.approx(step["predicted_steady_state_error_n"])
        assert step["steady_state_error_n"] == pytest.approx(pred, abs=SS_TOL_N)
        # and the error is real (leakage demands a valve opening): > 10 N at >= 2 kN
        assert abs(pred) > 10.0


def test_halving_the_physics_step_changes_little(locked, tmp_path):
    """Halve the physics step twice (controller stays at 10 kHz): the response changes little
    and the change halves each time, i.e. the coupled scheme converges at first order (the
    hydraulic force is held over each MuJoCo step). Measured: t63 +0.8 %, overshoot +0.4 pt,
    max force change 123 N then 55 N for the 8 kN step."""
    from twin.config import load_scenario
    from twin.experiments import create_experiment

    _, res1, summ1 = locked
    runs = [(res1, summ1)]
    for i, dt in enumerate((5e-5, 2.5e-5)):
        out = create_experiment(load_scenario("ema-locked-step", {"run.physics_dt_s": dt})).run(
            tmp_path / f"dt{i}"
        )
        runs.append((out.results, out.summary))
    (r1, s1), (r2, s2), (r3, _) = runs
    for a, b in zip(s1["metrics"]["steps"], s2["metrics"]["steps"], strict=True):
        assert b["t63_s"] == pytest.approx(a["t63_s"], rel=T63_TOL)
        assert abs(b["overshoot_pct"] - a["overshoot_pct"]) < OVERSHOOT_TOL_PCT
        assert b["steady_state_error_n"] == pytest.approx(a["steady_state_error_n"], abs=0.5)
    d1 = np.max(np.abs(r1["ema.force_meas"] - r2["ema.force_meas"]))
    d2 = np.max(np.abs(r2["ema.force_meas"] - r3["ema.force_meas"]))
    largest_step_n = 8000.0
    assert d1 / largest_step_n < CONVERGENCE_TOL
    assert d2 / d1 < 0.6  # first order: the change halves with the step


def test_same_scenario_same_bits(locked, tmp_path):
    from twin.config import load_scenario
    from twin.experiments import create_experiment

    _, res1, _ = locked
    res2 = create_experiment(load_scenario("ema-locked-step")).run(tmp_path).results
    for key, arr in res1.channels.items():
        assert np.array_equal(arr, res2.channels[key]), key
