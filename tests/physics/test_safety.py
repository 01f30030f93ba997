"""Rig supervisor and fault injection (issue 9, SPEC 2.1, [AL] 3.3).

One test per injected fault of the catalogue (:mod:`twin.analysis.faults`): the supervisor
trips for the expected cause within the case's delay, and the force on the actuator under test
stays below its limit. Then latching and reset, the E-stop on a five-station mission, the
by-pass switching and the cross-port force limiter, and event validation.
"""

import numpy as np
import pytest

import twin
from twin.analysis.faults import FAULT_CASES, FAULT_TIME_S, run_fault_case
from twin.core.errors import ScenarioError
from twin.hydraulics.circuit import CircuitParams, initial_state, run_circuit
from twin.hydraulics.params import BypassValveParams, CylinderParams
from twin.hydraulics.slots import HD_QA, HD_QCP, HD_QINT, HD_QS, HS_BPO, HS_PA, HS_PB

DT = 1.0e-4


@pytest.mark.parametrize("case", FAULT_CASES, ids=[c.name for c in FAULT_CASES])
def test_fault_is_caught_and_the_dut_stays_below_its_limit(case, tmp_path):
    row = run_fault_case(case, supervisor=True, out_dir=tmp_path)
    assert row["peak_dut_force_n"] < row["dut_force_limit_n"], row
    if case.cause is None:
        assert row["status"] == "completed", row["message"]
        return
    assert row["status"] == "tripped", row["message"]
    assert row["cause"].split(" ")[0] == case.cause, row
    assert 0.0 <= row["trip_delay_s"] <= case.max_delay_s, row
    # after the trip the by-pass opens and the load comes off
    res = twin.load_results(tmp_path)
    st = str(res.attrs["stations"])
    t_trip = FAULT_TIME_S + row["trip_delay_s"]
    after = res.time > t_trip + 0.03
    assert np.all(res[f"{st}.bypass_opening"][after] == 1.0)
    assert np.all(res[f"{st}.safety_cause"][after] > 0)
    assert np.max(np.abs(res[f"{st}.dut_load"][after])) < 0.1 * row["dut_force_limit_n"]


def test_load_cell_drop_out_without_the_supervisor_loads_the_dut_to_the_limiter(tmp_path):
    """Why the supervisor matters: with it off, the loop chases the 0 N reading until the
    cross-port relief (the passive limiter, 32 kN) holds the force; with it on, its
    sensor-disagreement trip takes the load off before the force reaches its own DUT-force trip
    level (measured 24.6 kN against 32.6 kN without)."""
    from twin.safety.supervisor import SafetyParams

    on = run_fault_case(FAULT_CASES[0], supervisor=True, out_dir=tmp_path / "on")
    off = run_fault_case(FAULT_CASES[0], supervisor=False, out_dir=tmp_path / "off")
    assert off["cause"] == ""
    assert off["peak_dut_force_n"] > 31.0e3
    assert on["cause"] == "sensor_disagreement"
    assert on["peak_dut_force_n"] < SafetyParams().dut_force_trip_n


def _reset_run(tmp_path, events, duration=0.2):
    over = {"events": events, "run.duration_s": duration,
            "reference.times_s": [0.0, 0.01], "reference.force_n": [0.0, 10.0e3]}  # fmt: skip
    return twin.run("ema-safety", over, tmp_path)


