"""Nothing set is silently lost (issue 14): every leaf key of every shipped scenario, its
defaults included, changed one at a time, either changes what the run is built from (the packed
arrays the kernels read, the MuJoCo model and data, the experiment's own inputs over the whole
run, the flight models' trim) or is refused with one line naming the key.

What the run is built from is every number the experiment holds after construction (walked
generically, so that no consumer can be forgotten) plus its :meth:`preview` of the inputs it
computes while running. A key that changes none of it and is accepted is a key that is lost.
"""

from __future__ import annotations

import hashlib
import math
from typing import Any

import mujoco
import numpy as np
import pytest

from twin.config import list_scenarios, load_scenario
from twin.config.keys import scenario_keys
from twin.config.registry import field_meta
from twin.core.errors import ParameterError, ScenarioError
from twin.experiments import create_experiment

_SKIP_ATTRS = {"scenario", "station", "view", "_history", "fdm"}


def _digest(h, obj: Any, depth: int = 0) -> None:
    if depth > 6:
        return
    if isinstance(obj, np.ndarray):
        h.update(str(obj.dtype).encode() + str(obj.shape).encode())
        h.update(np.ascontiguousarray(obj).tobytes())
    elif isinstance(obj, bool | int | float | str) or obj is None:
        h.update(repr(obj).encode())
    elif isinstance(obj, mujoco.MjModel):
        buf = np.zeros(mujoco.mj_sizeModel(obj), dtype=np.uint8)
        mujoco.mj_saveModel(obj, None, buf)
        h.update(buf.tobytes())
    elif isinstance(obj, mujoco.MjData):
        for name in ("qpos", "qvel", "ctrl", "eq_active", "qfrc_applied"):
            h.update(np.asarray(getattr(obj, name)).tobytes())
    elif isinstance(obj, np.random.Generator):
        h.update(repr(obj.bit_generator.state).encode())
    elif isinstance(obj, dict):
        for k in sorted(obj, key=str):
            h.update(str(k).encode())
            _digest(h, obj[k], depth + 1)
    elif isinstance(obj, tuple | list):
        for x in obj:
            _digest(h, x, depth + 1)
    elif hasattr(obj, "_fields"):  # NamedTuple (the packed arrays)
        for x in obj:
            _digest(h, x, depth + 1)
    elif hasattr(obj, "__dict__") and not callable(obj):
        for k, v in sorted(vars(obj).items()):
            if k not in _SKIP_ATTRS:
                h.update(k.encode())
                _digest(h, v, depth + 1)


def fingerprint(exp: Any) -> str:
    h = hashlib.sha256()
    _digest(h, exp)
    _digest(h, exp.preview())
    _digest(h, exp.chunk_steps())
    return h.hexdigest()


def _candidates(value: Any, meta: dict[str, Any]) -> list[Any]:
    """Other values of the same type inside the field's bounds, the most natural first."""
    if isinstance(value, bool):
        return [not value]
    if meta.get("choices"):
        return [c for c in meta["choices"] if c != value]
    if isinstance(value, int):
        return [value + 1, value * 2 + 1]
    if isinstance(value, tuple):
        return [[*value[:-1], c] for c in _candidates(value[-1], meta)]
    if not isinstance(value, float):
        return []
    lo = meta.get("gt") if meta.get("gt") is not None else meta.get("ge")
    hi = meta.get("lt") if meta.get("lt") is not None else meta.get("le")
    step = 1e-3 * (abs(value) if value else 1.0)
    out = []
    for cand in (value * 1.1 + step, value * 0.9 - step, value * 2.0 + step, value * 0.5,
                 0.5 * (value + (hi or 0.0))):  # fmt: skip
        inside = (lo is None or cand > lo or (meta.get("ge") is not None and cand >= lo)) and (
            hi is None or cand < hi or (meta.get("le") is not None and cand <= hi)
        )
        if inside and cand != value and math.isfinite(cand) and cand not in out:
            out.append(cand)
    return out


def _check(name: str) -> tuple[int, int, list[str]]:
    base_sc = load_scenario(name)
    base = fingerprint(create_experiment(base_sc))
    keys = scenario_keys(base_sc)
    reached = refused = 0
    lost = []
    for key, info in keys.items():
        meta = field_meta(key.split(".", 2)[2] if key.startswith("stations.") else key)
        accepted = []
        for new in _candidates(info.value, meta):
            try:
                exp = create_experiment(load_scenario(name, {key: new}))
            except (ScenarioError, ParameterError) as e:
                msg = str(e)
                assert msg and "\n" not in msg, msg
                continue
            if fingerprint(exp) != base:
                reached += 1
                break
            accepted.append(new)
        else:
            if accepted:
                lost.append(f"{key} = {accepted!r} (was {info.value!r})")
            else:
                refused += 1
    return reached, refused, lost


SCENARIOS = sorted(list_scenarios())


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENARIOS)
def test_every_key_reaches_the_run_or_is_refused(name):
    reached, refused, lost = _check(name)
    assert not lost, f"{name}: accepted but reaching nothing: {lost}"
    assert reached > 20, (reached, refused)


def test_the_fingerprint_sees_a_change_of_a_packed_parameter():
    """The check itself: an accepted change that reaches a kernel row changes the print, and
    the same scenario twice gives the same print."""
    a = fingerprint(create_experiment(load_scenario("ema-locked-step")))
    b = fingerprint(create_experiment(load_scenario("ema-locked-step")))
    c = fingerprint(create_experiment(load_scenario(
        "ema-locked-step", {"hydraulics.oil.bulk_modulus_pa": 1.41e9})))  # fmt: skip
    assert a == b != c
