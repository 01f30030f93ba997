"""Conservation over a moving-piston run (SPEC 4): chamber oil mass and hydraulic power.

Scenario ``cylinder-open-loop``: the load cylinder alone, rod free (seal friction on), valve
driven open loop with a 3 % sine at 2 Hz, every step logged. The balances are recomputed from
the recorded channels (pressures, volumes, flows, rod velocity), not from kernel internals.
"""

import numpy as np
import pytest

from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.oil import oil_density

MASS_TOL = 1e-6  # relative to the oil mass exchanged; measured 2e-9 (0.1 ms step, 0.5 s run)
POWER_TOL = 1e-6  # relative to the hydraulic energy delivered; measured 4e-16


# "leak": an external leak of chamber A (0.3 mm orifice to atmosphere from 0.1 s, an injected
# fault); "relief": a cross-port relief cracking at 0.5 bar, which the swinging load pressure
# crosses many times: the balances must close with those flows counted too (supervisor off: a
# hydraulics check). Tolerances relative to the oil mass / energy exchanged.
VARIANTS = {
    "plain": ({}, MASS_TOL, POWER_TOL),
    "leak": ({
        "events": [{"kind": "external_leak", "time_s": 0.1, "chamber": "a",
                    "orifice_diameter_m": 3.0e-4}],
        "safety.enabled": False,
    }, MASS_TOL, POWER_TOL),
    "relief": ({
        "hydraulics.cylinder.cross_port_relief_pa": 0.5e5,
        "safety.enabled": False,
    }, MASS_TOL, POWER_TOL),
    # both: the leak's onset jolts the load pressure across the relief's 0.5 bar kink in one
    # step, and the linearly implicit step is first order there (its Jacobian is taken on the
    # side the step starts from): one step loses 2.8e-7 kg, 2.6e-5 of the oil exchanged
    # (measured); every other step closes to 1e-9 kg
    "leak+relief": ({
        "events": [{"kind": "external_leak", "time_s": 0.1, "chamber": "a",
                    "orifice_diameter_m": 3.0e-4}],
        "hydraulics.cylinder.cross_port_relief_pa": 0.5e5,
        "safety.enabled": False,
    }, 5e-5, 2e-4),
}  # fmt: skip


@pytest.fixture(scope="module", params=sorted(VARIANTS))
def moving_run(tmp_path_factory, request):
    from twin.config import load_scenario
    from twin.experiments import create_experiment

    over, mass_tol, power_tol = VARIANTS[request.param]
    sim = create_experiment(load_scenario("cylinder-open-loop", over))
    out = sim.run(tmp_path_factory.mktemp("balance"))
    assert out.summary["status"] == "completed"
    r = out.results
    if "leak" in request.param:
        assert r["load_cylinder.q_leak_ext"].max() > 1e-7  # oil leaves chamber A
    if "relief" in request.param:
        assert np.max(np.abs(r["load_cylinder.q_cross_relief"])) > 1e-7
    r.attrs["mass_tol"], r.attrs["power_tol"] = mass_tol, power_tol
    r.attrs["relief_pa"] = over.get("hydraulics.cylinder.cross_port_relief_pa", 0.0)
    return r


def _kink_steps(r):
    """Steps (k-1 -> k, indexed k-1) across the cross-port relief's kink, and the first-order
    bound of their balance error: the linearly implicit step takes the relief's conductance
    g_cp on the side it starts from, so across the kink it misses at most g_cp |dP_L| of flow
    (times dt: oil; times |P_L|: power)."""
    pl = r["load_cylinder.p_a"] - r["load_cylinder.p_b"]
    pcp = r.attrs["relief_pa"]
    n = len(pl) - 1
    if pcp <= 0.0:
        return np.zeros(n, dtype=bool), np.zeros(n)
    above = np.abs(pl) > pcp
    g = CircuitParams().cylinder.cross_port_relief_conductance_m3_s_pa
    return above[1:] != above[:-1], g * np.abs(np.diff(pl))


def test_piston_actually_moves_without_cavitation(moving_run):
    r = moving_run
    assert np.ptp(r["load_cylinder.x_rod"]) > 1e-3  # > 1 mm of travel
    assert np.max(np.abs(r["load_cylinder.v_rod"])) > 5e-3
    assert r["load_cylinder.vol_gas_a"].max() == 0.0 and r["load_cylinder.vol_gas_b"].max() == 0.0


