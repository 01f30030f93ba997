"""What the twin's FMUs are and need, without pythonfmu: the kinds an FMU can hold, what the
importing side needs, and the refusal of a scenario an FMU cannot hold."""

from __future__ import annotations

from typing import Any

from twin.core.errors import ScenarioError

__all__ = ["NEEDS", "STATION_KINDS", "check_exportable"]

#: what an FMU of the twin needs on the importing side (model description and README)
NEEDS = (
    "Needs on the importing side: a Python 3.11+ with the Iron Bird twin installed "
    "(pip install twin, with its dependencies: numpy, numba, mujoco, ...); the FMU runs the "
    "twin in the importing tool's process through pythonfmu (which it carries)."
)
#: the kinds an FMU can hold: one air-load station
STATION_KINDS = ("locked_step", "open_loop", "dut_step", "dut_sine")


def check_exportable(sc: Any) -> None:
    """Refuse, with one line, a scenario an FMU cannot hold."""
    if sc.kind not in STATION_KINDS:
        raise ScenarioError(f"kind = {sc.kind!r}: an FMU holds one air-load station (kinds "
                            f"{', '.join(STATION_KINDS)})")  # fmt: skip
    if sc.realtime.pace or sc.realtime.io:
        raise ScenarioError("realtime: an FMU is stepped by its importer, not paced or "
                            "exchanging packets itself")  # fmt: skip
    if sc.stations[0].dut_fmu.fmu:
        raise ScenarioError("dut.fmu: an exported station runs its part's own DUT")
