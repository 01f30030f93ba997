"""Assertion helpers for users' tests of their own scenarios.

Each takes a run (what :func:`twin.run` returns, a run directory, its summary, or for the
balance checks the :class:`~twin.io.results.Results` of one) and fails with a
:class:`ConsistencyError` whose message names the station, the quantity, the value and the
bound. The balances and the force path are the residuals the compiled loop accumulated
(:mod:`twin.engine.consistency`, where each bound is derived).

Examples
--------
>>> import twin
>>> from twin.testing import assert_mass_balance, assert_no_trip, assert_tracks
>>> out = twin.run("ema-locked-step", {"run.duration_s": 0.1})
>>> assert_mass_balance(out, rtol=1e-6)
>>> assert_no_trip(out)
>>> assert_tracks(out, "ema", rms_fraction=0.5)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from twin.core.errors import TwinError
from twin.testing.checks import CONVERGENCE_RTOL, consistency_of, convergence, summary_of

__all__ = [
    "ConsistencyError",
    "assert_converges",
    "assert_force_path",
    "assert_mass_balance",
    "assert_no_trip",
    "assert_power_balance",
    "assert_tracks",
]


class ConsistencyError(TwinError, AssertionError):
    """A physics-consistency check of a run failed (an ``AssertionError`` for pytest)."""


def _select(cons: dict[str, Any], station: str | None, prefixes: tuple[str, ...]):
    stations = cons["stations"]
    if station is not None and station not in stations:
        raise TwinError(f"no station {station!r} in the run; stations: {sorted(stations)}")
    found = False
    for st, parts in stations.items():
        if station is not None and st != station:
            continue
        for part, checks in parts.items():
            for name, c in checks.items():
                if name.startswith(prefixes):
                    found = True
                    yield st, part, name, c
    if not found:
        raise TwinError(f"the run has no {' or '.join(prefixes)} checks"
                        + (f" for station {station!r}" if station else ""))  # fmt: skip


def _fail(st: str, part: str, name: str, c: dict[str, Any], why: str) -> ConsistencyError:
    return ConsistencyError(
        f"station {st!r} {part.replace('_', ' ')}: {name} = {c['value']:.4g} {why} ({c['what']})"
    )


def _check_all(run: Any, station: str | None, prefixes: tuple[str, ...],
               rtol: float | None) -> None:  # fmt: skip
    cons = consistency_of(run)
    for st, part, name, c in _select(cons, station, prefixes):
        if not c["ok"]:
            raise _fail(st, part, name, c, f"beyond its bound {c['relation']} {c['bound']:.4g}")
        if rtol is not None and c["relation"] == "<=" and c["value"] > rtol * c["scale"]:
            raise _fail(st, part, name, c, f"beyond rtol {rtol:g} x {c['scale']:.4g} = "
                        f"{rtol * c['scale']:.4g}")  # fmt: skip


def assert_mass_balance(run: Any, rtol: float | None = None, station: str | None = None) -> None:
    """Every control volume's oil mass balance (chambers, containers; load circuit and an SHA's)
    holds within its derived bound, and, with ``rtol``, within ``rtol`` times the oil the
    volume exchanged."""
    _check_all(run, station, ("oil_mass_",), rtol)


def assert_power_balance(run: Any, rtol: float | None = None, station: str | None = None) -> None:
    """The integrated power balance of every circuit holds within its bound (and, with ``rtol``,
    within ``rtol`` times the hydraulic energy delivered), no loss rate is negative, and the
    control loader's feel is passive (its energy balance within bound)."""
    _check_all(run, station, ("power_balance", "loss_min", "kinetic_energy", "passive_"), rtol)


def assert_force_path(run: Any, station: str | None = None) -> None:
    """The force path's constraints (pins, DUT lock, ball screw) held within the compliance
    the load cell leaves them."""
    _check_all(run, station, ("load_pin", "dut_pin", "dut_lock", "ball_screw"), None)


