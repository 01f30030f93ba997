"""Peer cross-check: the twin's valve, cylinder and MuJoCo mass-spring composed as Hopsan's open
loop *servo valve + cylinder + 10 kg mass + 1e7 N/m spring* case (the second Hopsan peer).

Reference data: HopsanCLI 2.24.0's run at 1e-4 s and its run at 1e-5 s (Hopsan's own step
sensitivity), copied with their provenance to ``twin/data/peers/hopsan-valve-cylinder-spring/``;
parameters: twin/experiments/hopsan/vcs_case.py.

Criteria of issue 17: RMS difference of force, chamber pressures and position within 1 % of each
signal's range over the 0.4 s; the oil-spring resonance within 1 % of Hopsan's (about 221 Hz);
the steady force within 0.5 %; the differences stated next to Hopsan's own 1e-4 / 1e-5 s step
sensitivity. Measured (MuJoCo 4.0.1), twin against Hopsan at 1e-4 s (Hopsan 1e-5 s against its
1e-4 s in brackets), RMS in % of range: spring force 0.065 (0.038), p_A and p_B 0.063 (0.038),
position 0.065 (0.038), spool 0.32 (0.27), q_A 0.22 (0.19), velocity 0.28 (0.18); ringing
220.78 Hz against 220.60 Hz (+0.08 %; Hopsan at 1e-5 s 221.81 Hz, theory 220.9 Hz), damping
ratio 0.082 against 0.085; steady force 34654.10 N against 34654.09 N (2e-7).
"""

import math

import numpy as np
import pytest

from twin.experiments import hopsan as hps
from twin.mjcf import load_model

RMS_PCT_OF_RANGE_MAX = 1.0  # issue 17
RINGING_PCT_MAX = 1.0  # issue 17
STEADY_FORCE_PCT_MAX = 0.5  # issue 17
# the twin's differences from Hopsan's 1e-4 s run are of the size of Hopsan's own 1e-4 s against
# 1e-5 s: at most this many times it (measured 1.7 to 2.0 for pressures, position, force)
SELF_RATIO_MAX = 2.5

CASE = hps.ValveCylinderSpringCase()


@pytest.fixture(scope="module")
def runs():
    twin = hps.run_valve_cylinder_spring(CASE)
    hopsan = hps.load_vcs_run()
    fine = hps.load_vcs_run(hps.VCS_CSV_FINE)
    return twin, hopsan, hps.compare_vcs(twin, hopsan, fine)


def test_reference_data_is_the_readmes_run():
    h = hps.load_vcs_run()
    assert len(h["time"]) == 4001 and h["time"][-1] == pytest.approx(0.4)
    on = h["spool_command"] > 0
    assert h["time"][on][0] == pytest.approx(0.0100) and h["time"][on][-1] == pytest.approx(0.1999)
    assert hps.steady_force(h) == pytest.approx(34654.1, abs=0.1)  # README: (ps - pt) A


def test_mjcf_load_is_hopsans_mass_spring_and_damper():
    import mujoco

    m = load_model(hps.VCS_PART)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "mass_slide")
    dof = m.jnt_dofadr[j]
    assert m.dof_M0[dof] == pytest.approx(CASE.mass_kg)  # Mass#m, nothing else moves
    assert m.jnt_stiffness[j] == pytest.approx(CASE.spring_n_m)  # Translational_Spring#k
    assert m.dof_damping[dof] == pytest.approx(CASE.viscous_n_s_m)  # Mass#B
    assert m.qpos_spring[m.jnt_qposadr[j]] == 0.0  # relaxed at the start


def test_valve_null_leakage_is_the_underlaps_alone():
    """Hopsan's only leakage is its 4 um underlap: 2.09e-5 m^3/s from P to T at null with both
    chambers at 15.05 MPa (README); the twin's leakage opening a0 is then zero."""
    from twin.hydraulics.servo_valve import valve_coefficients
    from twin.hydraulics.steady import valve_port_flows

    p = hps.vcs_circuit(CASE)
    assert valve_coefficients(p.valve).leakage_opening == pytest.approx(0.0, abs=1e-12)
    mid = 0.5 * (CASE.supply_pressure_pa + CASE.tank_pressure_pa)
    qa, qb = valve_port_flows(p, 0.0, mid, mid)
    assert qa == pytest.approx(0.0, abs=1e-12) and qb == pytest.approx(0.0, abs=1e-12)
    ul = CASE.spool_underlap_m
    q_pt = (
        2
        * CASE.discharge_coefficient
        * math.pi
        * CASE.spool_diameter_m
        * ul
        * math.sqrt(2 * (CASE.supply_pressure_pa - mid) / CASE.density_kg_m3)
    )
    assert q_pt == pytest.approx(2.09e-5, rel=0.01)
    assert p.valve.null_leakage_flow_m3_s == pytest.approx(q_pt, rel=1e-3)


