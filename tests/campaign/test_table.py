"""The campaign table written and read back with pandas (issue 16): full-precision floats, ints,
missing cells, NaN, JSON lists, mixed columns; Parquet beside it when pyarrow is installed."""

from __future__ import annotations

import math

import pytest

from twin.campaign.table import read_table, write_table

ROWS = [
    {"case_id": "0000-ab", "index": 0, "status": "completed", "error": "", "k": 0.1 + 0.2,
     "n": 7, "m": float("nan"), "gone": None, "mixed": [1, 2], "w": 1e-300},
    {"case_id": "0001-cd", "index": 1, "status": "error", "error": 'bad, "quoted" text',
     "k": 1.5e9, "n": None, "m": 2.0, "gone": None, "mixed": 4.0, "w": None},
]  # fmt: skip


def test_csv_round_trip(tmp_path):
    rows = read_table(write_table(ROWS, tmp_path / "campaign.csv"))
    a, b = rows
    assert a["k"] == 0.1 + 0.2 and b["k"] == 1.5e9  # the same doubles
    assert a["n"] == 7 and isinstance(a["n"], int) and b["n"] is None
    assert math.isnan(a["m"]) and b["m"] == 2.0
    assert a["gone"] is None and b["gone"] is None and b["w"] is None and a["w"] == 1e-300
    assert a["mixed"] == [1, 2] and b["mixed"] == 4.0
    assert b["error"] == 'bad, "quoted" text' and a["error"] == ""
    assert [r["case_id"] for r in rows] == ["0000-ab", "0001-cd"]


def test_parquet_beside_the_csv(tmp_path):
    pytest.importorskip("pyarrow")
    import pandas as pd

    write_table(ROWS, tmp_path / "campaign.csv")
    df = pd.read_parquet(tmp_path / "campaign.parquet")
    assert list(df.columns) == list(ROWS[0])
    assert df["k"].tolist() == [0.1 + 0.2, 1.5e9]
    assert str(df["n"].dtype) == "Int64" and df["n"].isna().tolist() == [False, True]
    assert df["mixed"].tolist() == ["[1, 2]", "4.0"]  # one type per column: the JSON text
