"""Servo valve: rated flow, symmetry, null leakage, spool dynamics of [AL] eq. 2."""

import math

import numpy as np
import pytest

from twin.core.errors import ParameterError
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.params import ServoValveParams, SupplyParams
from twin.hydraulics.servo_valve import (
    play_operator,
    spool_response,
    spool_transfer_function,
)
from twin.hydraulics.steady import valve_port_flows

L_PER_MIN = 1e-3 / 60


def _circuit(ps_pa=300e5, pt_pa=1e5, **valve):
    """The ideal valve (critically lapped, symmetric, no null bias) with ``valve`` set: the
    properties below are those of the lands; the imperfections are tested on their own."""
    return CircuitParams(
        valve=ServoValveParams.ideal(**valve),
        supply=SupplyParams(supply_pressure_pa=ps_pa, return_pressure_pa=pt_pa),
    )


def test_rated_flow_38_l_min_at_70_bar_within_1_percent():
    # rated no-load flow: ports A and B joined, 70 bar total valve drop (35 bar per land)
    pt = 1e5
    p = _circuit(ps_pa=70e5 + pt, pt_pa=pt)
    mid = pt + 35e5
    qa, qb = valve_port_flows(p, 1.0, mid, mid)
    assert qa == pytest.approx(38 * L_PER_MIN, rel=1e-6)  # issue: 1 %; exact by construction
    assert -qb == pytest.approx(38 * L_PER_MIN, rel=0.01)


def test_flow_scales_with_square_root_of_valve_drop():
    pt = 1e5
    p = _circuit(ps_pa=300e5 + pt, pt_pa=pt)
    mid = pt + 150e5
    qa, _ = valve_port_flows(p, 1.0, mid, mid)
    assert qa == pytest.approx(38 * L_PER_MIN * math.sqrt(300 / 70), rel=0.01)


@pytest.mark.parametrize("underlap", [0.0, 0.01, -0.01])
@pytest.mark.parametrize("xs", [0.003, 0.05, 0.4, 1.0])
@pytest.mark.parametrize("pl_pa", [0.0, 40e5, -120e5])
def test_flow_odd_in_spool_position(underlap, xs, pl_pa):
    null_leak = 1.0 * L_PER_MIN if underlap <= 0 else 3.0 * L_PER_MIN
    p = _circuit(underlap=underlap, null_leakage_flow_m3_s=null_leak)
    mid = 0.5 * (300e5 + 1e5)
    qa, qb = valve_port_flows(p, xs, mid + pl_pa / 2, mid - pl_pa / 2)
    qa_m, qb_m = valve_port_flows(p, -xs, mid - pl_pa / 2, mid + pl_pa / 2)
    # mirror image: spool and load pressure reversed swaps the roles of A and B
    assert qa_m == pytest.approx(qb, rel=1e-12, abs=1e-18)
    assert qb_m == pytest.approx(qa, rel=1e-12, abs=1e-18)
    ql = 0.5 * (qa - qb)
    ql_m = 0.5 * (qa_m - qb_m)
    assert ql_m == pytest.approx(-ql, rel=1e-12, abs=1e-18)


def test_null_leakage_at_rated_pressure():
    p = _circuit(ps_pa=210e5 + 1e5, pt_pa=1e5)
    # blocked ports at null: leakage supply -> A -> return and supply -> B -> return
    from twin.hydraulics.steady import locked_equilibrium

    xs, pa, _pb = locked_equilibrium(p, 0.0)
    assert xs == pytest.approx(0.0, abs=1e-12)
    v = p.valve
    from twin.hydraulics.orifice import orifice_flow_array
    from twin.hydraulics.servo_valve import valve_coefficients

    c = valve_coefficients(v)
    q_leak = 2 * orifice_flow_array(
        c.flow_coefficient_m3_s_pa05,
        c.leakage_opening,
        210e5 + 1e5 - pa,
        v.laminar_transition_pressure_pa,
    )
    # the return pressure of 1 bar shifts the midpoint by 0.5 bar: 0.1 % on the leakage
    assert q_leak == pytest.approx(v.null_leakage_flow_m3_s, rel=3e-3)


def test_underlap_too_leaky_is_rejected():
    with pytest.raises(ParameterError, match="underlap"):
        from twin.hydraulics.servo_valve import valve_coefficients

        valve_coefficients(ServoValveParams(underlap=0.05))


def _load_flow(p, xs, pl_pa=0.0):
    mid = 0.5 * (p.supply.supply_pressure_pa + p.supply.return_pressure_pa)
    qa, qb = valve_port_flows(p, xs, mid + pl_pa / 2, mid - pl_pa / 2)
    return 0.5 * (qa - qb)


