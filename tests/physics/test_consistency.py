"""The consistency residuals every run accumulates (twin/engine/consistency.py, issue 21).

1. Every shipped scenario, run short, keeps every residual within its derived bound.
2. The in-loop oil-mass residual is the one the recorded channels give (tests/physics/
   test_balances.py computes it by hand from the channels): an independent implementation.
3. Broken cases are caught, with messages that name station, quantity, value and bound: oil
   taken out of a chamber between two chunks (a leak no flow books), and a physics step too
   large for the force path's stiffness (the soft pins' time constant is held at two steps).
"""

from __future__ import annotations

import numpy as np
import pytest

from twin.config import list_scenarios, load_scenario
from twin.engine.consistency import MIN_LOAD_CELL_SHARE
from twin.experiments import create_experiment
from twin.hydraulics.slots import HS_PA
from twin.testing import ConsistencyError, assert_force_path, assert_mass_balance
from twin.testing.checks import consistency_of

SHORT_S = 0.03  # every shipped scenario longer than WHOLE_S, this long (its events kept)
WHOLE_S = 0.3  # scenarios this short run whole (an unstable option diverges before it trips)


def _short(name: str) -> dict:
    sc = load_scenario(name)
    if sc.run.duration_s <= WHOLE_S:
        return {}
    end = max([SHORT_S, *(e.time_s + 0.01 for e in sc.events)])
    over = {"run.duration_s": min(sc.run.duration_s, end)}
    if sc.kind == "mission":
        over["flight.settle_s"] = 0.02
    return over


#: Shipped scenarios whose force path exceeds its bound, and why (a finding, kept as one: the
#: test fails when it stops being true).
FORCE_PATH_EXCEEDED = {
    # [AL]'s option A with load-cell feedback loses stability (a limit cycle at 219 Hz growing
    # to 25 kN): the load pin opens by 7.7 um, 3 % of the load cell's deflection at the peak
    # force, before the supervisor trips
    "ema-option-a-loadcell": ("load_pin_violation_m",),
    # the 10 mm DUT step with the 2.5 L containers: the load pin opens by 3.36e-7 m at the step
    # against the bound's 3.32e-7 (1.01 of it; 0.98 before issue 17 re-designed the gain to
    # 1.38e-4): the transient of the load cell's damping, which MuJoCo's implicitfast integrates
    # after the constraint solve (measured by
    # test_the_load_pin_opens_with_the_load_cells_implicit_damping)
    "ema-dut-step-volumes": ("load_pin_violation_m",),
}


@pytest.mark.parametrize("name", sorted(list_scenarios()))
def test_shipped_scenario_residuals_within_their_bounds(name, tmp_path):
    out = create_experiment(load_scenario(name, _short(name))).run(tmp_path / "r")
    s = out.summary
    assert s["status"] in ("completed", "tripped"), s["message"]
    cons = consistency_of(out)
    failed = [f"{part}.{k}" for parts in cons["stations"].values() for part, c in parts.items()
              for k, v in c.items() if not v["ok"]]  # fmt: skip
    known = [f"force_path.{k}" for k in FORCE_PATH_EXCEEDED.get(name, ())]
    assert failed == known, cons["failed"]
    assert ("consistency warning" in s["message"]) == bool(known)
    n = sum(len(c) for parts in cons["stations"].values() for c in parts.values())
    assert n >= 2  # every kind books something
    # the record travels with the results file too
    assert consistency_of(out.results)["stations"] == cons["stations"]