def assert_no_trip(run: Any) -> None:
    """The run was not tripped by a supervisor (and completed)."""
    summ = summary_of(run)
    trips = [t for t in summ.get("trips", []) if t.get("event") == "trip"]
    if trips:
        t = trips[0]
        raise ConsistencyError(
            f"station {t['station']!r}: tripped at t = {t['time_s']:.6g} s by {t['cause']}"
            + (f" ({t['sensor']})" if t.get("sensor") else "")
            + f": value {t['value']:.4g}, limit {t['limit']:.4g} ({len(trips)} trip(s))"
        )
    if summ.get("status") != "completed":
        raise ConsistencyError(f"the run {summ.get('status')}: {summ.get('message', '')}")


_TRACKING = {
    "force": ("force_ref", "force_meas", "N"),
    "dut": ("dut_cmd", "dut_x", "m"),
    "stick": ("theta_model", "theta", "rad"),
}


def _results(run: Any):
    from twin.io.results import Results, load_results

    if isinstance(run, Results):
        return run
    if hasattr(run, "results"):
        return run.results
    if isinstance(run, str | Path):
        return load_results(run)
    raise TwinError(f"{type(run).__name__}: give a run, its results or its directory")


def assert_tracks(run: Any, station: str, rms_fraction: float, signal: str | None = None,
                  after_s: float = 0.0) -> None:  # fmt: skip
    """The station follows its reference: RMS(reference - output) <= ``rms_fraction`` x
    RMS(reference) from ``after_s`` [s] on. ``signal``: ``"force"`` (force reference and
    load-cell force), ``"dut"`` (DUT command and position) or ``"stick"`` (model stick and
    stick); by default the force, or the stick's on a control loader."""
    res = _results(run)
    if signal is None:
        signal = "stick" if f"{station}.theta_model" in res.channels else "force"
    if signal not in _TRACKING:
        raise TwinError(f"signal {signal!r}: one of {sorted(_TRACKING)}")
    ref_name, out_name, unit = _TRACKING[signal]
    keep = res.time >= after_s
    ref = np.asarray(res[f"{station}.{ref_name}"])[keep]
    out = np.asarray(res[f"{station}.{out_name}"])[keep]
    if ref.size == 0:
        raise TwinError(f"no rows after {after_s:g} s")
    scale = float(np.sqrt(np.mean(ref**2)))
    err = float(np.sqrt(np.mean((ref - out) ** 2)))
    if not err <= rms_fraction * scale:
        raise ConsistencyError(
            f"station {station!r}: RMS tracking error of {out_name} against {ref_name} = "
            f"{err:.4g} {unit} beyond {rms_fraction:g} x RMS {ref_name} {scale:.4g} {unit} = "
            f"{rms_fraction * scale:.4g} {unit}"
        )


def assert_converges(scenario: Any, metric: str | None, rtol: float = CONVERGENCE_RTOL,
                     overrides: dict[str, Any] | None = None,
                     atol: float = 0.0) -> None:  # fmt: skip
    """The scenario's ``metric`` (a dotted path into its summary's metrics, e.g.
    ``steps.0.rise_time_s``; a prefix selects all below it; None: every metric) changes by at
    most ``rtol`` x its magnitude + ``atol`` when the physics step is halved, the control rate
    held (:func:`twin.testing.checks.convergence`)."""
    rep = convergence(scenario, overrides, rtol=rtol, atol=atol,
                      metrics=[metric] if metric else None)  # fmt: skip
    for c in rep["changes"]:
        if not c["ok"]:
            raise ConsistencyError(
                f"scenario {scenario!s}: metric {c['metric']} = {c['value']:.6g} at "
                f"{rep['physics_dt_s']:g} s, {c['value_half_step']:.6g} at "
                f"{rep['half_step_s']:g} s: change {c['change']:.4g} beyond its bound "
                f"{c['bound']:.4g} (rtol {rtol:g})"
            )