def test_trip_latches_until_reset_and_the_force_comes_back(tmp_path):
    out = _reset_run(tmp_path, [{"kind": "estop", "time_s": 0.05},
                                {"kind": "reset", "time_s": 0.12}])  # fmt: skip
    s = out.summary
    assert s["status"] == "tripped"
    assert [e["event"] for e in s["trips"]] == ["trip", "reset"]
    assert s["trips"][0]["cause"] == "estop"
    assert s["trips"][0]["time_s"] == pytest.approx(0.05, abs=1e-12)
    assert s["trips"][1]["time_s"] == pytest.approx(0.12, abs=1e-12)
    r = out.results
    t, cause, f = r.time, r["ema.safety_cause"], r["ema.force_meas"]
    assert np.all(cause[(t >= 0.05) & (t < 0.12)] == 1)  # latched: estop
    assert np.all(cause[t >= 0.12] == 0)
    assert np.max(np.abs(f[(t > 0.09) & (t < 0.12)])) < 1.0e3  # load off
    # re-armed, the loop holds 10 kN again, with its static error (the valve's null bias and
    # leakage held by a P loop, twin.hydraulics.steady)
    from twin.config import load_scenario
    from twin.hydraulics.steady import locked_steady_state_error

    sc = load_scenario("ema-safety")
    held = 10.0e3 - locked_steady_state_error(sc.hydraulics, sc.controller.proportional_gain_1_n,
                                              10.0e3)  # fmt: skip
    assert abs(f[-1] - held) < 0.02 * 10.0e3


def test_reset_with_the_fault_still_present_trips_again(tmp_path):
    out = _reset_run(tmp_path, [{"kind": "sensor_nan", "sensor": "load_cell", "time_s": 0.05},
                                {"kind": "reset", "time_s": 0.1}])  # fmt: skip
    log = out.summary["trips"]
    assert [(e["event"], e["cause"]) for e in log] == [
        ("trip", "sensor_nan"),
        ("reset", "reset"),
        ("trip", "sensor_nan"),
    ]
    assert log[2]["time_s"] == pytest.approx(0.1, abs=1.5 * DT)
    assert np.max(np.abs(out.results["ema.dut_load"])) < 40.0e3


@pytest.mark.slow
def test_estop_trips_every_station_of_the_mission(tmp_path):
    out = twin.run("mission-roll-pitch", {"run.duration_s": 0.6,
                                          "events": [{"kind": "estop", "time_s": 0.5}]},
                   tmp_path)  # fmt: skip
    s = out.summary
    assert s["status"] == "tripped"
    trips = [e for e in s["trips"] if e["event"] == "trip"]
    assert sorted(e["station"] for e in trips) == sorted(("ihl", "ihr", "ohl", "ohr", "rud"))
    assert all(e["cause"] == "estop" and e["time_s"] == pytest.approx(0.5) for e in trips)


def test_supervisor_is_deterministic(tmp_path):
    a = run_fault_case(FAULT_CASES[2], out_dir=tmp_path / "a")
    b = run_fault_case(FAULT_CASES[2], out_dir=tmp_path / "b")
    ra, rb = twin.load_results(tmp_path / "a"), twin.load_results(tmp_path / "b")
    assert a["trip_delay_s"] == b["trip_delay_s"]
    for k in ("ema.force_meas", "ema.p_a", "ema.safety_cause"):
        assert np.array_equal(ra[k], rb[k])


# ---- hydraulic parts of the safety chain ------------------------------------------------------
def test_bypass_opens_linearly_over_its_switching_time():
    """De-energised at step 0: the opening reaches k dt / T_sw after step k, then 1; the servo
    valve's supply flow falls with 1 - b."""
    p = CircuitParams(bypass=BypassValveParams(switching_time_s=0.01))
    n = 300
    s, d = run_circuit(p, DT, np.full(n, 0.5), np.zeros(n), np.zeros(n),
                       energised=np.zeros(n), initial=initial_state(p, 50e5))  # fmt: skip
    k = np.arange(1, n + 1)
    assert np.allclose(s[:, HS_BPO], np.minimum(1.0, k * DT / 0.01), rtol=0, atol=1e-12)
    assert np.all(d[100:, HD_QS] == 0.0)
    assert d[10, HD_QS] != 0.0


