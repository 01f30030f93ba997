"""Scenario configuration: the section registry, station parts and kinds, resolution of a
scenario file with its overrides into a validated :class:`Scenario`."""

from twin.config.files import (
    list_scenarios,
    load_scenario,
    parse_overrides,
    scenario_dirs,
    scenario_from_dict,
)
from twin.config.scenario import Scenario, StationConfig

__all__ = [
    "Scenario",
    "StationConfig",
    "list_scenarios",
    "load_scenario",
    "parse_overrides",
    "scenario_dirs",
    "scenario_from_dict",
]
