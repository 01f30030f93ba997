"""Control-loader supervisor and fault injection ([CL], SPEC 3; twin/rig/loader_safety.py).

One test per injected fault of the loader's catalogue (:mod:`twin.analysis.faults`): the
supervisor trips for the expected cause within the case's delay, the motor torque is zero from
the trip on and the stick stays inside its hard stops. Then latching and reset, a persisting
fault that re-trips, determinism, the trip log's shape, and event validation.
"""

import json

import numpy as np
import pytest

import twin
from twin.analysis.faults import LOADER_FAULT_CASES, LOADER_FAULT_TIME_S, run_loader_fault_case
from twin.core.errors import ScenarioError

DT = 1.0e-4
STOP_RAD = 0.35  # twin/mjcf/stick/stick.xml


@pytest.mark.parametrize("case", LOADER_FAULT_CASES, ids=[c.name for c in LOADER_FAULT_CASES])
def test_loader_fault_is_caught_and_the_motor_goes_quiet(case, tmp_path):
    row = run_loader_fault_case(case, supervisor=True, out_dir=tmp_path)
    assert row["peak_stick_angle_rad"] < STOP_RAD, row
    if case.cause is None:
        assert row["status"] == "completed", row["message"]
        return
    assert row["status"] == "tripped", row["message"]
    assert row["cause"].split(" ")[0] == case.cause, row
    assert 0.0 <= row["trip_delay_s"] <= case.max_delay_s, row
    # from the trip tick on the power stage is off: exactly no motor torque, latched
    assert row["peak_motor_torque_after_trip_n_m"] == 0.0, row
    res = twin.load_results(tmp_path)
    after = res.time >= LOADER_FAULT_TIME_S + row["trip_delay_s"]
    assert np.all(res["stick.current"][after] == 0.0)
    assert np.all(res["stick.safety_cause"][after] > 0)
    assert np.all(res["stick.safety_cause"][res.time < LOADER_FAULT_TIME_S] == 0)


def test_motor_runaway_without_the_supervisor_drives_the_stick_into_its_stop(tmp_path):
    """Why the loader needs the chain: the same runaway, unsupervised, ends on the hard stop."""
    off = run_loader_fault_case(LOADER_FAULT_CASES[0], supervisor=False, out_dir=tmp_path)
    assert off["cause"] == ""
    assert off["peak_stick_angle_rad"] >= STOP_RAD


def _run(tmp_path, events, **over):
    return twin.run("stick-safety", {"events": events, **over}, tmp_path)


def test_trip_latches_until_reset_and_the_loader_follows_again(tmp_path):
    out = _run(tmp_path, [{"kind": "estop", "time_s": 0.3}, {"kind": "reset", "time_s": 0.5}])
    s = out.summary
    assert s["status"] == "tripped"
    assert [(e["event"], e["cause"]) for e in s["trips"]] == [("trip", "estop"),
                                                              ("reset", "reset")]  # fmt: skip
    assert s["trips"][0]["time_s"] == pytest.approx(0.3, abs=1e-12)
    assert s["trips"][1]["time_s"] == pytest.approx(0.5, abs=1e-12)
    r = out.results
    t, cause, i = r.time, r["stick.safety_cause"], r["stick.current"]
    assert np.all(cause[(t >= 0.3) & (t < 0.5)] == 1)  # latched: estop
    assert np.all(i[(t >= 0.3) & (t < 0.5)] == 0.0)
    assert np.all(cause[t >= 0.5] == 0)
    # re-armed, the motor works again and the stick follows the model back after the push
    assert np.max(np.abs(i[t > 0.5])) > 0.5
    err = r["stick.theta"] - r["stick.theta_model"]
    assert np.max(np.abs(err[t > 1.0])) < 2e-3


def test_reset_with_the_fault_still_present_trips_again(tmp_path):
    out = _run(tmp_path, [{"kind": "sensor_nan", "sensor": "lvdt", "time_s": 0.3},
                          {"kind": "reset", "time_s": 0.4}])  # fmt: skip
    log = out.summary["trips"]
    assert [(e["event"], e["cause"]) for e in log] == [
        ("trip", "sensor_nan"),
        ("reset", "reset"),
        ("trip", "sensor_nan"),
    ]
    assert log[2]["time_s"] == pytest.approx(0.4, abs=1.5 * DT)
    assert np.max(np.abs(out.results["stick.current"][out.results.time >= 0.3])) == 0.0