def test_cross_port_relief_limits_the_load_pressure():
    """Valve hard-over against a locked rod: the load pressure settles just above the
    cross-port cracking pressure, where the relief passes the valve's flow (mass balance of
    chamber A at rest: q_A = q_leak + q_relief)."""
    pcp = 185.0e5
    cyl = CylinderParams(cross_port_relief_pa=pcp)
    p = CircuitParams(cylinder=cyl)
    n = 3000
    s, d = run_circuit(p, DT, np.ones(n), np.zeros(n), np.zeros(n))
    dp = s[-1, HS_PA] - s[-1, HS_PB]
    qa = d[-1, HD_QA]
    assert qa > 0
    assert qa == pytest.approx(d[-1, HD_QINT] + d[-1, HD_QCP], rel=1e-6)
    over = dp - pcp
    assert over == pytest.approx(d[-1, HD_QCP] / cyl.cross_port_relief_conductance_m3_s_pa,
                                 rel=1e-9)  # fmt: skip
    assert 0.0 < over < 10.0e5


# ---- event validation -------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("event", "match"),
    [
        ({"kind": "meteor", "time_s": 0.1}, "events\\[0\\].kind"),
        ({"kind": "load_cell_bias", "time_s": 0.1}, "events\\[0\\].bias_n.*must be set"),
        ({"kind": "estop", "time_s": 0.1, "bias_n": 5.0}, "bias_n.*does not apply"),
        (
            {"kind": "hose_burst", "time_s": 0.1, "chamber": "c", "orifice_diameter_m": 1e-3},
            "chamber",
        ),
        ({"kind": "spool_hardover", "time_s": 0.1, "direction": 0.5}, "direction"),
        ({"kind": "estop", "time_s": -1.0}, "time_s"),
        ({"kind": "estop", "time_s": 0.1, "station": "nowhere"}, "events\\[0\\].station"),
        ({"kind": "sensor_nan", "time_s": 0.1, "sensor": "dut_position"}, "sensor"),
        ({"kind": "estop", "time_s": 0.1, "speed": 3}, "unknown key events\\[0\\].speed"),
    ],
)
def test_bad_events_are_named(event, match, tmp_path):
    with pytest.raises(ScenarioError, match=match):
        twin.run("ema-safety", {"events": [event]}, tmp_path)


def test_multi_station_fault_must_name_its_station(tmp_path):
    with pytest.raises(ScenarioError, match=r"events\[0\]\.station: must name one of ihl"):
        twin.run("mission-roll-pitch", {"events": [{"kind": "spool_stuck", "time_s": 0.1}]},
                 tmp_path)  # fmt: skip


def test_bad_safety_limits_are_named():
    with pytest.raises(ScenarioError, match=r"safety\.dut_position_min_m"):
        twin.load_scenario("ema-safety", {"safety.dut_position_min_m": 0.05})
    with pytest.raises(ScenarioError, match=r"safety\.supply_pressure_min_fraction"):
        twin.load_scenario("ema-safety", {"safety.supply_pressure_min_fraction": 1.5})


def test_dut_driven_beyond_its_position_limit_trips(tmp_path):
    """The EMA commanded to 48 mm (inside its 50 mm stroke, beyond the 45 mm limit): the trip
    comes when the measured position crosses 45 mm, and the DUT is then unloaded."""
    out = twin.run("ema-dut-step-ff", {"dut.command.position_m": [0.0, 0.048],
                                       "run.duration_s": 0.4}, tmp_path)  # fmt: skip
    s = out.summary
    assert s["status"] == "tripped", s["message"]
    first = s["trips"][0]
    assert (first["cause"], first["sensor"]) == ("dut_position", "dut_position")
    assert first["value"] > 0.045 and first["limit"] == 0.045
    r = out.results
    k = np.searchsorted(r.time, first["time_s"])
    assert r["ema.dut_x_meas"][k - 1] <= 0.045 < r["ema.dut_x_meas"][k]


