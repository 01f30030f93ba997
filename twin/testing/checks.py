"""The checks behind ``twin check``: a finished run's consistency residuals against their
bounds, and the convergence of a scenario's metrics with the physics step.

**Convergence.** The twin's step is first order in time (:mod:`twin.engine.consistency`), so
the error of a metric at the step :math:`\\Delta t` is about the change
:math:`m(\\Delta t) - m(\\Delta t / 2)` (Richardson: for order one the error at
:math:`\\Delta t` is twice the change and the error at :math:`\\Delta t / 2` equals it). The
check reruns the scenario at half the physics step with the control rate held
(``run.control_dt_s`` unchanged: the controllers see the same clock) and bounds each metric's
change by ``rtol`` times its magnitude plus ``atol``: the user's accepted discretisation error.
The sensor-noise stream is drawn per physics step, so at half the step a noisy run sees another
realisation: compare noisy scenarios' metrics with a tolerance for that, or with the noise off.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from twin.core.errors import TwinError

__all__ = [
    "CONVERGENCE_RTOL",
    "check_run",
    "consistency_of",
    "convergence",
    "flat_metrics",
    "format_checks",
    "metric_changes",
    "rerun_overrides",
    "summary_of",
]

#: Default bound of a metric's relative change at half the physics step (the accepted
#: discretisation error of a first-order step: about twice this at the scenario's own step).
CONVERGENCE_RTOL = 0.02


def summary_of(run: Any) -> dict[str, Any]:
    """The summary of ``run``: a :class:`~twin.engine.run.RunOutcome`, a run directory, or a
    summary dict itself."""
    if isinstance(run, dict):
        return run
    summary = getattr(run, "summary", None)
    if isinstance(summary, dict):
        return summary
    if isinstance(run, str | Path):
        path = Path(run)
        f = path / "summary.json" if path.is_dir() else path
        if not f.is_file():
            raise TwinError(f"{path}: no summary.json (not a run directory)")
        try:
            out = json.loads(f.read_text())
        except (OSError, ValueError) as e:
            raise TwinError(f"{f}: not readable as a summary: {e}") from None
        if not isinstance(out, dict):
            raise TwinError(f"{f}: not a summary (a JSON object)")
        return out
    raise TwinError(f"{type(run).__name__}: give a run (twin.run()'s outcome), a run directory "
                    "or a summary dict")  # fmt: skip


def consistency_of(run: Any) -> dict[str, Any]:
    """The ``consistency`` record of ``run`` (see :func:`summary_of`; a
    :class:`~twin.io.results.Results` works too: its file carries the record)."""
    attrs = getattr(run, "attrs", None)
    if isinstance(attrs, dict) and not hasattr(run, "summary"):
        raw = attrs.get("consistency")
        if raw is None:
            raise TwinError("these results carry no consistency record (a run of an older "
                            "twin, or one that was killed)")  # fmt: skip
        return json.loads(raw)
    summ = summary_of(run)
    cons = summ.get("consistency")
    if not isinstance(cons, dict) or "stations" not in cons:
        st = summ.get("status", "?")
        raise TwinError(f"the run ({st!s:.40}) has no consistency record in its summary (a run "
                        "of an older twin, or one that was killed)")  # fmt: skip
    return _valid(cons)


def _valid(cons: dict[str, Any]) -> dict[str, Any]:
    """``cons`` if it has the shape the run engine writes, else a one-line error."""

    def bad(what: str) -> TwinError:
        return TwinError(f"the consistency record is damaged: {what}")

    stations = cons["stations"]
    if not isinstance(stations, dict):
        raise bad("stations is not a table")
    for st, parts in stations.items():
        if not isinstance(parts, dict):
            raise bad(f"station {st!s:.40} is not a table")
        for part, checks in parts.items():
            if not isinstance(checks, dict):
                raise bad(f"{st!s:.40}.{part!s:.40} is not a table")
            for name, c in checks.items():
                ok = (
                    isinstance(c, dict)
                    and all(
                        isinstance(c.get(k), int | float) and not isinstance(c.get(k), bool)
                        for k in ("value", "bound")
                    )
                    and isinstance(c.get("ok"), bool)
                )
                if not ok:
                    raise bad(f"{st!s:.40}.{part!s:.40}.{name!s:.40}")
    failed = cons.get("failed", [])
    if not isinstance(failed, list):
        raise bad("failed is not a list")
    return cons


def format_checks(cons: dict[str, Any]) -> list[str]:
    """One line per check: station, part, check, value, relation, bound, verdict."""
    lines = [f"{'station':<10} {'part':<13} {'check':<28} {'value':>11}    {'bound':>11}  ok"]
    for st, parts in cons["stations"].items():
        for part, checks in parts.items():
            for name, c in checks.items():
                lines.append(f"{st:<10} {part:<13} {name:<28} {c['value']:>11.4g} "
                             f"{c.get('relation', '<='):>2} {c['bound']:>11.4g}  "
                             f"{'yes' if c['ok'] else 'NO'}")  # fmt: skip
    return lines


def check_run(run: Any) -> tuple[bool, list[str]]:
    """Whether every consistency check of ``run`` holds, and the table
    (:func:`format_checks`) followed by one line per failed check."""
    cons = consistency_of(run)
    bad = list(cons.get("failed", []))
    return not bad, format_checks(cons) + bad


def flat_metrics(metrics: Any, prefix: str = "") -> dict[str, float]:
    """The numeric leaves of a metrics tree by dotted path (``steps.0.rise_time_s``)."""
    out: dict[str, float] = {}
    if isinstance(metrics, dict):
        for k, v in metrics.items():
            out.update(flat_metrics(v, f"{prefix}{k}."))
    elif isinstance(metrics, list | tuple):
        for i, v in enumerate(metrics):
            out.update(flat_metrics(v, f"{prefix}{i}."))
    elif isinstance(metrics, int | float) and not isinstance(metrics, bool):
        out[prefix[:-1]] = float(metrics)
    return out


def metric_changes(a: dict[str, Any], b: dict[str, Any], rtol: float = CONVERGENCE_RTOL,
                   atol: float = 0.0, only: list[str] | None = None
                   ) -> list[dict[str, Any]]:  # fmt: skip
    """Each metric of two runs (metrics trees ``a`` at the step, ``b`` at half of it): the
    change and its bound ``rtol * max(|a|, |b|) + atol``. ``only`` selects metrics by dotted
    path (or prefix)."""
    fa, fb = flat_metrics(a), flat_metrics(b)
    keys = [k for k in fa if k in fb]
    if only:
        keys = [k for k in keys if any(k == o or k.startswith(o + ".") for o in only)]
        missing = [o for o in only if not any(k == o or k.startswith(o + ".") for k in fa)]
        if missing:
            raise TwinError(f"no metric {missing[0]!r}; the run's metrics are {sorted(fa)}")
    out = []
    for k in keys:
        x, y = fa[k], fb[k]
        both_nan = math.isnan(x) and math.isnan(y)
        change = 0.0 if both_nan else abs(y - x)
        bound = rtol * max(abs(x), abs(y)) + atol
        ok = both_nan or (math.isfinite(change) and change <= bound)
        out.append({"metric": k, "value": x, "value_half_step": y, "change": change,
                    "bound": bound, "ok": bool(ok)})  # fmt: skip
    return out


_RIG_SECTIONS = ("run", "flight", "manoeuvre", "realtime")


def _leaves(tree: Any, prefix: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.update(_leaves(v, f"{prefix}{k}."))
    else:
        out[prefix[:-1]] = tree
    return out


def rerun_overrides(summary: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The scenario file and the overrides that reproduce the run of ``summary``: its resolved
    parameters against the same file loaded afresh (what ``--set`` changed)."""
    from twin.config import load_scenario

    source = summary.get("scenario_source") or summary.get("scenario")
    if not source:
        raise TwinError("the summary names no scenario")
    if summary.get("scenario_source") and not Path(source).is_file():
        source = summary.get("scenario")  # the file moved: by name
    ran = summary.get("scenario_parameters")
    if not isinstance(ran, dict) or not isinstance(ran.get("run"), dict):
        raise TwinError("the summary holds no scenario_parameters")
    if not isinstance(source, str):
        raise TwinError("the summary's scenario is not a name")
    fresh = json.loads(json.dumps(load_scenario(source).to_dict()))
    ran = json.loads(json.dumps(ran))
    over: dict[str, Any] = {}
    for sec in _RIG_SECTIONS:
        a, b = _leaves(ran.get(sec, {}), f"{sec}."), _leaves(fresh.get(sec, {}), f"{sec}.")
        over.update({k: v for k, v in a.items() if b.get(k) != v})
    for what in ("events", "surfaces", "kind", "station"):
        if ran.get(what) != fresh.get(what):
            raise TwinError(f"the run's {what} differ from {source}'s now: cannot rerun it")
    for st, cfg in ran.get("stations", {}).items():
        a = _leaves(cfg, f"stations.{st}.")
        b = _leaves(fresh.get("stations", {}).get(st, {}), f"stations.{st}.")
        over.update({k: v for k, v in a.items() if b.get(k) != v})
    return str(source), over