def test_trip_log_has_the_air_load_shape_plus_pilot_force_and_angle(tmp_path):
    out = _run(tmp_path, [{"kind": "lvdt_failure", "time_s": 0.5}])
    e = out.summary["trips"][0]
    assert set(e) >= {"event", "time_s", "station", "cause", "sensor", "value", "limit"}
    assert e["station"] == "stick" and e["sensor"] == "lvdt"
    assert e["value"] == pytest.approx(-1.25 * 0.40)  # the rail
    assert e["limit"] == pytest.approx(0.40)
    assert e["pilot_force_n"] == pytest.approx(10.0)
    r = out.results
    k = int(np.flatnonzero(r.time >= 0.5)[0])
    assert e["stick_angle_rad"] == pytest.approx(r["stick.theta"][k], abs=1e-4)
    assert json.loads(twin.load_results(tmp_path).attrs["trips"]) == out.summary["trips"]
    assert twin.load_results(tmp_path).attrs["status"] == "tripped"
    lines = (tmp_path / "trips.jsonl").read_text().splitlines()  # streamed as they happen
    assert [json.loads(x) for x in lines] == out.summary["trips"]
    # metrics judge what came before the trip
    assert out.summary["metrics_until_s"] == pytest.approx(0.5)


def test_loader_supervisor_is_deterministic(tmp_path):
    over = {"stick_sensors.force_noise_std_n": 1.0, "stick_sensors.lvdt_noise_std_rad": 1e-3}
    a = _run(tmp_path / "a", [{"kind": "lvdt_stuck", "time_s": 0.5}], **over)
    b = _run(tmp_path / "b", [{"kind": "lvdt_stuck", "time_s": 0.5}], **over)
    assert a.summary["trips"] == b.summary["trips"]
    for k in ("stick.theta", "stick.current", "stick.safety_cause", "stick.theta_meas"):
        assert np.array_equal(a.results[k], b.results[k])


def test_encoder_reads_the_stick_through_the_gear_ratio(tmp_path):
    """The supervisor's independent angle: the motor encoder over the gear ratio N = 20,
    4096 counts per motor revolution: within half a count (38 urad) of the stick angle."""
    r = _run(tmp_path, [])
    q = 2 * np.pi / 4096 / 20
    err = np.abs(r.results["stick.theta_encoder"] - r.results["stick.theta"])
    assert np.max(err) <= 0.5 * q + 1e-12
    assert r.summary["status"] == "completed"


def test_nan_without_the_supervisor_is_reported_not_ignored(tmp_path):
    out = _run(tmp_path, [{"kind": "sensor_nan", "sensor": "grip_force", "time_s": 0.5}],
               **{"loader_safety.enabled": False})  # fmt: skip
    assert out.summary["status"] == "diverged"
    assert "non-finite" in out.summary["message"]


@pytest.mark.parametrize(
    ("over", "match"),
    [
        ({"events": [{"kind": "hose_burst", "time_s": 0.1, "chamber": "a",
                      "orifice_diameter_m": 0.004}]},
         r"events\[0\]\.kind = 'hose_burst': an air-load station event"),
        ({"events": [{"kind": "motor_runaway", "time_s": 0.1}]},
         r"events\[0\]\.direction = 0\.0: must be set for kind = 'motor_runaway'"),
        ({"events": [{"kind": "motor_runaway", "time_s": 0.1, "direction": 0.5}]},
         r"events\[0\]\.direction = 0\.5: must be \+1 or -1"),
        ({"events": [{"kind": "estop", "time_s": 0.1}, {"kind": "sensor_nan", "time_s": 0.2,
                                                       "sensor": "load_cell"}]},
         r"events\[1\]\.sensor = 'load_cell': must be one of \['grip_force', 'lvdt'\]"),
        ({"events": [{"kind": "lvdt_stuck", "time_s": 0.1, "bias_n": 3.0}]},
         r"events\[0\]\.bias_n = 3\.0 N: does not apply to kind = 'lvdt_stuck'"),
        ({"events": [{"kind": "reset", "time_s": -1.0}]}, r"events\[0\]\.time_s = -1\.0 s"),
        ({"safety.enabled": False}, r"safety\.enabled = False: not used by the stick .*read by "
         r"ema_station, sha_station, load_cylinder"),
        ({"loader_safety.stick_angle_limit_rad": 0.4},
         r"loader_safety\.stick_angle_limit_rad = 0\.4 rad"),
    ],
)  # fmt: skip
def test_loader_events_and_limits_are_validated(over, match):
    with pytest.raises(ScenarioError, match=match):
        twin.load_scenario("stick-safety", over)


def test_loader_kinds_are_refused_on_air_load_scenarios():
    with pytest.raises(ScenarioError, match=r"events\[0\]\.kind = 'lvdt_stuck': a control-loader"):
        twin.load_scenario("ema-safety", {"events": [{"kind": "lvdt_stuck", "time_s": 0.1}]})
    with pytest.raises(
        ScenarioError,
        match=r"loader_safety\.enabled = False: not used by the "
        r"ema_station .*read by stick",
    ):
        twin.load_scenario("ema-safety", {"loader_safety.enabled": False})