def test_in_loop_mass_residual_is_the_one_the_channels_give(tmp_path):
    """cylinder-open-loop logs every step: the chamber-A balance computed from the channels
    (as in test_balances.py) and the kernel's accumulated one agree."""
    from twin.hydraulics.circuit import CircuitParams
    from twin.hydraulics.oil import oil_density

    out = create_experiment(load_scenario("cylinder-open-loop", {"run.duration_s": 0.2})).run(
        tmp_path / "r"
    )
    r = out.results
    p = CircuitParams()
    dt = r.time[1] - r.time[0]
    q = (r["load_cylinder.q_a"] - r["load_cylinder.q_leak_int"] - r["load_cylinder.q_cross_relief"]
         - r["load_cylinder.q_relief_a"] - r["load_cylinder.q_bypass_a"])  # fmt: skip
    rho = oil_density(r["load_cylinder.p_a"], p.oil.density_kg_m3, p.oil.bulk_modulus_pa,
                      p.oil.atmospheric_pressure_pa)  # fmt: skip
    mass = rho * r["load_cylinder.vol_a"]
    by_hand = np.max(np.abs(mass[1:] - mass[0] - np.cumsum(rho[1:] * q[1:] * dt)))
    c = consistency_of(out)["stations"]["load_cylinder"]["load_circuit"]["oil_mass_a_kg"]
    exchanged = np.sum(np.abs(rho[1:] * q[1:])) * dt
    # the last step is booked in the kernel but its row is never logged (the row of t_k is
    # written before step k): the two differ by at most that step's residual
    assert c["scale"] == pytest.approx(exchanged, rel=1e-3)
    print(f"in-loop {c['value']:.6g} kg, by hand {by_hand:.6g} kg, exchanged {exchanged:.6g} kg")
    assert abs(c["value"] - by_hand) <= 1e-3 * by_hand
    assert c["value"] < 1e-6 * exchanged


class _Leaking:
    """Takes oil out of chamber A after the first chunk by lowering its pressure: oil lost
    that no flow books."""

    def __init__(self, exp, dp_pa):
        self.exp, self.dp, self.done = exp, dp_pa, False
        self.after = exp.after_chunk
        exp.after_chunk = self

    def __call__(self, rows):
        self.after(rows)
        if not self.done:
            self.exp.pk.hs[0, HS_PA] -= self.dp
            self.done = True


LEAK = {"run.duration_s": 0.2, "run.chunk_s": 0.05}


def _leaking_run(tmp_path, over=None, dp_pa=20e5):
    exp = create_experiment(load_scenario("cylinder-open-loop", {**LEAK, **(over or {})}))
    _Leaking(exp, dp_pa)
    return exp.run(tmp_path / "leak")


def test_an_unbooked_leak_breaks_the_mass_balance_with_a_warning(tmp_path):
    out = _leaking_run(tmp_path)
    s = out.summary
    assert s["status"] == "completed"  # a warning, not a failure
    assert (
        "consistency warning: station 'load_cylinder' load circuit: oil_mass_a_kg" in (s["message"])
    )
    cons = s["consistency"]
    assert not cons["ok"] and not cons["strict"]
    a = cons["stations"]["load_cylinder"]["load_circuit"]["oil_mass_a_kg"]
    b = cons["stations"]["load_cylinder"]["load_circuit"]["oil_mass_b_kg"]
    assert not a["ok"] and b["ok"]  # chamber A only
    # the oil taken: rho V dp / beta (to the first order in dp / beta), V at the chunk's end
    from twin.hydraulics.circuit import CircuitParams

    oil = CircuitParams().oil
    r = out.results
    vol = float(np.interp(LEAK["run.chunk_s"], r.time, r["load_cylinder.vol_a"]))
    taken = oil.density_kg_m3 * vol * 20e5 / oil.bulk_modulus_pa
    assert a["value"] == pytest.approx(taken, rel=0.02)
    with pytest.raises(ConsistencyError, match=r"station 'load_cylinder' load circuit: "
                       r"oil_mass_a_kg = [0-9.e-]+ beyond its bound <= [0-9.e-]+"):  # fmt: skip
        assert_mass_balance(out)


def test_strict_consistency_fails_the_run(tmp_path):
    out = _leaking_run(tmp_path, {"run.strict_consistency": True})
    s = out.summary
    assert s["status"] == "failed"
    assert s["message"].startswith("consistency check failed: station 'load_cylinder'")
    assert s["consistency"]["strict"]