def test_resonance_theory_and_hopsan():
    """The undamped oil-spring / mass frequency sqrt((k + beta A^2 (1/V_A + 1/V_B)) / m) / 2 pi
    = 220.9 Hz (README); both simulators ring within 0.2 % of it at 1e-4 s."""
    c = CASE
    v = c.dead_volume_m3 + c.piston_area_m2 * c.stroke_m / 2
    k_oil = c.bulk_modulus_pa * c.piston_area_m2**2 * 2.0 / v
    f0 = math.sqrt((c.spring_n_m + k_oil) / c.mass_kg) / (2 * math.pi)
    assert f0 == pytest.approx(220.9, abs=0.05)
    h = hps.load_vcs_run()
    f_h, _ = hps.ringing(h["time"], h["piston_velocity"], *hps.vcs_comparison.RINGING_WINDOW_S)
    assert f_h == pytest.approx(f0, rel=0.002)


@pytest.mark.parametrize("signal", ["spring_force", "rod_force", "p_a", "p_b", "piston_position"])
def test_signals_within_one_percent_of_their_range(runs, signal):
    _, _, cmp = runs
    s = cmp["signals"][signal]
    own = cmp["hopsan_self"]["signals"][signal]
    print(signal, s["rms_pct_of_range"], own["rms_pct_of_range"])
    assert s["rms_pct_of_range"] < RMS_PCT_OF_RANGE_MAX
    assert s["rms_pct_of_range"] < SELF_RATIO_MAX * own["rms_pct_of_range"]


def test_every_signal_is_compared(runs):
    """All of Hopsan's signals: the spool, flows and velocity too (their largest differences sit
    in the first 0.3 ms after the command step, where Hopsan's own 1e-5 s run differs by 5 %)."""
    _, _, cmp = runs
    assert set(cmp["signals"]) == set(hps.COMPARED)
    for key, s in cmp["signals"].items():
        assert s["rms_pct_of_range"] < RMS_PCT_OF_RANGE_MAX, key
    # the largest differences of the slow signals stay below 1 % of their range too (measured
    # 0.52 % for position and force against Hopsan's own 0.22 %)
    for key in ("p_a", "p_b", "piston_position", "spring_force", "rod_force"):
        assert cmp["signals"][key]["max_pct_of_range"] < 1.0, key


def test_resonance_within_one_percent_of_hopsans(runs):
    _, _, cmp = runs
    r = cmp["ringing"]
    assert r["hopsan_hz"] == pytest.approx(221.0, abs=1.0)  # README: 221 Hz
    assert abs(r["error_pct"]) < RINGING_PCT_MAX
    # Hopsan's own 1e-5 s run rings at 221.8 Hz (+0.5 %): the twin is closer to 1e-4 s Hopsan
    f_fine = cmp["hopsan_self"]["ringing_fine_hz"]
    assert abs(r["twin_hz"] - r["hopsan_hz"]) < abs(f_fine - r["hopsan_hz"])
    assert r["twin_zeta"] == pytest.approx(r["hopsan_zeta"], rel=0.1)  # README: about 0.080


def test_steady_force_within_half_a_percent(runs):
    _, _, cmp = runs
    assert abs(cmp["steady_force"]["error_pct"]) < STEADY_FORCE_PCT_MAX
    # (ps - pt) A exactly, the piston at rest with the P-B and A-T edges shut
    assert cmp["steady_force"]["twin_n"] == pytest.approx(
        (CASE.supply_pressure_pa - CASE.tank_pressure_pa) * CASE.piston_area_m2, rel=1e-6
    )


def test_same_inputs_same_trajectory(runs):
    twin, _, _ = runs
    again = hps.run_valve_cylinder_spring(CASE)
    for key in ("piston_position", "p_a", "p_b", "spool_position"):
        np.testing.assert_array_equal(again[key], twin[key])
