"""Fuzz test of the scenario input path (issue 9, input hardening): random and malformed TOML,
wrong types and values in every field of the shipped scenarios. The only acceptable outcomes are
a valid scenario or a :class:`ScenarioError` / :class:`ParameterError` with a message: never
another exception (a traceback for the user) and never a hang (hypothesis' deadline, 20 s
per example)."""

from __future__ import annotations

import copy
import math
import tomllib
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from twin.analysis.faults import FAULT_CASES
from twin.config import list_scenarios, load_scenario, scenario_from_dict
from twin.core.errors import ParameterError, ScenarioError
from twin.safety.events import KIND_NAMES as EVENT_KINDS

# a hang fails the example; validation takes milliseconds, the margin is for a loaded CI machine
DEADLINE = timedelta(seconds=20)
SCENARIOS = list_scenarios()
BASE = {name: tomllib.loads(p.read_text()) for name, p in sorted(SCENARIOS.items())}

# every kind of TOML value, including the awkward ones
LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.floats(allow_nan=True), max_size=4),
    st.lists(st.text(max_size=4), max_size=3),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=3),
)


def _leaf_paths(d: dict[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out: list[tuple[str, ...]] = []
    for k, v in d.items():
        out.append((*prefix, k))
        if isinstance(v, dict):
            out.extend(_leaf_paths(v, (*prefix, k)))
    return out


def _expect_clean(fn, *args) -> None:
    try:
        fn(*args)
    except (ScenarioError, ParameterError) as e:
        msg = str(e)
        assert msg and "Traceback" not in msg
        assert len(msg) < 4000


@st.composite
def mutated(draw) -> dict[str, Any]:
    name = draw(st.sampled_from(sorted(BASE)))
    data = copy.deepcopy(BASE[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = _leaf_paths(data)
        path = draw(st.sampled_from(paths))
        parent = data
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "delete", "unknown", "scale"]))
        if action == "replace":
            parent[path[-1]] = draw(LEAVES)
        elif action == "delete":
            del parent[path[-1]]
        elif action == "unknown":
            parent[draw(st.text(min_size=1, max_size=8))] = draw(LEAVES)
        elif isinstance(parent[path[-1]], int | float) and not isinstance(parent[path[-1]], bool):
            factor = draw(st.sampled_from([-1.0, 0.0, 1e-9, 1e9, math.inf, math.nan]))
            parent[path[-1]] = parent[path[-1]] * factor
    return data


@settings(max_examples=400, deadline=DEADLINE, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(mutated())
def test_mutated_scenarios_give_clear_errors(data):
    _expect_clean(scenario_from_dict, data)


@settings(max_examples=300, deadline=DEADLINE, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(st.one_of(st.text(max_size=300), st.binary(max_size=300).map(lambda b: b.decode("latin-1"))))
def test_random_text_as_a_scenario_file(tmp_path_factory, text):
    p = Path(tmp_path_factory.mktemp("fuzz")) / "s.toml"
    p.write_text(text, encoding="utf-8", errors="surrogateescape")
    _expect_clean(load_scenario, p)


@settings(max_examples=200, deadline=DEADLINE, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(
    st.sampled_from(sorted(SCENARIOS)),
    st.sampled_from(sorted({".".join(p) for d in BASE.values() for p in _leaf_paths(d)})),
    LEAVES,
)
def test_overrides_with_wrong_values(name, key, value):
    _expect_clean(load_scenario, name, {key: value})


@pytest.mark.parametrize("text", [
    "name = 'x'\nstation = 'ema_station'\nkind = 'locked_step'\n[run]\nduration_s = '1 s'\n",
    "name = 'x'\nstation = 'ema_station'\nkind = 'locked_step'\n[run]\nduration_s = -1.0\n",
    "name = 'x'\nstation = 'ema_station'\nkind = 'locked_step'\n[run]\nduraton_s = 1.0\n",
    "name = 'x'\nstation = 'nope'\nkind = 'locked_step'\n",
    "name = 'x'\nstation = 'ema_station'\nkind = 'locked_step'\nrun = 3\n",
    "[[[",
])  # fmt: skip
def test_typical_mistakes_are_named(tmp_path, text):
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises((ScenarioError, ParameterError)) as e:
        load_scenario(p)
    msg = str(e.value)
    assert any(w in msg for w in ("duration_s", "duraton_s", "station", "run", "TOML")), msg


def _numeric_leaves(d: dict[str, Any]):
    for p in _leaf_paths(d):
        parent = d
        for k in p[:-1]:
            parent = parent[k]
        v = parent[p[-1]]
        if isinstance(v, int | float) and not isinstance(v, bool):
            yield p, v


@pytest.mark.parametrize("name", [n for n in BASE if load_scenario(n).kind != "mission"])
def test_extreme_values_in_every_field_validate_or_run(tmp_path, name):
    """Every numeric key the scenario sets (in its file, or as its part's or kind's default)
    set to 0, to minus its value and to 1e12, one at a time: the scenario is refused with a
    clear error, or it builds and a 4 ms run ends as 'completed' or 'diverged' (the
    instability monitor), never with another exception. (Missions are left out: JSBSim's start
    makes each case a second.)"""
    from twin.config.keys import scenario_keys
    from twin.experiments import create_experiment

    keys = {k: i for k, i in scenario_keys(load_scenario(name)).items()
            if i.layer != "default" and isinstance(i.value, int | float)
            and not isinstance(i.value, bool)}  # fmt: skip
    statuses: dict[str, int] = {}
    for key, info in keys.items():
        v = info.value
        for value in (0.0, -abs(v) if v else -1.0, 1e12):
            try:
                # a 4 ms run: the events of the scenario (later) are left out
                sc = load_scenario(name, {key: value, "run.duration_s": 4e-3, "events": []})
                out = create_experiment(sc).run(tmp_path / "run", overwrite=True)
            except (ScenarioError, ParameterError):
                continue
            except Exception as e:  # the point of the test
                pytest.fail(f"{key} = {value!r}: {type(e).__name__}: {e}")
            statuses[out.summary["status"]] = statuses.get(out.summary["status"], 0) + 1
            assert out.summary["status"] in ("completed", "diverged", "tripped"), out.summary
            if out.summary["status"] == "diverged":
                assert out.summary["message"]
    assert statuses.get("completed", 0) > 0


EVENT_FIELDS = {
    "kind": st.one_of(st.sampled_from(list(EVENT_KINDS)),
                      st.text(max_size=8)),
    "time_s": st.one_of(st.floats(-1.0, 0.01), LEAVES),
    "station": st.one_of(st.sampled_from(["", "ema", "ihl"]), LEAVES),
    "sensor": st.one_of(st.sampled_from(["load_cell", "pressure_a", "pressure_b",
                                         "dut_position"]), LEAVES),
    "chamber": st.one_of(st.sampled_from(["a", "b"]), LEAVES),
    "bias_n": st.one_of(st.floats(-1e7, 1e7), LEAVES),
    "direction": st.one_of(st.sampled_from([-1.0, 1.0, 0.5]), LEAVES),
    "orifice_diameter_m": st.one_of(st.floats(0.0, 0.1), LEAVES),
    "duration_s": st.one_of(st.floats(0.0, 0.01), LEAVES),
    "decay_time_s": st.one_of(st.floats(0.0, 0.1), LEAVES),
    "speed": LEAVES,
}  # fmt: skip


@st.composite
def event_lists(draw) -> Any:
    """Random tables, or valid catalogue faults at random times (so that runs happen too), or
    something that is not a list at all."""
    choice = draw(st.sampled_from(["random", "valid", "not_a_list"]))
    if choice == "not_a_list":
        return draw(LEAVES)
    out = []
    for _ in range(draw(st.integers(0, 3))):
        if choice == "valid":
            case = draw(st.sampled_from([c for c in FAULT_CASES if not c.overrides]))
            out.append({**case.event, "time_s": draw(st.floats(0.0, 0.004))})
        else:
            keys = draw(st.lists(st.sampled_from(sorted(EVENT_FIELDS)), max_size=5, unique=True))
            out.append({k: draw(EVENT_FIELDS[k]) for k in keys})
    return out


@settings(
    max_examples=120,
    deadline=DEADLINE,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(event_lists())
def test_random_fault_events_give_clear_errors_or_a_clean_ending(tmp_path, events):
    """[[events]] with random kinds, fields and values: refused with a clear error, or a 3 ms
    run (events at 0-10 ms) that ends completed, tripped or diverged."""
    from twin.experiments import create_experiment

    d = copy.deepcopy(BASE["ema-safety"])
    d["events"] = events
    d["run"]["duration_s"] = 3e-3
    try:
        out = create_experiment(scenario_from_dict(d)).run(tmp_path / "run", overwrite=True)
    except (ScenarioError, ParameterError) as e:
        assert str(e) and len(str(e)) < 4000
        return
    assert out.summary["status"] in ("completed", "tripped", "diverged"), out.summary
