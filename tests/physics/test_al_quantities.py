"""[AL]'s quantities the twin checks against closed forms (issue 17, item 6): the flow
disturbance of a moving DUT with the valve held ([AL] 3.2, eq. 1 and Figure 4) and the SHA / EMA
force-loop gain ratio ([AL] 5.1: 0.0001 / 0.00005 = 2)."""

import numpy as np
import pytest

import twin
from twin.analysis.design import design_gain
from twin.config import load_scenario

# The valve held shut (a vanishing gain, an ideal tight valve, no piston leakage, no force
# limiter): the chambers are closed volumes and the DUT's motion compresses them.
HELD = {
    "controller.proportional_gain_1_n": 1e-15,
    "reference.force_per_dut_position_n_m": 0.0,
    "hydraulics.valve.null_bias": 0.0,
    "hydraulics.valve.flow_gain_asymmetry": 0.0,
    "hydraulics.valve.hysteresis": 0.0,
    "hydraulics.valve.null_leakage_flow_m3_s": 0.0,
    "hydraulics.cylinder.internal_leakage_m3_s_pa": 0.0,
    "hydraulics.cylinder.cross_port_relief_pa": 0.0,
    "safety.enabled": False,
    "dut.command.position_m": [0.0, 0.0002],
    "run.duration_s": 0.05,
    "run.log_rate_hz": 10000.0,
}


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    out = twin.run("ema-dut-step", HELD, tmp_path_factory.mktemp("held"))
    assert out.summary["status"] == "completed"
    return load_scenario("ema-dut-step", HELD), out.results


def test_flow_disturbance_is_the_closed_form_with_the_valve_held(held):
    """[AL] eq. 1 with the valve held: the piston's displacement flow A v compresses both
    chambers, dF/dt = -beta A^2 (1/V_A + 1/V_B) v, 4 beta A^2 v / V at mid stroke. Integrated over
    the measured rod speed it gives the pressure force to 1e-6 of its 7.8 kN rise (measured
    1.2e-9: the circuit's own bookkeeping), and the force per rod displacement is 4 beta A^2 / V
    = 72.7 kN/mm."""
    sc, r = held
    p = sc.hydraulics
    beta, area = p.oil.bulk_modulus_pa, p.cylinder.piston_area_a_m2
    assert np.max(np.abs(r["ema.spool"])) < 1e-9  # held
    t, v = r.time, r["ema.v_rod"]
    va, vb, f = r["ema.vol_a"], r["ema.vol_b"], r["ema.force_hyd"]
    rate = -beta * area**2 * (1.0 / va + 1.0 / vb) * v
    pred = np.concatenate([[0.0], np.cumsum(rate[1:] * (t[1] - t[0]))])
    rise = np.max(np.abs(f - f[0]))
    assert rise > 5e3
    assert np.max(np.abs(f - f[0] - pred)) < 1e-6 * rise
    k_oil = 4 * beta * area**2 / (va[0] + vb[0])
    i = np.searchsorted(t, 0.045)
    x = r["ema.x_rod"]
    assert (f[i] - f[0]) / (x[i] - x[0]) == pytest.approx(-k_oil, rel=1e-4)


def test_flow_disturbance_seen_from_the_dut_has_the_load_cell_in_series(held):
    """For the DUT's own speed (what [AL]'s Figure 4 plots) the load cell (1e8 N/m) sits in
    series with the oil spring 4 beta A^2 / V (7.27e7 N/m): the load felt rises at
    k_s v_DUT with 1/k_s = V/(4 beta A^2) + 1/k_lc, 42 % below [AL]'s rigid closed form
    (measured within 0.2 % of k_s; the lever and rod masses are the rest)."""
    sc, r = held
    p = sc.hydraulics
    k_oil = (
        4
        * p.oil.bulk_modulus_pa
        * p.cylinder.piston_area_a_m2**2
        / (r["ema.vol_a"][0] + r["ema.vol_b"][0])
    )
    k_s = 1.0 / (1.0 / k_oil + 1.0 / sc.mechanics.load_cell_stiffness_n_m)
    t = r.time
    i = np.searchsorted(t, 0.045)
    f, xd = r["ema.force_meas"], r["ema.dut_x"]
    assert abs((f[i] - f[0]) / (xd[i] - xd[0])) == pytest.approx(k_s, rel=0.005)
    assert k_s < 0.6 * k_oil


def test_sha_ema_gain_ratio_against_al():
    """[AL] 5.1: SHA gain 0.0001, EMA 0.00005 (ratio 2) in the rig's unstated signal units; "since
    the plant on the SHA side has a lower gain, a higher control gain is used". The twin designs
    both sides to the same margins in 1/N of the load cylinder's force: ratio 1.21. Closed form at
    the crossover, where the plant is the valve's flow into the oil and load-cell compliances,
    F/u ~ A K_q / (s (V/(4 beta) + A^2/k_lc)): the ratio is
    (A_E/A_S) (V/(4 beta) + A_S^2/k_lc) / (V/(4 beta) + A_E^2/k_lc) = 1.22 (same valve, same
    volume, same load cell). With [AL]'s rigid force path (its linear model) the ratio would be
    A_E/A_S = 1.67. Unit mapping: [AL]'s 2 equals the twin's ratio if the SHA side's fed-back
    channel carries 1.21/2 = 0.61 times the volts per newton of the EMA side's; with both
    channels scaled alike (the same V/N) the twin does not reproduce [AL]'s 2."""
    ema = load_scenario("ema-locked-step")
    sha = load_scenario("sha-locked-step")
    k_e = design_gain(ema).gain_1_n
    k_s = design_gain(sha).gain_1_n
    assert k_e == pytest.approx(ema.controller.proportional_gain_1_n, rel=0.01)
    assert k_s == pytest.approx(sha.controller.proportional_gain_1_n, rel=0.01)
    a_e = ema.hydraulics.cylinder.piston_area_a_m2
    a_s = sha.hydraulics.cylinder.piston_area_a_m2
    c = 2.9e-4 / (4 * ema.hydraulics.oil.bulk_modulus_pa)  # both sides' basic volume
    k_lc = ema.mechanics.load_cell_stiffness_n_m
    closed = (a_e / a_s) * (c + a_s**2 / k_lc) / (c + a_e**2 / k_lc)
    ratio = k_s / k_e
    print(f"twin ratio {ratio:.3f}, closed form {closed:.3f}, rigid {a_e / a_s:.3f}, [AL] 2")
    assert ratio == pytest.approx(closed, rel=0.02)
    al_ratio = 1e-4 / 5e-5
    assert abs(ratio - al_ratio) > 0.5  # not [AL]'s 2 in 1/N: stated in the docstring
