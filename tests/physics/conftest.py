"""Shared helpers of the physics tests: run a scenario with overrides into a temp dir."""

import pytest

from twin.config import load_scenario
from twin.experiments import create_experiment


@pytest.fixture
def run_scenario(tmp_path):
    counter = {"n": 0}

    def _run(name, overrides=None, prepare=None):
        sim = create_experiment(load_scenario(name, overrides or {}))
        if prepare is not None:
            prepare(sim)
        counter["n"] += 1
        outcome = sim.run(tmp_path / f"run{counter['n']}")
        assert outcome.summary["status"] == "completed", outcome.summary["message"]
        return sim, outcome.results, outcome.summary

    return _run