def convergence(scenario: Any, overrides: dict[str, Any] | None = None, *,
                rtol: float = CONVERGENCE_RTOL, atol: float = 0.0,
                metrics: list[str] | None = None, base: dict[str, Any] | None = None,
                out_dir: str | Path | None = None) -> dict[str, Any]:  # fmt: skip
    """Run ``scenario`` (a name or file, with ``overrides``) at its physics step and at half of
    it, the control rate held, and compare the metrics (:func:`metric_changes`).

    ``base`` is the summary of the run at the full step when it exists already (``twin check``
    reruns only the half step). ``out_dir`` keeps the runs (``full``, ``half``) there.
    """
    from twin.api import run
    from twin.config import load_scenario

    over = dict(overrides or {})
    sc = load_scenario(scenario, over)
    dt = sc.run.physics_dt_s
    ctrl = sc.run.control_dt_s
    out = Path(out_dir) if out_dir is not None else None
    if base is None:
        base = run(scenario, over, out / "full" if out else None, overwrite=True).summary
    elif metrics:
        metric_changes(base.get("metrics", {}), base.get("metrics", {}), rtol, atol, metrics)
    half = dict(over, **{"run.physics_dt_s": dt / 2, "run.control_dt_s": ctrl})
    fine = run(scenario, half, out / "half" if out else None, overwrite=True).summary
    for s, what in ((base, f"{dt:g} s"), (fine, f"{dt / 2:g} s")):
        if s["status"] not in ("completed", "tripped"):
            raise TwinError(f"the run at the physics step {what} {s['status']}: {s['message']}")
    changes = metric_changes(base.get("metrics", {}), fine.get("metrics", {}), rtol, atol,
                             metrics)  # fmt: skip
    if not changes:
        raise TwinError("the runs have no metrics to compare")
    return {"physics_dt_s": dt, "half_step_s": dt / 2, "control_dt_s": ctrl, "rtol": rtol,
            "atol": atol, "changes": changes, "ok": all(c["ok"] for c in changes),
            "summary": base, "summary_half_step": fine}  # fmt: skip
