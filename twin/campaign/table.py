"""The campaign table: one row per case with its parameters, status, error and metrics.

The table is always rebuilt from the case directories (``case.json`` written when a case ends,
``summary.json`` written by the run), so it can be made again at any time, also after an
interrupted campaign, and a changed list of metrics needs no re-run. It is written and read with
pandas (CSV; beside it ``campaign.parquet`` when pyarrow is installed).
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from twin.campaign.spec import CampaignError

__all__ = [
    "CASE_FILE",
    "MANIFEST",
    "NOT_FAILED",
    "TABLE",
    "build_table",
    "case_state",
    "is_failed",
    "is_number",
    "metric_value",
    "read_manifest",
    "read_table",
    "write_json",
    "write_table",
]

MANIFEST = "campaign.json"
TABLE = "campaign.csv"
CASE_FILE = "case.json"
#: Statuses of a case that are not failures: every other recorded status is a failed case
#: (``error``, or the run's own ending such as ``diverged``).
NOT_FAILED = ("completed", "pending", "interrupted")


def is_failed(status: str) -> bool:
    """A recorded case status that counts as failed (``error``, ``diverged``, ...)."""
    return bool(status) and status not in NOT_FAILED


def write_json(path: Path, obj: Any) -> None:
    """Write JSON atomically (temporary file in the same folder, then rename)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=repr) + "\n")
    tmp.replace(path)


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def read_manifest(out_dir: str | Path) -> dict[str, Any]:
    """The manifest a campaign run writes into its directory (cases, parameters, metrics)."""
    p = Path(out_dir) / MANIFEST
    data = _read_json(p)
    if data is None:
        raise CampaignError(
            f"{str(out_dir)!r} is not a campaign directory (no readable {MANIFEST})"
        )
    return data


def case_state(case_dir: Path, param_hash: str) -> tuple[str, dict[str, Any] | None]:
    """How a case stands on disk: 'completed', 'pending' or a failed status ('error', or how
    the run ended: 'diverged', ...), and its record.

    A case counts as completed only if its ``case.json`` carries this campaign's hash of the
    case parameters and its ``summary.json`` says the run completed; anything else (no record,
    another hash, a summary cut short by a killed run) is pending and runs again.
    """
    rec = _read_json(case_dir / CASE_FILE)
    if rec is None or rec.get("param_hash") != param_hash:
        return "pending", None
    status = rec.get("status")
    if status == "completed":
        summ = _read_json(case_dir / "summary.json")
        if summ is None or summ.get("status") != "completed":
            return "pending", None
        return "completed", rec
    if isinstance(status, str) and is_failed(status):
        return status, rec
    return "pending", None


def metric_value(summary: dict[str, Any], path: str) -> Any:
    """The value at a dotted path of a summary (``metrics.steps.0.rise_time_s``: list items
    by index); ``None`` where the path does not exist. Non-finite numbers, which summaries
    store as text, come back as floats."""
    node: Any = summary
    for part in path.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif (
            isinstance(node, list)
            and part.lstrip("-").isdigit()
            and -len(node) <= int(part) < len(node)
        ):
            node = node[int(part)]
        else:
            return None
    if isinstance(node, str) and node in ("nan", "inf", "-inf"):
        return float(node)
    return node


def build_table(manifest: dict[str, Any], out_dir: str | Path) -> list[dict[str, Any]]:
    """Rows of the campaign table, in case order, from the case directories."""
    out = Path(out_dir)
    rows = []
    for case in manifest["cases"]:
        cdir = out / "cases" / case["case_id"]
        status, rec = case_state(cdir, case["param_hash"])
        row: dict[str, Any] = {
            "case_id": case["case_id"],
            "index": case["index"],
            "status": status,
            "error": (rec or {}).get("error", ""),
        }
        row.update({k: case["params"].get(k) for k in manifest["parameters"]})
        # a diverged run has a summary too (its metrics are empty, its sim_time_s is not)
        summ = _read_json(cdir / "summary.json") if status != "pending" else None
        for m in manifest["metrics"]:
            row[m] = metric_value(summ, m) if summ is not None else None
        row["wall_time_s"] = (rec or {}).get("wall_time_s")
        rows.append(row)
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)  # shortest text that reads back to the same float
    if isinstance(v, list | dict):
        return json.dumps(v)
    return str(v)


def write_table(rows: list[dict[str, Any]], path: str | Path) -> Path:
    """Write the rows as CSV with pandas (floats at full precision, empty cells for missing
    values, lists and tables as JSON) and, when pyarrow is installed, the same table as
    ``campaign.parquet`` beside it (typed columns; JSON text for lists and tables)."""
    import pandas as pd

    path = Path(path)
    if not rows:
        raise CampaignError("campaign table: no cases")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    text = pd.DataFrame([{k: _cell(v) for k, v in r.items()} for r in rows], dtype=object)
    text.to_csv(tmp, index=False)
    tmp.replace(path)
    if importlib.util.find_spec("pyarrow") is not None:
        typed = _typed(pd.read_csv(path, dtype=str, keep_default_na=False), json_cells=False)
        pq = path.with_suffix(".parquet")
        tmp = pq.with_name(f".{pq.name}.{os.getpid()}.tmp")
        typed.to_parquet(tmp, index=False)
        tmp.replace(pq)
    return path


def _typed(df, json_cells: bool = True):
    """Columns of text cells -> typed columns: a column whose filled cells all read as integers
    is integer (nullable ``Int64``), as numbers float, else text; empty cells missing. A column
    of mixed cells (a metric that is a list in some cases) holds each cell read as JSON, or with
    ``json_cells`` False its text (Parquet columns have one type)."""
    import pandas as pd

    out = {}
    for c in df.columns:
        col = df[c]
        filled = col[col != ""]
        num = pd.to_numeric(filled, errors="coerce")
        text = num.isna() & ~filled.str.lower().isin(["nan", "+nan", "-nan"])
        if c in _TEXT_COLUMNS:
            out[c] = col
        elif text.any():
            # mixed cells (a metric that is a list in some cases): each cell read as JSON
            out[c] = [_json_cell(v) if json_cells else (v or None) for v in col]
        elif filled.str.fullmatch(r"[+-]?\d+").all() and len(filled):
            out[c] = pd.to_numeric(col.replace("", None)).astype("Int64")
        else:
            out[c] = pd.to_numeric(col.replace("", None), errors="coerce").astype(float)
    return pd.DataFrame(out)


_TEXT_COLUMNS = ("case_id", "status", "error")


def _json_cell(text: str) -> Any:
    if text == "":
        return None
    try:
        return json.loads(text)
    except ValueError:
        return text


def _value(v: Any) -> Any:
    """A typed cell as a plain Python value (missing -> None, JSON text -> list or dict)."""
    import pandas as pd

    if v is None or v is pd.NA:
        return None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """Read a campaign CSV back (pandas): numbers as numbers, empty cells as ``None``."""
    import pandas as pd

    raw = pd.read_csv(path, dtype=str, keep_default_na=False)
    df = _typed(raw)
    cols = list(df.columns)
    return [{c: None if t == "" and c not in _TEXT_COLUMNS else _value(v)
             for c, v, t in zip(cols, r, s, strict=True)}
            for r, s in zip(df.itertuples(index=False), raw.itertuples(index=False),
                            strict=True)]  # fmt: skip


def is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
