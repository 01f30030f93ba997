"""pytest plugin: a folder of scenario files becomes tests.

``pytest --twin-scenarios DIR`` collects every ``*.toml`` scenario of ``DIR`` (not its
subfolders) and runs each once, whole or for ``--twin-duration S`` seconds; each scenario gives
the tests

==================  ===================================  ==========================================
test                marker                               checks
==================  ===================================  ==========================================
``mass_balance``    ``twin_mass_balance``                :func:`~twin.testing.assert_mass_balance`
``power_balance``   ``twin_power_balance``               :func:`~twin.testing.assert_power_balance`
``force_path``      ``twin_force_path``                  :func:`~twin.testing.assert_force_path`
                                                         (stations with pins)
``no_trip``         ``twin_no_trip``                     :func:`~twin.testing.assert_no_trip`
``converges``       ``twin_convergence``                 :func:`~twin.testing.assert_converges` of
                                                         every metric (only with
                                                         ``--twin-convergence``: two more runs)
==================  ===================================  ==========================================

and every one of them carries the marker ``twin`` too: ``-m "twin and not twin_no_trip"`` keeps
the balances of a fault scenario that is meant to trip. The plugin is registered as an entry
point (``pytest11``), so an installed twin provides it; ``-p twin.testing.plugin`` loads it
explicitly (``-p no:twin.testing.plugin`` switches it off).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

__all__ = ["ScenarioItem", "pytest_addoption", "pytest_collection_modifyitems",
           "pytest_configure"]  # fmt: skip

_CHECKS = (
    ("mass_balance", "twin_mass_balance"),
    ("power_balance", "twin_power_balance"),
    ("force_path", "twin_force_path"),
    ("no_trip", "twin_no_trip"),
)


def pytest_addoption(parser: Any) -> None:
    g = parser.getgroup("twin", "Iron Bird twin scenarios")
    g.addoption(
        "--twin-scenarios",
        metavar="DIR",
        default=None,
        help="run every scenario file (*.toml) of DIR as tests of the twin's checks",
    )
    g.addoption(
        "--twin-duration",
        metavar="S",
        default="whole",
        help="seconds of each scenario to run (at most its own), or 'whole' (default)",
    )
    g.addoption(
        "--twin-convergence",
        action="store_true",
        help="also check each scenario's metrics at half the physics step",
    )
    g.addoption("--twin-rtol", metavar="R", type=float, default=None,
                help="rtol of the balances (relative to the oil and energy exchanged) and of "
                "the convergence check (default: the derived bounds only; 0.02)")  # fmt: skip


def pytest_configure(config: Any) -> None:
    config.addinivalue_line("markers", "twin: a test made from a scenario file (--twin-scenarios)")
    for _, marker in (*_CHECKS, ("converges", "twin_convergence")):
        config.addinivalue_line("markers", f"{marker}: the twin's {marker[5:]} check")


def _duration(config: Any) -> float | None:
    raw = config.getoption("twin_duration")
    if raw in (None, "whole"):
        return None
    try:
        s = float(raw)
    except ValueError:
        raise pytest.UsageError(f"--twin-duration {raw!r}: seconds or 'whole'") from None
    if not s > 0:
        raise pytest.UsageError(f"--twin-duration {raw!r}: must be > 0 s")
    return s


class _ScenarioRun:
    """One run of a scenario file, shared by its tests (made at the first that needs it)."""

    def __init__(self, path: Path, duration: float | None) -> None:
        self.path, self.duration = path, duration
        self._out: Any = None
        self._error: BaseException | None = None

    def overrides(self) -> dict[str, Any]:
        from twin.config import load_scenario

        if self.duration is None:
            return {}
        own = load_scenario(self.path).run.duration_s
        return {"run.duration_s": min(own, self.duration)}

    def outcome(self) -> Any:
        if self._out is None and self._error is None:
            from twin.api import run

            try:
                self._out = run(self.path, self.overrides())
            except Exception as e:  # every test of the file reports it
                self._error = e
        if self._error is not None:
            raise self._error
        return self._out


class ScenarioItem(pytest.Item):
    """One check of one scenario file."""

    def __init__(self, *, check: str, scenario_run: _ScenarioRun, rtol: float | None,
                 **kw: Any) -> None:  # fmt: skip
        super().__init__(**kw)
        self.check, self.scenario_run, self.rtol = check, scenario_run, rtol

    def runtest(self) -> None:
        from twin import testing as t

        sr = self.scenario_run
        if self.check == "converges":
            t.assert_converges(sr.path, None, rtol=self.rtol if self.rtol is not None else
                               t.checks.CONVERGENCE_RTOL, overrides=sr.overrides())  # fmt: skip
            return
        out = sr.outcome()
        if self.check == "mass_balance":
            t.assert_mass_balance(out, self.rtol)
        elif self.check == "power_balance":
            t.assert_power_balance(out, self.rtol)
        elif self.check == "force_path":
            t.assert_force_path(out)
        else:
            t.assert_no_trip(out)

    def repr_failure(self, excinfo: Any, style: Any = None) -> str:
        from twin.core.errors import TwinError

        if isinstance(excinfo.value, TwinError | AssertionError):
            return f"{self.scenario_run.path.name}: {excinfo.value}"
        return super().repr_failure(excinfo, style)

    def reportinfo(self) -> tuple[Path, int, str]:
        return self.path, 0, f"{self.scenario_run.path.name}::{self.check}"


class ScenarioFile(pytest.File):
    """A scenario file of ``--twin-scenarios``: its checks as items."""

    def collect(self):
        from twin.config import load_scenario

        cfg = self.config
        sr = _ScenarioRun(self.path, _duration(cfg))
        rtol = cfg.getoption("twin_rtol")
        checks = list(_CHECKS)
        try:
            sc = load_scenario(self.path)
        except Exception:
            sc = None  # the tests report the one-line error of the scenario
        if sc is not None and sc.kind == "stick":
            checks = [c for c in checks if c[0] not in ("mass_balance", "force_path")]
        elif sc is not None and sc.station == "load_cylinder":
            checks = [c for c in checks if c[0] != "force_path"]
        if cfg.getoption("twin_convergence"):
            checks.append(("converges", "twin_convergence"))
        for check, marker in checks:
            item = ScenarioItem.from_parent(self, name=check, check=check, scenario_run=sr,
                                            rtol=rtol)  # fmt: skip
            item.add_marker("twin")
            item.add_marker(marker)
            yield item


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(session: Any, config: Any, items: list) -> None:
    """Add the scenario files' tests before the markers select (``-m``)."""
    folder = config.getoption("twin_scenarios")
    if not folder:
        return
    d = Path(folder)
    if not d.is_dir():
        raise pytest.UsageError(f"--twin-scenarios {folder}: not a directory")
    files = sorted(d.glob("*.toml"))
    if not files:
        raise pytest.UsageError(f"--twin-scenarios {folder}: holds no *.toml scenario file")
    for f in files:
        node = ScenarioFile.from_parent(session, path=f.resolve())
        items.extend(node.collect())
