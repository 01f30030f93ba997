"""The twin's Python entry point: run a scenario by name, path or object."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path
from typing import Any

from twin.config import Scenario, load_scenario
from twin.core.errors import ScenarioError

__all__ = ["run", "temporary_run_dir"]

_TEMPORARY: list[Path] = []


def _remove_temporary() -> None:
    for p in _TEMPORARY:
        shutil.rmtree(p, ignore_errors=True)
    _TEMPORARY.clear()


atexit.register(_remove_temporary)


def temporary_run_dir(prefix: str = "twin-") -> Path:
    """A new run directory in the system's temporary folder, removed (with everything in it)
    when the process exits."""
    p = Path(tempfile.mkdtemp(prefix=prefix))
    _TEMPORARY.append(p)
    return p


def run(
    scenario: str | Path | Scenario,
    overrides: dict[str, Any] | list[str] | None = None,
    out_dir: str | Path | None = None,
    *,
    overwrite: bool = False,
):
    """Run a scenario (name, path or :class:`Scenario`) and return its
    :class:`~twin.engine.run.RunOutcome` (``.summary``, ``.results``, ``.out_dir``).

    Without ``out_dir`` the results go to a new temporary directory
    (:func:`temporary_run_dir`), which is removed when the Python process exits: read what you
    need before, or give ``out_dir`` to keep the run. A directory that holds a run is replaced
    only with ``overwrite``.
    """
    from twin.cosim import create_experiment  # with what [dut] fmu and [realtime] ask for
    from twin.engine.run import Run

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario, overrides)
    if isinstance(scenario, Scenario) and overrides:
        raise ScenarioError("overrides apply to scenario names or files, not Scenario objects")
    out = Path(out_dir) if out_dir is not None else temporary_run_dir()
    return Run(create_experiment(sc)).run(out, overwrite=overwrite)
