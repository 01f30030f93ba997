"""The twin's Python entry point: run a scenario by name, path or object."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from twin.config import Scenario, load_scenario
from twin.core.errors import ScenarioError

__all__ = ["run"]


def run(
    scenario: str | Path | Scenario,
    overrides: dict[str, Any] | list[str] | None = None,
    out_dir: str | Path | None = None,
):
    """Run a scenario (name, path or :class:`Scenario`) and return its
    :class:`~twin.engine.run.RunOutcome` (``.summary``, ``.results``, ``.out_dir``).

    Without ``out_dir`` the results go to a new temporary directory.
    """
    from twin.cosim import create_experiment  # with what [dut] fmu and [realtime] ask for
    from twin.engine.run import Run

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, overrides)
    if isinstance(scenario, Scenario) and overrides:
        raise ScenarioError("overrides apply to scenario names or files, not Scenario objects")
    out = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="twin-"))
    return Run(create_experiment(sc)).run(out)
