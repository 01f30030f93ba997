"""Every shipped campaign (twin/campaigns/) loads, and its metrics exist in a real case's
summary."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from twin.campaign import load_campaign, metric_value, run_case
from twin.campaign.runner import _task
from twin.io.results import read_summary

CAMPAIGNS = sorted((Path(__file__).resolve().parents[2] / "twin" / "campaigns").glob("*.toml"))
# a short stand-in for the first case: long enough for every metric to exist (the mission's
# stations are loaded from the 0.3 s settle on)
SHORT_S = {"ema-force-loop-tolerances": 0.1, "mission-flight-envelope": 0.6}


def test_there_are_campaigns():
    assert {p.stem for p in CAMPAIGNS} >= set(SHORT_S)


@pytest.mark.parametrize("path", CAMPAIGNS, ids=[p.stem for p in CAMPAIGNS])
def test_shipped_campaign(path, tmp_path):
    camp = load_campaign(path)
    assert camp.name == path.stem
    assert not [c for c in camp.cases if c.error], "no case rejected by the scenario"
    assert all(camp.sources.get(k) for k in camp.swept), "every swept key says its source"
    case = camp.cases[0]
    task = _task(camp, case, tmp_path)
    task["overrides"] = {**task["overrides"], "run.duration_s": SHORT_S[camp.name]}
    rec = run_case(task)
    assert rec["status"] == "completed", rec["error"]
    summary = read_summary(Path(task["case_dir"]))
    for m in camp.metrics:
        v = metric_value(summary, m)
        assert isinstance(v, int | float) and math.isfinite(v), m
