"""Conservation over a moving-piston run (SPEC 4): chamber oil mass and hydraulic power.

Scenario ``cylinder-open-loop``: the load cylinder alone, rod free (seal friction on), valve
driven open loop with a 3 % sine at 2 Hz, every step logged. The balances are the residuals
the compiled loop accumulates (twin/engine/consistency.py), read through twin.testing's helpers;
tests/physics/test_consistency.py checks the oil-mass residual against the one recomputed from
the recorded channels (pressures, volumes, flows).
"""

import numpy as np
import pytest

from twin.testing import assert_mass_balance, assert_power_balance
from twin.testing.checks import consistency_of

MASS_TOL = 1e-6  # relative to the oil mass exchanged; measured 2e-9 (0.1 ms step, 0.5 s run)
POWER_TOL = 1e-6  # relative to the hydraulic energy delivered; measured 1e-17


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
    # both: the leak's onset jolts the load pressure across the relief's 0.5 bar kink; the
    # kink's own first-order error is allowed for by its bound (_kink_allowance)
    "leak+relief": ({
        "events": [{"kind": "external_leak", "time_s": 0.1, "chamber": "a",
                    "orifice_diameter_m": 3.0e-4}],
        "hydraulics.cylinder.cross_port_relief_pa": 0.5e5,
        "safety.enabled": False,
    }, MASS_TOL, POWER_TOL),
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


def _kink_allowance(r):
    """First-order error of the steps across the cross-port relief's kink: the linearly
    implicit step takes the relief's conductance g_cp on the side it starts from, so across the
    kink it misses at most g_cp |dP_L| of flow; summed over those steps, times rho dt (oil, kg)
    and times |P_L| dt (energy, J). Zero without a relief."""
    from twin.hydraulics.circuit import CircuitParams
    from twin.hydraulics.oil import oil_density

    pcp = r.attrs["relief_pa"]
    if pcp <= 0.0:
        return 0.0, 0.0
    p = CircuitParams()
    dt = r.time[1] - r.time[0]
    pa, pb = r["load_cylinder.p_a"], r["load_cylinder.p_b"]
    pl = pa - pb
    above = np.abs(pl) > pcp
    kink = above[1:] != above[:-1]
    dq = p.cylinder.cross_port_relief_conductance_m3_s_pa * np.abs(np.diff(pl))
    rho = np.maximum(
        oil_density(pa, p.oil.density_kg_m3, p.oil.bulk_modulus_pa, p.oil.atmospheric_pressure_pa),
        oil_density(pb, p.oil.density_kg_m3, p.oil.bulk_modulus_pa, p.oil.atmospheric_pressure_pa),
    )[1:]
    mass = float(np.sum((rho * dq * dt)[kink]))
    energy = float(np.sum((dq * np.abs(pl[1:]) * dt)[kink]))
    return mass, energy


def test_piston_actually_moves_without_cavitation(moving_run):
    r = moving_run
    assert np.ptp(r["load_cylinder.x_rod"]) > 1e-3  # > 1 mm of travel
    assert np.max(np.abs(r["load_cylinder.v_rod"])) > 5e-3
    assert r["load_cylinder.vol_gas_a"].max() == 0.0 and r["load_cylinder.vol_gas_b"].max() == 0.0


def test_chamber_oil_mass_balance(moving_run):
    """Both chambers' oil mass: the kernel's accumulated residual (twin/engine/consistency.py;
    tests/physics/test_consistency.py checks it against the balance recomputed from these
    channels) within its derived bound and the variant's tolerance of the oil exchanged."""
    r = moving_run
    allow, _ = _kink_allowance(r)
    if allow == 0.0:
        assert_mass_balance(r, rtol=r.attrs["mass_tol"])
    else:  # the derived bound, then the tolerance plus the relief kink's own bound
        assert_mass_balance(r)
    cons = consistency_of(r)["stations"]["load_cylinder"]["load_circuit"]
    for ch in ("a", "b"):
        c = cons[f"oil_mass_{ch}_kg"]
        print(f"chamber {ch}: oil exchanged {c['scale']:.4g} kg, max rel. mass error "
              f"{c['value'] / c['scale']:.3g}, relief-kink allowance {allow:.3g} kg")  # fmt: skip
        assert c["value"] <= r.attrs["mass_tol"] * c["scale"] + allow


def test_power_balance_and_losses_non_negative(moving_run):
    """The integrated power balance (in = mechanical + stored-energy rate + losses) within its
    bound and the tolerance of the energy delivered, and no loss rate negative."""
    r = moving_run
    _, allow = _kink_allowance(r)
    if allow == 0.0:
        assert_power_balance(r, rtol=r.attrs["power_tol"])
    else:
        assert_power_balance(r)
    c = consistency_of(r)["stations"]["load_cylinder"]["load_circuit"]
    pb = c["power_balance_j"]
    assert pb["value"] <= r.attrs["power_tol"] * pb["scale"] + allow
    assert c["loss_min_w"]["value"] >= 0.0
    print(f"energy delivered {c['power_balance_j']['scale']:.4g} J, integrated residual "
          f"{c['power_balance_j']['value'] / c['power_balance_j']['scale']:.3g}")  # fmt: skip
