"""Iron Bird digital twin: air-load stations, actuators under test, hydraulics, controllers.

Quick use::

    import twin
    out = twin.run("ema-locked-step", {"controller.proportional_gain_1_n": 1.2e-5})
    res = out.results                      # channels as arrays, with units
    res["ema.force_meas"], res.unit("ema.force_meas")

The names below are imported on first use, so that ``import twin`` (and the tools that import
one of its lower layers, such as ``python -m twin.core.layout``) stays cheap.
"""

from __future__ import annotations

import importlib
import os
from typing import Any

# Offscreen rendering without a display (MuJoCo picks its GL backend when it is imported)
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

_EXPORTS = {
    "DivergenceError": "twin.core.errors",
    "ParameterError": "twin.core.errors",
    "ScenarioError": "twin.core.errors",
    "TwinError": "twin.core.errors",
    "Results": "twin.io.results",
    "load_results": "twin.io.results",
    "read_summary": "twin.io.results",
    "Scenario": "twin.config.scenario",
    "list_scenarios": "twin.config",
    "load_scenario": "twin.config",
    "run": "twin.api",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'twin' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