def test_a_step_too_large_for_the_force_path_is_flagged(tmp_path):
    """At 0.2 ms the pins' time constant (solref 0.2 ms, held at two steps by MuJoCo) doubles
    and the load-cell spring rings at omega dt = 1.6: the load pin opens beyond what the 1 %
    compliance share allows."""
    dt = 2e-4
    over = {"run.duration_s": 0.03, "run.physics_dt_s": dt, "run.control_dt_s": dt,
            "run.log_rate_hz": 1 / dt}  # fmt: skip
    out = create_experiment(load_scenario("ema-locked-step", over)).run(tmp_path / "r")
    s = out.summary
    pin = s["consistency"]["stations"]["ema"]["force_path"]["load_pin_violation_m"]
    assert not pin["ok"]
    # the bound is the compliance the load cell leaves the pins at the peak force
    k_lc = 1e8
    assert pin["bound"] == pytest.approx((1 / MIN_LOAD_CELL_SHARE - 1) * pin["scale"], rel=1e-9)
    assert pin["scale"] * k_lc > 1e3  # a real load went through the path
    with pytest.raises(ConsistencyError, match="station 'ema' force path: load_pin_violation_m"):
        assert_force_path(out)
    # the same scenario at its own step holds
    ok = create_experiment(load_scenario("ema-locked-step", {"run.duration_s": 0.03})).run(
        tmp_path / "ok"
    )
    assert_force_path(ok)


def test_twin_check_fails_on_the_unbooked_leak_with_one_line(tmp_path, capsys):
    from twin.cli import main

    out = _leaking_run(tmp_path)
    assert main(["check", str(out.out_dir)]) == 1
    cap = capsys.readouterr()
    assert "load_circuit  oil_mass_a_kg" in cap.out and "NO" in cap.out
    err = cap.err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("check failed: station 'load_cylinder' load circuit: oil_mass_a_kg")
    ok = create_experiment(load_scenario("cylinder-open-loop", LEAK)).run(tmp_path / "ok")
    assert main(["check", str(ok.out_dir)]) == 0


def test_convergence_with_the_step(tmp_path, capsys):
    """The rod travel of the open-loop cylinder (0.05 s) changes by 1e-3 of itself at half the
    step (measured 9.9e-4: first order, the travel is 0.29 mm at its start-up); 1 % holds, a
    bound far below fails with the metric's values."""
    from twin.cli import main
    from twin.testing import assert_converges

    over = {"run.duration_s": 0.05}
    assert_converges("cylinder-open-loop", "rod_travel_m", rtol=1e-2, overrides=over)
    with pytest.raises(ConsistencyError, match=r"metric rod_travel_m = [0-9.e-]+ at 0.0001 s, "
                       r"[0-9.e-]+ at 5e-05 s: change [0-9.e-]+ beyond its bound"):  # fmt: skip
        assert_converges("cylinder-open-loop", "rod_travel_m", rtol=1e-9, overrides=over)
    run = create_experiment(load_scenario("cylinder-open-loop", over)).run(tmp_path / "r")
    assert main(["check", str(run.out_dir), "--convergence", "--metric", "rod_travel_m",
                 "--rtol", "1e-9"]) == 1  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "metric rod_travel_m changed by" in err[0]


def test_the_load_pin_opens_with_the_load_cells_implicit_damping(tmp_path):
    """What opens the load pin in transients (the force-path residual closest to its bound):
    MuJoCo's implicitfast integrates the load cell's damping after the constraint solve, which
    leaves the pin a velocity defect that the soft constraint closes over its time constant.
    Measured on ema-locked-step: 7.5e-7 m at damping ratio 0.2 (the rig's), 2.0e-7 m at 0.05,
    1.2e-8 m undamped (the soft pin's static compliance, about 1e-12 m/N, at the 10 kN step)."""
    pins = {}
    for zeta in (0.2, 0.0):
        over = {"mechanics.load_cell_damping_ratio": zeta}
        out = create_experiment(load_scenario("ema-locked-step", over)).run(tmp_path / str(zeta))
        pins[zeta] = consistency_of(out)["stations"]["ema"]["force_path"]["load_pin_violation_m"]
    assert pins[0.2]["ok"] and pins[0.0]["ok"]
    assert pins[0.0]["value"] < 0.05 * pins[0.2]["value"]
    assert pins[0.0]["value"] < 2e-12 * pins[0.0]["scale"] * 1e8  # 2e-12 m/N at the peak force