@pytest.mark.parametrize(("switching_s", "limiter_pa", "overloaded"), [
    (0.0, 0.0, False),     # an instantaneous by-pass alone would do
    (0.01, 0.0, True),     # the 10 ms by-pass alone does not: the force runs on while it opens
    (0.01, 165.0e5, False),  # the cross-port limiter holds it
])  # fmt: skip
def test_hard_over_needs_the_force_limiter_behind_a_real_bypass(
    tmp_path, switching_s, limiter_pa, overloaded
):
    """Why the stations carry cross-port relief valves: a hard-over against the locked DUT
    raises the force by about 17 kN/ms; the supervisor trips at 30 kN within 2 ms, but a by-pass
    that takes 10 ms to open lets the force reach 53 kN (measured) without the limiter."""
    import dataclasses

    case = next(c for c in FAULT_CASES if c.name == "servo-valve hard-over")
    case = dataclasses.replace(case, overrides={
        "hydraulics.bypass.switching_time_s": switching_s,
        "hydraulics.cylinder.cross_port_relief_pa": limiter_pa,
    })  # fmt: skip
    row = run_fault_case(case, out_dir=tmp_path)
    assert row["cause"] == "force_limit" and row["trip_delay_s"] <= 0.0025
    assert (row["peak_dut_force_n"] > row["dut_force_limit_n"]) == overloaded, row


def test_results_file_carries_the_status_and_trip_log(tmp_path):
    import json

    out = twin.run("ema-safety", {}, tmp_path)
    attrs = twin.load_results(tmp_path).attrs
    assert attrs["status"] == "tripped"
    assert json.loads(attrs["trips"]) == out.summary["trips"]
    # and, streamed as they happen, trips.jsonl (what survives a SIGKILL)
    lines = (tmp_path / "trips.jsonl").read_text().splitlines()
    assert [json.loads(x) for x in lines] == out.summary["trips"]


def test_trips_fall_on_control_ticks_and_converge_with_the_physics_step(tmp_path):
    """Physics at 50 us, controller and supervisor at 10 kHz: the trip falls on a control
    tick, and the drop-out's trip delay and peak DUT force move by less than one control tick
    and 2 % from the 0.1 ms run."""
    import dataclasses

    case = FAULT_CASES[0]
    coarse = run_fault_case(case, out_dir=tmp_path / "coarse")
    fine_case = dataclasses.replace(case, overrides={"run.physics_dt_s": 5.0e-5})
    fine = run_fault_case(fine_case, out_dir=tmp_path / "fine")
    t_trip = FAULT_TIME_S + fine["trip_delay_s"]
    assert t_trip / 1.0e-4 == pytest.approx(round(t_trip / 1.0e-4), abs=1e-6)
    assert abs(fine["trip_delay_s"] - coarse["trip_delay_s"]) <= 1.0e-4 + 1e-12
    assert fine["peak_dut_force_n"] == pytest.approx(coarse["peak_dut_force_n"], rel=0.02)


def test_oil_balance_estimate_equals_the_injected_leak(tmp_path):
    """The supervisor's oil balance (P - T flow less the chambers' compression, from the rig's
    pressure sensors) recovers the hose-burst flow: equal to the true leak passed through the
    same 10 ms low-pass within 1 % from 5 ms after the burst (before that the pressure
    sensors' 1 kHz lag shows: 2.3 % at 2 ms), to the leak itself within 0.5 %
    once settled, and zero before the burst."""
    over = {"events": [{"kind": "hose_burst", "time_s": 0.07, "chamber": "a",
                        "orifice_diameter_m": 0.004}],
            "safety.leak_flow_trip_m3_s": 1.0,  # monitor blind: watch the estimate
            "reference.times_s": [0.0, 0.01], "reference.force_n": [0.0, 10.0e3]}  # fmt: skip
    r = twin.run("ema-safety", over, tmp_path).results
    t = r.time
    est, true = r["ema.q_leak_est"], r["ema.q_leak_ext"]
    assert np.max(np.abs(est[t < 0.07])) < 1e-7  # 0.006 L/min: no leak, no estimate
    alpha = 1.0 - np.exp(-DT / 0.01)
    lp = np.zeros_like(true)
    for k in range(1, len(true)):
        lp[k] = lp[k - 1] + alpha * (true[k] - lp[k - 1])
    sel = t > 0.075
    assert np.all(np.abs(est[sel] - lp[sel]) < 0.01 * lp[sel])
    late = t > 0.15
    assert true[late].min() > 2.0e-4  # 12 L/min lost
    assert np.all(np.abs(est[late] - true[late]) < 0.005 * true[late])
