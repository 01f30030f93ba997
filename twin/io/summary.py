"""``summary.json``: how a run ended, its metrics and the parameters it ran with."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from twin.core.errors import TwinError

__all__ = ["clean_json", "read_run_summary", "read_summary", "write_summary"]


def clean_json(obj: Any) -> Any:
    """``obj`` with numpy scalars as Python numbers and non-finite floats as strings."""
    if isinstance(obj, dict):
        return {str(k): clean_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [clean_json(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write ``summary.json`` atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(clean_json(summary), indent=2, sort_keys=False) + "\n")
    tmp.replace(path)


def read_summary(path: str | Path) -> dict[str, Any]:
    """``summary.json`` of a run directory (or the file); a missing, unreadable or malformed
    summary is a one-line :class:`~twin.core.errors.TwinError`."""
    p = Path(path)
    if p.is_dir():
        p = p / "summary.json"
    try:
        if p.exists() and not p.is_file():
            raise TwinError(f"{p}: not a regular file")
        if p.stat().st_size > 100_000_000:
            raise TwinError(f"{p}: {p.stat().st_size} bytes, not a run's summary")
        summ = json.loads(p.read_text())
    except FileNotFoundError:
        raise TwinError(f"{p}: no summary (not a run directory)") from None
    except OSError as e:
        raise TwinError(f"{p}: cannot read: {e.strerror or e}") from None
    except (ValueError, RecursionError) as e:
        raise TwinError(f"{p}: not a valid summary (JSON): {str(e).splitlines()[0]}") from None
    if not isinstance(summ, dict):
        raise TwinError(f"{p}: not a valid summary (a JSON object expected)")
    return summ


#: What the readers of a run's summary (plots, replays) rely on: key -> type.
_SHAPE = {"scenario": str, "status": str, "message": str, "trips": list, "files": list,
          "scenario_parameters": dict, "metrics": dict}  # fmt: skip
_PARAM_SHAPE = {"kind": str, "station": str, "stations": dict, "events": list, "name": str}


def read_run_summary(path: str | Path) -> dict[str, Any]:
    """:func:`read_summary`, checked to have the shape a run writes (the keys the plots and
    replays read have their types; trips are tables with a time and a cause): a summary edited
    or damaged by hand is a one-line :class:`~twin.core.errors.TwinError`, not a crash."""
    summ = read_summary(path)
    where = Path(path) / "summary.json" if Path(path).is_dir() else Path(path)

    def bad(key: str, want: type) -> TwinError:
        return TwinError(f"{where}: {key} is not a {want.__name__}: not a summary a run wrote")

    for key, want in _SHAPE.items():
        if key in summ and not isinstance(summ[key], want):
            raise bad(key, want)
    sp = summ.get("scenario_parameters", {})
    for key, want in _PARAM_SHAPE.items():
        if key in sp and not isinstance(sp[key], want):
            raise bad(f"scenario_parameters.{key}", want)
    for name, st in sp.get("stations", {}).items():
        if not isinstance(st, dict):
            raise bad(f"scenario_parameters.stations.{name}", dict)
    for i, e in enumerate(summ.get("trips", [])):
        if (
            not isinstance(e, dict)
            or not isinstance(e.get("time_s"), int | float)
            or not isinstance(e.get("event"), str)
            or not isinstance(e.get("cause", ""), str)
        ):
            raise TwinError(f"{where}: trips[{i}] is not a trip (event, time_s, cause): not a "
                            "summary a run wrote")  # fmt: skip
    return summ
