"""Hydraulic circuit components against analytic answers (mechanics prescribed, no MuJoCo):
chamber relief, cavitation floor, by-pass valve, pump + accumulator supply, bulk modulus."""

import math

import numpy as np
import pytest

from twin.hydraulics.circuit import CircuitParams, initial_state, run_circuit
from twin.hydraulics.oil import effective_bulk_modulus
from twin.hydraulics.orifice import orifice_shape
from twin.hydraulics.params import (
    BypassValveParams,
    CylinderParams,
    OilParams,
    ServoValveParams,
    SupplyParams,
)
from twin.hydraulics.slots import (
    HD_QBPA,
    HD_QBPB,
    HD_QPUMP,
    HD_QS,
    HD_QSREL,
    HS_PA,
    HS_PS,
    HS_VCAV_A,
)
from twin.hydraulics.supply import accumulator_capacitance

DT = 1e-4
AREA = 0.00194
# closed valve really closed: critically lapped, no leakage, no null bias
TIGHT = ServoValveParams.ideal(null_leakage_flow_m3_s=0.0)


def _ramp(n, v):
    vel = np.full(n, v)
    return np.cumsum(vel) * DT, vel


def test_chamber_relief_holds_pressure_at_cracking_plus_override():
    """Piston pushed into chamber A at 20 mm/s against a closed valve: the relief passes
    A v, so p_A settles at p_relief + A v / g_relief."""
    cyl = CylinderParams(internal_leakage_m3_s_pa=0.0)
    p = CircuitParams(valve=TIGHT, cylinder=cyl)
    n = 3000
    x, v = _ramp(n, -0.02)
    s, _ = run_circuit(p, DT, np.zeros(n), x, v)
    expected = cyl.relief_pressure_pa + AREA * 0.02 / cyl.relief_conductance_m3_s_pa
    assert s[-1, HS_PA] == pytest.approx(expected, rel=1e-4)
    assert s[:, HS_PA].max() < expected * 1.001  # no overshoot above the override


def test_cavitation_floor_and_released_gas_volume():
    """Piston pulled out of A at 20 mm/s against a closed valve: p_A stops at the floor and
    the released gas volume grows at A v (the chamber keeps its oil)."""
    p = CircuitParams(valve=TIGHT, cylinder=CylinderParams(internal_leakage_m3_s_pa=0.0))
    n = 4000
    x, v = _ramp(n, 0.02)
    s, _ = run_circuit(p, DT, np.zeros(n), x, v)
    floor = p.oil.cavitation_pressure_pa
    assert s[:, HS_PA].min() == floor
    cav = s[:, HS_VCAV_A]
    rate = np.diff(cav[-1000:]) / DT
    assert np.all(rate == pytest.approx(AREA * 0.02, rel=1e-3))


def test_bypass_de_energised_vents_chambers_and_damps_motion():
    """De-energised by-pass: the valve is cut off and each chamber goes to return through the
    by-pass orifice; with the piston moving at v the chamber being compressed settles where
    K_b g(p - p_T) = A v (SPEC 2.1 safety function, [AL] 3.3). Instantaneous switching here;
    the switching itself is tested below."""
    bp = BypassValveParams(switching_time_s=0.0)
    p = CircuitParams(bypass=bp)
    n = 2000
    x, v = _ramp(n, -0.01)
    init = initial_state(p, load_pressure_pa=100e5)
    s, d = run_circuit(p, DT, np.full(n, 0.5), x, v, energised=np.zeros(n), initial=init)
    pt = p.supply.return_pressure_pa
    # x decreasing compresses chamber A, which vents through the by-pass
    dpl = p.valve.laminar_transition_pressure_pa
    from twin.hydraulics.bypass import bypass_coefficient

    kb = bypass_coefficient(bp, dpl)
    g, _ = orifice_shape(s[-1, HS_PA] - pt, dpl)
    assert kb * g == pytest.approx(AREA * 0.01, rel=1e-3)
    assert d[-1, HD_QBPA] == pytest.approx(AREA * 0.01, rel=1e-3)
    # the expanding chamber draws from return through the by-pass (and may cavitate)
    assert d[-1, HD_QBPB] < 0
    # the servo valve, wide open, delivers nothing while the by-pass is de-energised
    assert np.all(d[:, HD_QS] == 0.0)


def test_bypass_rated_flow():
    bp = BypassValveParams()
    from twin.hydraulics.bypass import bypass_coefficient

    kb = bypass_coefficient(bp, 1e5)
    g, _ = orifice_shape(bp.open_pressure_drop_pa, 1e5)
    assert kb * g == pytest.approx(bp.open_flow_m3_s, rel=1e-12)