@pytest.mark.parametrize("chamber", ["a", "b"])
def test_chamber_oil_mass_balance(moving_run, chamber):
    r = moving_run
    p = CircuitParams()
    beta, rho0, pref = p.oil.bulk_modulus_pa, p.oil.density_kg_m3, p.oil.atmospheric_pressure_pa
    dt = r.time[1] - r.time[0]
    pr = r[f"load_cylinder.p_{chamber}"]
    vol = r[f"load_cylinder.vol_{chamber}"]
    sign = 1.0 if chamber == "a" else -1.0
    q_ports = (
        r[f"load_cylinder.q_{chamber}"]
        - sign * (r["load_cylinder.q_leak_int"] + r["load_cylinder.q_cross_relief"])
        - r[f"load_cylinder.q_relief_{chamber}"]
        - r[f"load_cylinder.q_bypass_{chamber}"]
    )
    if chamber == "a":  # the injected external leak is on chamber A
        q_ports = q_ports - r["load_cylinder.q_leak_ext"]
    rho = oil_density(pr, rho0, beta, pref)
    mass = rho * vol
    # row k holds the flows of the step (k-1 -> k) at p_k: right-endpoint rule
    step_err = np.diff(mass) - rho[1:] * q_ports[1:] * dt
    exchanged = np.sum(np.abs(rho[1:] * q_ports[1:]) * dt)
    kink, dq = _kink_steps(r)
    rel_err = np.max(np.abs(np.cumsum(np.where(kink, 0.0, step_err)))) / exchanged
    print(f"chamber {chamber}: oil exchanged {exchanged:.4g} kg, max rel. mass error {rel_err:.3g}"
          f" ({kink.sum()} steps across the relief kink)")  # fmt: skip
    assert rel_err < r.attrs["mass_tol"]
    # measured: 0.96 of the bound
    assert np.all(np.abs(step_err[kink]) <= rho[1:][kink] * dq[kink] * dt)


def test_power_balance_and_losses_non_negative(moving_run):
    r = moving_run
    p = CircuitParams()
    beta = p.oil.bulk_modulus_pa
    dt = r.time[1] - r.time[0]
    ps, pt = r["load_cylinder.p_s"], p.supply.return_pressure_pa
    p_in = ps * r["load_cylinder.q_supply"] - pt * (
        r["load_cylinder.q_return"]
        + r["load_cylinder.q_relief_a"]
        + r["load_cylinder.q_relief_b"]
        + r["load_cylinder.q_bypass_a"]
        + r["load_cylinder.q_bypass_b"]
    )
    p_in = p_in - p.oil.atmospheric_pressure_pa * r["load_cylinder.q_leak_ext"]
    p_mech = r["load_cylinder.force_hyd"] * r["load_cylinder.v_rod"]
    losses = r["load_cylinder.loss_valve"] + r["load_cylinder.loss_other"]
    assert losses.min() >= 0.0
    pa, pb = r["load_cylinder.p_a"], r["load_cylinder.p_b"]
    e_rate = (
        pa[1:] * r["load_cylinder.vol_a"][1:] / beta * np.diff(pa)
        + pb[1:] * r["load_cylinder.vol_b"][1:] / beta * np.diff(pb)
    ) / dt
    residual = p_in[1:] - p_mech[1:] - losses[1:] - e_rate
    delivered = np.sum(np.abs(p_in[1:])) * dt
    kink, dq = _kink_steps(r)
    pl = np.abs(pa - pb)[1:]
    assert np.all(np.abs(residual[kink]) <= dq[kink] * pl[kink])  # measured: 0.96 of it
    residual = np.where(kink, 0.0, residual)
    rel = np.abs(np.sum(residual) * dt) / delivered
    peak = np.max(np.abs(residual)) / np.max(np.abs(p_in))
    print(f"energy delivered {delivered:.4g} J, integrated residual {rel:.3g}, peak {peak:.3g}")
    assert rel < r.attrs["power_tol"]
    assert peak < 10 * r.attrs["power_tol"]
