"""Numerical robustness of the hydraulic integration (SPEC 5 pitfalls).

1. Stiff chambers: tiny volume, high modulus, strong laminar leakage, where explicit Euler at
   the 0.1 ms step would be unstable by two orders of magnitude: the linearly implicit step stays
   bounded, does not overshoot and lands on the analytic equilibrium.
2. Locked valve under a constant load (the MuJoCo user report of closed valves drifting): the
   piston settles at F / k_oil and stays there.
"""

import mujoco
import numpy as np
import pytest

from twin.hydraulics.circuit import CircuitParams, run_circuit
from twin.hydraulics.params import CylinderParams, OilParams
from twin.hydraulics.slots import HS_PA, HS_PB
from twin.hydraulics.steady import valve_port_flows

DT = 1e-4


def test_stiff_small_volume_with_leakage_is_stable_and_exact():
    cyl = CylinderParams(
        dead_volume_a_m3=1e-7, dead_volume_b_m3=1e-7, stroke_m=1e-4,
        internal_leakage_m3_s_pa=1e-10,
    )  # fmt: skip
    p = CircuitParams(oil=OilParams(bulk_modulus_pa=2e9), cylinder=cyl)
    va = cyl.dead_volume_a_m3 + cyl.piston_area_a_m2 * cyl.stroke_m / 2
    explicit_factor = p.oil.bulk_modulus_pa * cyl.internal_leakage_m3_s_pa / va * DT
    assert explicit_factor > 100  # explicit Euler diverges for > 2
    n = 500
    s, _ = run_circuit(p, DT, np.full(n, 0.05), np.zeros(n), np.zeros(n))
    assert np.all(np.isfinite(s[:, :3]))
    pl = s[:, HS_PA] - s[:, HS_PB]
    assert np.all(np.diff(pl[10:]) >= -1e-6 * abs(pl[-1]))  # monotone approach, no ringing
    # equilibrium: valve load flow = internal leakage, i.e. q_A(pa, pb) = C_i (pa - pb) = -q_B
    qa, qb = valve_port_flows(p, s[-1, 3], s[-1, HS_PA], s[-1, HS_PB])
    qi = cyl.internal_leakage_m3_s_pa * pl[-1]
    assert qa == pytest.approx(qi, rel=1e-6)
    assert -qb == pytest.approx(qi, rel=1e-6)


def test_locked_valve_holds_a_constant_load_without_drift(run_scenario):
    force_n = 4000.0
    over = {
        "run.duration_s": 1.0,
        "run.log_rate_hz": 1000.0,
        "hydraulics.valve.null_leakage_flow_m3_s": 0.0,
        "hydraulics.valve.underlap": 0.0,  # closed at null: no lap, no null bias
        "hydraulics.valve.null_bias": 0.0,
        "hydraulics.cylinder.internal_leakage_m3_s_pa": 0.0,
        "hydraulics.cylinder.seal_coulomb_force_n": 0.0,
        "hydraulics.cylinder.seal_static_force_n": 0.0,
        "valve_command.amplitude": 0.0,
    }

    def push(sim):
        body = sim.model.jnt_bodyid[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT,
                                                      "rod_slide")]  # fmt: skip
        sim.data.xfrc_applied[body, 0] = force_n

    _, res, _ = run_scenario("cylinder-open-loop", over, prepare=push)
    p = CircuitParams()
    c = p.cylinder
    va = c.dead_volume_a_m3 + c.piston_area_a_m2 * c.stroke_m / 2
    vb = c.dead_volume_b_m3 + c.piston_area_b_m2 * c.stroke_m / 2
    k_oil = p.oil.bulk_modulus_pa * c.piston_area_a_m2**2 * (1 / va + 1 / vb)
    x = res["load_cylinder.x_rod"]
    t = res.time
    late = t > 0.5
    # a push along +x extends the rod (B compressed, A expanded) onto the oil spring
    assert np.mean(x[late]) == pytest.approx(force_n / k_oil, rel=0.01)
    drift = abs(np.polyfit(t[late], x[late], 1)[0])
    assert drift < 1e-9  # m/s: no creep (closed valve, no leakage)