def test_null_bias_shifts_the_hydraulic_null():
    """Zero load flow at the spool position -b: the flow curve of the biased valve is the ideal
    one shifted by the bias, at any load pressure."""
    b = 0.005
    ideal = _circuit()
    biased = _circuit(null_bias=b)
    for xs in (-0.3, -0.01, 0.0, 0.02, 0.5):
        for pl in (0.0, 60e5):
            assert _load_flow(biased, xs - b, pl) == pytest.approx(
                _load_flow(ideal, xs, pl), rel=1e-12, abs=1e-18
            )
    assert abs(_load_flow(biased, -b)) < 1e-18


def test_flow_gain_asymmetry_is_the_ratio_of_the_two_directions():
    """ISO 10770-1's gain symmetry: the no-load flow gain of negative openings is (1 - s) times
    that of positive ones (outside the lap and leakage region: exactly on the lands' share)."""
    s = 0.05
    p = _circuit(flow_gain_asymmetry=s, null_leakage_flow_m3_s=0.0)
    q_pos = _load_flow(p, 0.5)
    q_neg = _load_flow(p, -0.5)
    assert -q_neg / q_pos == pytest.approx(1.0 - s, rel=1e-12)
    # the positive side keeps the rated flow
    sym = _circuit(null_leakage_flow_m3_s=0.0)
    assert q_pos == pytest.approx(_load_flow(sym, 0.5), rel=1e-12)


def test_underlap_doubles_the_flow_gain_inside_the_lap():
    """With underlap u_l both land pairs are open by u_l at null: inside |x| < u_l the flow gain
    is twice the gain outside (turbulent lands at equal drops, no load)."""
    ul = 0.005
    p = _circuit(underlap=ul)
    g_in = (_load_flow(p, 0.2 * ul) - _load_flow(p, -0.2 * ul)) / (0.4 * ul)
    g_out = (_load_flow(p, 0.6) - _load_flow(p, 0.4)) / 0.2
    assert g_in / g_out == pytest.approx(2.0, rel=1e-3)


def test_shipped_valve_has_its_imperfections():
    """The shipped load valve is not the ideal one (values and sources in ServoValveParams)."""
    v = ServoValveParams()
    assert v.null_bias > 0 and v.flow_gain_asymmetry > 0 and v.hysteresis > 0
    assert ServoValveParams.ideal() == ServoValveParams.ideal(underlap=0.0)


def _measured_response(p, f_hz, dt_s=1e-4, amplitude=0.05):
    periods_settle = 20
    periods_measure = 40
    n = round((periods_settle + periods_measure) / f_hz / dt_s)
    t = np.arange(n) * dt_s
    u = amplitude * np.sin(2 * np.pi * f_hz * t)
    x = spool_response(p, u, dt_s)
    sel = t >= periods_settle / f_hz
    # exactly an integer number of periods when f*dt*count is integral; use a window
    e = np.exp(-2j * np.pi * f_hz * t[sel])
    w = np.hanning(sel.sum())
    return ((x[sel] * w) @ e) / ((u[sel] * w) @ e)


@pytest.mark.parametrize("f_hz", [100.0, 300.0, 500.0])
def test_spool_frequency_response_matches_al_eq2(f_hz):
    """[AL] eq. 2 at 5 % signal: within 0.5 dB and 3 degrees (issue 2); eq. 2 is linear, the
    valve's hysteresis is tested on its own below."""
    p = ServoValveParams.ideal()
    g = _measured_response(p, f_hz)
    h = spool_transfer_function(p, f_hz)
    assert abs(20 * np.log10(abs(g) / abs(h))) < 0.5
    assert abs(np.degrees(np.angle(g / h))) < 3.0


def test_spool_saturates_at_stroke():
    p = ServoValveParams(spool_limit=1.0)
    x = spool_response(p, np.full(2000, 1.4), 1e-4)
    assert x.max() == pytest.approx(1.0, abs=1e-12)


def test_play_operator_hysteresis_width():
    width = 0.02
    y = 0.0
    up = []
    for u in np.linspace(-0.1, 0.1, 201):
        y = play_operator(u, y, width)
        up.append(y)
    down = []
    for u in np.linspace(0.1, -0.1, 201):
        y = play_operator(u, y, width)
        down.append(y)
    # on the rising branch output = u - w/2, on the falling branch u + w/2
    assert up[150] == pytest.approx(0.05 - width / 2)
    assert down[50] == pytest.approx(0.05 + width / 2)


def test_spool_hysteresis_shows_in_response():
    p = ServoValveParams.ideal(hysteresis=0.02)
    u = np.concatenate([np.linspace(0, 0.1, 2000), np.linspace(0.1, 0.0, 2000)])
    x = spool_response(p, u, 1e-4)
    # at the top the command reverses; the spool lags by the play width on the way down
    assert x[-1] == pytest.approx(0.01, abs=2e-3)