def test_pump_accumulator_holds_pressure_and_closes_supply_balance():
    """Flow demand step on the pump + accumulator supply: the regulator brings the pressure
    back to its set point, and the supply node's oil balance closes: integral of
    (pump - valve - relief) dt = integral of C_s(p) dp."""
    sup = SupplyParams(model="pump_accumulator")
    p = CircuitParams(supply=sup)
    n = 20000
    t = np.arange(n) * DT
    on = (t > 0.5) & (t < 1.0)
    v = np.where(on, 0.05, 0.0)
    x = np.cumsum(v) * DT - 0.02
    s, d = run_circuit(p, DT, np.where(on, 0.3, 0.0), x, v)
    ps = s[:, HS_PS]
    assert ps[-1] == pytest.approx(sup.supply_pressure_pa, rel=2e-3)
    assert ps.min() > 0.97 * sup.supply_pressure_pa  # the accumulator covers the demand step
    beta = p.oil.bulk_modulus_pa

    def cap(pp):
        return sup.line_volume_m3 / beta + accumulator_capacitance(
            pp, sup.accumulator_gas_volume_m3, sup.accumulator_precharge_pa,
            p.oil.air_polytropic_index,
        )  # fmt: skip

    caps = np.array([cap(pp) for pp in ps])
    stored = np.sum(caps[1:] * np.diff(ps))
    net = np.sum((d[1:, HD_QPUMP] - d[1:, HD_QS] - d[1:, HD_QSREL]) * DT)
    exchanged = np.sum(np.abs(d[1:, HD_QS]) * DT)
    assert abs(stored - net) / exchanged < 1e-3


@pytest.mark.parametrize("p_pa", [2e5, 20e5, 150e5, 300e5])
def test_bulk_modulus_with_entrained_air_matches_volume_model(p_pa):
    """beta_eff = -V dp/dV of oil + free air, x0 air per oil volume at p0, polytropic n."""
    oil = OilParams(entrained_air_fraction=0.01)
    b, x0, n, p0 = oil.bulk_modulus_pa, 0.01, oil.air_polytropic_index, oil.atmospheric_pressure_pa

    def volume(pp):
        v_oil = np.exp(-(pp - p0) / b)  # dV/V = -dp/beta per unit oil volume at p0
        v_air = x0 * (p0 / pp) ** (1 / n)
        return v_oil, v_air

    h = p_pa * 1e-6
    vo1, va1 = volume(p_pa + h)
    vo0, va0 = volume(p_pa - h)
    vo, va = volume(p_pa)
    dv = (vo1 + va1 - vo0 - va0) / (2 * h)
    expected = -(vo + va) / dv
    # the twin's formula takes the air/oil ratio against the compressed oil volume at p;
    # the difference is the oil's own compression (p/beta, < 2.2 % at 300 bar)
    got = effective_bulk_modulus(p_pa, b, x0, n, p0)
    assert got == pytest.approx(expected, rel=p_pa / b + 1e-6)
    assert got < b


def test_constant_bulk_modulus_without_air():
    assert effective_bulk_modulus(150e5, 1.4e9, 0.0, 1.4, 1e5) == 1.4e9


def test_cavitated_chamber_stays_at_the_floor_until_its_void_is_closed():
    """Pull the piston out of A (cavitation), then push it back by the same stroke: the
    pressure stays at the floor until the void has closed, then rises as the oil spring says."""
    p = CircuitParams(valve=TIGHT, cylinder=CylinderParams(internal_leakage_m3_s_pa=0.0))
    n = 4000
    v = np.concatenate([np.full(n, 0.02), np.full(n, -0.02)])
    x = np.cumsum(v) * DT
    s, _ = run_circuit(p, DT, np.zeros(2 * n), x, v)
    floor = p.oil.cavitation_pressure_pa
    void_peak = s[n - 1, HS_VCAV_A]
    assert void_peak > 0
    # on the way back, at floor while the void closes
    closing = np.flatnonzero(s[n:, HS_VCAV_A] > 0)
    assert np.all(s[n + closing, HS_PA] == floor)
    # the void closes after the piston has returned by void / A (within a step)
    k_close = n + closing[-1] + 1
    assert (x[n - 1] - x[k_close]) * AREA == pytest.approx(void_peak, abs=AREA * 0.02 * DT * 2)
    assert s[-1, HS_VCAV_A] == 0.0


def test_container_hose_resonance():
    """Extra volume in a container behind a hose (option A model): a valve pulse into the
    blocked chamber rings at sqrt((C1 + C2) / (L C1 C2)), C = V / beta, with the hose's damping
    ratio R / 2 sqrt(C1 C2 / ((C1 + C2) L))."""
    r_h, l_h = 1.57e8, 1.64e7
    cyl = CylinderParams(extra_volume_a_m3=2.5e-3, extra_volume_b_m3=2.5e-3,
                         extra_volume_model="container", internal_leakage_m3_s_pa=0.0,
                         extra_volume_resistance_pa_s_m3=r_h,
                         extra_volume_inertance_kg_m4=l_h)  # fmt: skip
    p = CircuitParams(valve=TIGHT, cylinder=cyl)
    n = 4000
    u = np.zeros(n)
    u[:20] = 0.2
    s, _ = run_circuit(p, DT, u, np.zeros(n), np.zeros(n))
    beta = p.oil.bulk_modulus_pa
    c1 = (cyl.dead_volume_a_m3 + AREA * cyl.stroke_m / 2) / beta
    c2 = cyl.extra_volume_a_m3 / beta
    w = math.sqrt((c1 + c2) / (l_h * c1 * c2))
    pa = s[500:, HS_PA] - s[500:, HS_PA].mean()
    t = np.arange(pa.size) * DT
    zc = np.flatnonzero(np.diff(np.sign(pa)) > 0)
    f = (len(zc) - 1) / (t[zc[-1]] - t[zc[0]])
    assert f == pytest.approx(w / (2 * math.pi), rel=0.02)
    # DC: both nodes end at the same pressure
    from twin.hydraulics.circuit import HS_PCA

    assert s[-1, HS_PCA] == pytest.approx(s[-1, HS_PA], rel=0.01)
