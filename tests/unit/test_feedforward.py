"""Feed-forward link: the inverse flow polynomial and the feed-forward command (SPEC 2.5)."""

import numpy as np
import pytest

from twin.controllers.feedforward import (
    FeedForwardParams,
    ff_command,
    fit_inverse_flow,
    pack_feedforward,
)
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.params import ServoValveParams
from twin.hydraulics.steady import valve_port_flows

IDEAL = CircuitParams(valve=ServoValveParams.ideal())


def test_inverse_flow_fit_of_the_critically_lapped_valve_is_exact():
    fit = fit_inverse_flow(IDEAL)
    # the twin's default valve is linear in the spool at a fixed drop: the cubic is exact
    assert fit.max_error < 1e-12
    # and its slope is 1 / (rated flow / sqrt(70 bar))
    assert fit.coefficients[1] == pytest.approx(np.sqrt(70e5) / (38 / 60000), rel=1e-3)


@pytest.mark.parametrize(("lap", "max_err"), [(-0.02, 0.025), (0.01, 0.012)])
def test_inverse_flow_fit_quality_with_a_null_lap(lap, max_err):
    """With overlap or underlap the flow curve kinks at null; the 3rd-degree inverse fits it to
    within a couple of per cent of the command (measured: see the issue 3 note)."""
    leak = 3.0 / 60000 if lap > 0 else 1.0 / 60000
    p = CircuitParams(valve=ServoValveParams.ideal(underlap=lap, null_leakage_flow_m3_s=leak))
    fit = fit_inverse_flow(p)
    print(f"lap {lap}: max error {fit.max_error:.4f}, rms {fit.rms_error:.4f}")
    assert fit.max_error < max_err


@pytest.mark.parametrize("v_load", [-0.15, -0.02, 0.03, 0.2])
@pytest.mark.parametrize("p_load_pa", [-80e5, 0.0, 60e5])
def test_ff_command_delivers_the_required_flow(v_load, p_load_pa):
    """u_ff at the estimated speed opens the valve so that it passes A_p v at the load pressure,
    to within the valve's null leakage (which the bench curve cannot show: at a load pressure
    the leakage lands no longer cancel). The ideal valve: the fit is exact."""
    p = IDEAL
    fit = fit_inverse_flow(p)
    area = p.cylinder.piston_area_a_m2
    ps, pt = p.supply.supply_pressure_pa, p.supply.return_pressure_pa
    f = pack_feedforward(FeedForwardParams(enabled=True), fit, "none", None, area, 1.0,
                         ps - pt, 1e-4)  # fmt: skip
    u = ff_command(f, v_load, p_load_pa)
    mid = 0.5 * (ps + pt)
    qa, qb = valve_port_flows(p, u, mid + p_load_pa / 2, mid - p_load_pa / 2)
    leak = p.valve.null_leakage_flow_m3_s * np.sqrt(ps / p.valve.null_leakage_pressure_pa)
    assert 0.5 * (qa - qb) == pytest.approx(area * v_load, rel=0.01, abs=leak)


def test_bench_fit_of_the_shipped_valve_sees_its_null_bias():
    """The shipped valve (null bias, underlap, asymmetry, hysteresis): the fitted inverse's
    zero-flow command is the valve's hydraulic null, -null_bias, to within the hysteresis and
    the cubic's error near the kinked null; the fit error stays about 1 % of the command
    (measured max 1.08 %, RMS 0.30 %)."""
    p = CircuitParams()
    v = p.valve
    fit = fit_inverse_flow(p)
    assert fit.coefficients[0] == pytest.approx(-v.null_bias, abs=v.hysteresis + fit.max_error)
    assert fit.max_error < 0.005  # measured 0.0024
    assert fit.rms_error < 0.002  # measured 0.0009
    # not the ideal valve's fit
    assert abs(fit.coefficients[0] - fit_inverse_flow(IDEAL).coefficients[0]) > 0.5 * v.null_bias


@pytest.mark.parametrize("v_load", [-0.15, -0.02, 0.03, 0.2])
@pytest.mark.parametrize("p_load_pa", [-80e5, 0.0, 60e5])
def test_ff_command_of_the_shipped_valve_within_its_fit_error(v_load, p_load_pa):
    """On the shipped valve the feed-forward command is the one that passes A_p v, to within
    the fit's error and half the hysteresis (the fit runs between the branches), plus at a load
    pressure the imbalance of the asymmetric leakage lands, which the joined-port bench cannot
    show (measured: largest difference 0.0025 at no load against 0.0029, 0.0031 at 60 bar)."""
    import scipy.optimize

    from twin.hydraulics.steady import load_flow

    p = CircuitParams()
    fit = fit_inverse_flow(p)
    area = p.cylinder.piston_area_a_m2
    ps, pt = p.supply.supply_pressure_pa, p.supply.return_pressure_pa
    f = pack_feedforward(FeedForwardParams(enabled=True), fit, "none", None, area, 1.0,
                         ps - pt, 1e-4)  # fmt: skip
    u = ff_command(f, v_load, p_load_pa)
    need = scipy.optimize.brentq(lambda x: load_flow(p, x, p_load_pa) - area * v_load, -1.0, 1.0)
    leak = 0.0 if p_load_pa == 0.0 else 1e-3
    assert abs(u - need) < fit.max_error + 0.5 * p.valve.hysteresis + leak
