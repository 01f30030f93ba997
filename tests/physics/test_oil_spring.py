"""Locked valve, free piston: the oil-spring frequency sqrt(beta A^2 (1/V_A + 1/V_B) / m).

The load cylinder alone (barrel welded to the world), valve at null, seal friction off, gravity
off; the rod is given a small initial velocity and rings on the oil spring. The frequency is read
from the zero crossings of the rod velocity.

The rod carries the load cell (1.5 kg on a 1e8 N/m spring) at its end: with the rig's load cell
that second mass lowers the mode by about 4 % below the one-mass formula (helper measurement:
611 Hz against 640 Hz), so the one-mass check is done with the load cell stiffened to 1e9 N/m
(at a 20 us step so that the explicit load-cell spring stays well inside its stability limit),
and the rig's own load cell is checked against the exact two-mass answer.
"""

import mujoco
import numpy as np
import pytest

from twin.hydraulics.circuit import CircuitParams
from twin.mjcf import load_model

_M = load_model("load_cylinder")
M_ROD_KG = float(_M.body_mass[mujoco.mj_name2id(_M, mujoco.mjtObj.mjOBJ_BODY, "rod")])
M_CELL_KG = float(_M.body_mass[mujoco.mj_name2id(_M, mujoco.mjtObj.mjOBJ_BODY, "load_cell")])
ONE_MASS_TOL = 0.02  # issue 2: within 2 %
TWO_MASS_TOL = 0.01  # first-order coupling error (omega dt)^2/24 < 1e-3; zero-crossing timing


def _ring_frequency(res, sim):
    v = res["load_cylinder.v_rod"]
    t = res.time
    s = np.sign(v)
    idx = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    tc = t[idx] - v[idx] * (t[idx + 1] - t[idx]) / (v[idx + 1] - v[idx])
    assert len(tc) > 10
    return (len(tc) - 1) / (tc[-1] - tc[0])


def _oil_stiffness():
    p = CircuitParams()
    c = p.cylinder
    va = c.dead_volume_a_m3 + c.piston_area_a_m2 * c.stroke_m / 2
    vb = c.dead_volume_b_m3 + c.piston_area_b_m2 * c.stroke_m / 2
    return p.oil.bulk_modulus_pa * c.piston_area_a_m2**2 * (1 / va + 1 / vb)


def _kick(sim):
    dof = sim.pk.ids[0, 1]
    sim.data.qvel[dof] = 0.01
    mujoco.mj_forward(sim.model, sim.data)


OVERRIDES = {
    "run.duration_s": 0.03,
    "hydraulics.cylinder.seal_coulomb_force_n": 0.0,
    "hydraulics.cylinder.seal_static_force_n": 0.0,
    "hydraulics.cylinder.seal_viscous_n_s_m": 0.0,
    "hydraulics.valve.null_leakage_flow_m3_s": 0.0,
    "hydraulics.valve.underlap": 0.0,  # closed at null: no lap, no null bias
    "hydraulics.valve.null_bias": 0.0,
    "hydraulics.cylinder.internal_leakage_m3_s_pa": 0.0,
    "valve_command.amplitude": 0.0,
}


def test_oil_spring_one_mass_formula(run_scenario):
    dt = 2e-5
    over = dict(OVERRIDES)
    over.update(
        {
            "mechanics.load_cell_stiffness_n_m": 1e9,
            "run.physics_dt_s": dt,
            "run.control_dt_s": dt,
            "run.log_rate_hz": 1 / dt,
        }
    )
    sim, res, _ = run_scenario("cylinder-open-loop", over, prepare=_kick)
    f = _ring_frequency(res, sim)
    f_expected = np.sqrt(_oil_stiffness() / (M_ROD_KG + M_CELL_KG)) / (2 * np.pi)
    assert f == pytest.approx(f_expected, rel=ONE_MASS_TOL)


def test_oil_spring_with_rig_load_cell_two_mass_answer(run_scenario):
    # undamped load cell so that the analytic two-mass answer applies exactly; measured 614.1 Hz
    # at 0.1 ms against 611.3 Hz analytic (+0.45 %, the symplectic coupling's step error), and
    # 611.9 Hz at 50 us, 610.3 Hz at 25 us
    over = dict(OVERRIDES)
    over["mechanics.load_cell_damping_ratio"] = 0.0
    sim, res, _ = run_scenario("cylinder-open-loop", over, prepare=_kick)
    f = _ring_frequency(res, sim)
    k_oil, k_lc = _oil_stiffness(), 1e8
    m1, m2 = M_ROD_KG, M_CELL_KG
    a, b, c = m1 * m2, m1 * k_lc + m2 * (k_oil + k_lc), k_oil * k_lc
    w2 = (b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert f == pytest.approx(np.sqrt(w2) / (2 * np.pi), rel=TWO_MASS_TOL)
    # and the one-mass formula is indeed off by more than the 2 % bar with this load cell
    f1 = np.sqrt(k_oil / (m1 + m2)) / (2 * np.pi)
    assert abs(f / f1 - 1) > ONE_MASS_TOL
