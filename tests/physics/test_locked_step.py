"""Locked DUT, force steps ([AL] 5.2, Figure 12a): response time, P-loop steady state,
convergence with the physics step, determinism."""

import numpy as np
import pytest

from twin.hydraulics.steady import locked_steady_state_error

AL_RESPONSE_S = 3.5e-3  # [AL] 5.2: "a similar response time of around 3.5 ms" on both sides
# The twin gives t63 = 3.1 to 3.3 ms (to the settled value; to the target the valve's null bias
# makes it look faster): its linear design has 60 deg phase margin and 120 Hz bandwidth; [AL]
# ran the nonlinear model at the same gain and found it "somewhat longer than anticipated".
# 25 % covers that without accepting a 2x error.
AL_RESPONSE_TOL = 0.25
LINEAR_T63_TOL = 0.05  # issue 17: nonlinear t63 within 5 % of the linear closed loop's
SS_TOL_N = 12.0  # steady-state error vs. friction-free P-loop prediction: seal stiction (300 N
# breakaway) leaves a few N of force held by the seals (ideal valve: measured |diff| < 1.5 N);
# the valve's hysteresis moves it by up to half its width over the gain, on the side of the
# last approach, and the stiction then holds up to 9.2 N more (measured, falling step)
CONVERGENCE_TOL = 0.02  # max force difference / step size when the physics step is halved
T63_TOL = 0.02  # relative change of t63 when the physics step is halved
OVERSHOOT_TOL_PCT = 1.0  # change of overshoot [percentage points] when it is halved


def _run_locked(name, tmp):
    from twin.config import load_scenario
    from twin.experiments import create_experiment

    sc = load_scenario(name)
    out = create_experiment(sc).run(tmp)
    return sc, out.results, out.summary


@pytest.fixture(scope="module")
def locked(tmp_path_factory):
    return _run_locked("ema-locked-step", tmp_path_factory.mktemp("locked"))


@pytest.fixture(scope="module")
def locked_sha(tmp_path_factory):
    return _run_locked("sha-locked-step", tmp_path_factory.mktemp("locked-sha"))


@pytest.mark.parametrize("side", ["locked", "locked_sha"])
def test_response_time_near_al(side, request):
    """[AL] 3.5 ms on both sides; measured (to the settled value) EMA 3.22 / 3.31 / 3.11 ms
    (overshoot 5 to 8 %), SHA 2.95 / 3.00 / 2.97 ms (overshoot 8 to 11 %)."""
    _, _, summ = request.getfixturevalue(side)
    for step in summ["metrics"]["steps"]:
        print(side, step["t63_settled_s"], step["overshoot_settled_pct"])
        assert step["t63_settled_s"] == pytest.approx(AL_RESPONSE_S, rel=AL_RESPONSE_TOL)
        assert step["overshoot_settled_pct"] < 15.0


_SHA_FASTER = (
    "SHA side: the nonlinear t63 is 7.8 to 9.1 % below the linear closed loop's (2.95 to 3.00 ms "
    "against 3.25 ms) and its overshoot 8 to 11 % against 7.5 %, although the open-loop plant "
    "agrees to 0.2 dB and 0.6 deg at 10 to 100 Hz (stepped sine); not explained yet"
)


@pytest.mark.parametrize(
    "side", ["locked", pytest.param("locked_sha", marks=pytest.mark.xfail(strict=True,
                                                                         reason=_SHA_FASTER))]
)  # fmt: skip
def test_nonlinear_t63_is_the_linear_closed_loops(side, request):
    """The nonlinear twin's t63 (to its settled value) against the linear closed loop of the same
    station (twin.analysis.linear.closed_loop_step, at zero load): within 5 % on every step
    (EMA: 3.23 ms linear, the steps -0.4, +2.4, -3.8 %).
    [AL] found its nonlinear response "somewhat longer than anticipated from the linear
    analysis"; the twin's is not, because its linear model is linearised from the very valve
    and circuit it simulates (and the stepped sine of test_linear_vs_nonlinear agrees to 0.1 dB)."""
    from twin.analysis.linear import closed_loop_step
    from twin.experiments.metrics import step_metrics

    sc, _, summ = request.getfixturevalue(side)
    t, y = closed_loop_step(sc)
    lin = step_metrics(t, np.concatenate([[0.0], y[:-1]]), 0.0, 0.04, 1.0)
    for step in summ["metrics"]["steps"]:
        print(side, lin["t63_settled_s"], step["t63_settled_s"])
        assert step["t63_settled_s"] == pytest.approx(lin["t63_settled_s"], rel=LINEAR_T63_TOL)


def test_steady_state_error_as_p_loop_predicts(locked):
    sc, _, summ = locked
    band = 0.5 * sc.hydraulics.valve.hysteresis / sc.controller.proportional_gain_1_n
    for step in summ["metrics"]["steps"]:
        pred = locked_steady_state_error(
            sc.hydraulics, sc.controller.proportional_gain_1_n, step["target_n"]
        )
        assert pred == pytest.approx(step["predicted_steady_state_error_n"])
        assert abs(step["steady_state_error_n"] - pred) < band + SS_TOL_N
        # and the error is real (leakage and null bias demand a valve opening)
        assert abs(pred) > 10.0


def test_halving_the_physics_step_changes_little(tmp_path):
    """Halve the physics step twice (controller stays at 10 kHz): the response changes little
    and the change halves each time, i.e. the coupled scheme converges at first order (the
    hydraulic force is held over each MuJoCo step). Measured: t63 +0.8 %, overshoot +0.4 pt,
    max force change 123 N then 55 N for the 8 kN step. The valve's hysteresis is off here: the
    play operator's state, hence where in its band the force settles, depends on the path, so a
    change of the step moves the settled force by a few N however fine the step."""
    from twin.config import load_scenario
    from twin.experiments import create_experiment

    runs = []
    for i, dt in enumerate((1e-4, 5e-5, 2.5e-5)):
        over = {"run.physics_dt_s": dt, "hydraulics.valve.hysteresis": 0.0}
        out = create_experiment(load_scenario("ema-locked-step", over)).run(tmp_path / f"dt{i}")
        runs.append((out.results, out.summary))
    (r1, s1), (r2, s2), (r3, _) = runs
    for a, b in zip(s1["metrics"]["steps"], s2["metrics"]["steps"], strict=True):
        assert b["t63_settled_s"] == pytest.approx(a["t63_settled_s"], rel=T63_TOL)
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
