"""A resolved scenario: the rig's sections and one :class:`StationConfig` per station.

The object tree is the configuration tree: ``sc.run`` is ``[run]``, ``sc.stations[i].controller``
is the station's ``[controller]`` (shared or from ``[stations.<name>.controller]``), and
:meth:`Scenario.to_dict` gives back the tree each station ran with. Built by
:func:`twin.config.resolve.resolve_scenario`; see :mod:`twin.config.registry` for the sections.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from twin.actuators.ema import EMAParams
from twin.actuators.sha import SHAParams
from twin.config.inputs import (
    DUTCommandParams,
    DUTFMUParams,
    MechanicsParams,
    PilotForceParams,
    RealtimeParams,
    ReferenceParams,
    RunParams,
    ValveCommandParams,
)
from twin.config.parts import KINDS
from twin.controllers.feedforward import EMAModelParams, FeedForwardParams, SHAModelParams
from twin.controllers.filters import EKFParams
from twin.controllers.force import ForceControllerParams
from twin.controllers.loader import (
    DIControllerParams,
    FrictionParams,
    ModelStickParams,
    StickParams,
)
from twin.core.errors import ScenarioError
from twin.flight.params import FlightParams, LoaderFlightParams, ManoeuvreParams, default_surfaces
from twin.hydraulics.circuit import CircuitParams
from twin.safety.loader_supervisor import LoaderSafetyParams
from twin.safety.supervisor import SafetyParams
from twin.sensors.models import SensorSet, StickSensorParams

__all__ = ["Scenario", "StationConfig", "section_value"]

#: section path -> (attribute of StationConfig, attribute inside it or "")
STATION_ATTRS: dict[str, tuple[str, str]] = {
    "mechanics": ("mechanics", ""),
    "controller": ("controller", ""),
    "reference": ("reference", ""),
    "valve_command": ("valve_command", ""),
    "hydraulics.oil": ("hydraulics", "oil"),
    "hydraulics.valve": ("hydraulics", "valve"),
    "hydraulics.cylinder": ("hydraulics", "cylinder"),
    "hydraulics.supply": ("hydraulics", "supply"),
    "hydraulics.bypass": ("hydraulics", "bypass"),
    "dut": ("dut_fmu", ""),
    "dut.command": ("dut_command", ""),
    "dut.ema": ("ema", ""),
    "dut.sha": ("sha", "controller"),
    "dut.sha.valve": ("sha", "hydraulics.valve"),
    "dut.sha.cylinder": ("sha", "hydraulics.cylinder"),
    "dut.sha.supply": ("sha", "hydraulics.supply"),
    "feedforward": ("feedforward", ""),
    "feedforward.ema_model": ("ema_model", ""),
    "feedforward.sha_model": ("sha_model", ""),
    "ekf": ("ekf", ""),
    "sensors.load_cell": ("sensors", "load_cell"),
    "sensors.pressure_a": ("sensors", "pressure_a"),
    "sensors.pressure_b": ("sensors", "pressure_b"),
    "sensors.dut_position": ("sensors", "dut_position"),
    "safety": ("safety", ""),
    "stick": ("stick", ""),
    "friction": ("friction", ""),
    "model_stick": ("model_stick", ""),
    "loader": ("loader", ""),
    "loader_safety": ("loader_safety", ""),
    "pilot": ("pilot", ""),
    "stick_sensors": ("stick_sensors", ""),
    "loader_flight": ("loader_flight", ""),
}


@dataclass(frozen=True)
class StationConfig:
    """Every parameter set one station runs with (the sections its part reads are
    ``sections``; the others hold their defaults and are never used)."""

    name: str
    part: str
    sections: tuple[str, ...] = ()
    surface: str = ""
    surface_sign: float = 1.0
    mechanics: MechanicsParams = field(default_factory=MechanicsParams)
    controller: ForceControllerParams = field(default_factory=ForceControllerParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    valve_command: ValveCommandParams = field(default_factory=ValveCommandParams)
    hydraulics: CircuitParams = field(default_factory=CircuitParams)
    dut_command: DUTCommandParams = field(default_factory=DUTCommandParams)
    dut_fmu: DUTFMUParams = field(default_factory=DUTFMUParams)
    ema: EMAParams = field(default_factory=EMAParams)
    sha: SHAParams = field(default_factory=SHAParams)
    feedforward: FeedForwardParams = field(default_factory=FeedForwardParams)
    ema_model: EMAModelParams = field(default_factory=EMAModelParams)
    sha_model: SHAModelParams = field(default_factory=SHAModelParams)
    ekf: EKFParams = field(default_factory=EKFParams)
    sensors: SensorSet = field(default_factory=SensorSet)
    safety: SafetyParams = field(default_factory=SafetyParams)
    stick: StickParams = field(default_factory=StickParams)
    friction: FrictionParams = field(default_factory=FrictionParams)
    model_stick: ModelStickParams = field(default_factory=ModelStickParams)
    loader: DIControllerParams = field(default_factory=DIControllerParams)
    loader_safety: LoaderSafetyParams = field(default_factory=LoaderSafetyParams)
    pilot: PilotForceParams = field(default_factory=PilotForceParams)
    stick_sensors: StickSensorParams = field(default_factory=StickSensorParams)
    loader_flight: LoaderFlightParams = field(default_factory=LoaderFlightParams)

    def section(self, path: str) -> Any:
        """The parameter set of section ``path`` (``"hydraulics.cylinder"``)."""
        return section_value(self, path)

    def to_dict(self) -> dict[str, Any]:
        """The station's sections as a nested dict (its part's sections only)."""
        out: dict[str, Any] = {"part": self.part}
        for path in self.sections:
            node = out
            *parents, last = path.split(".")
            for p in parents:
                node = node.setdefault(p, {})
            node.setdefault(last, {}).update(dataclasses.asdict(self.section(path)))
        return out


def section_value(st: StationConfig, path: str) -> Any:
    attr, inner = STATION_ATTRS[path]
    obj = getattr(st, attr)
    for name in inner.split(".") if inner else ():
        obj = getattr(obj, name)
    return obj


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: the rig's sections and its stations' configurations.

    With one station (every scenario but the mission), the station's sections read as the
    scenario's own: ``sc.controller`` is ``sc.stations[0].controller``.
    """

    name: str
    description: str
    station: str  # the MJCF part or rig the scenario runs on
    kind: str
    run: RunParams = field(default_factory=RunParams)
    flight: FlightParams = field(default_factory=FlightParams)
    manoeuvre: ManoeuvreParams = field(default_factory=ManoeuvreParams)
    surfaces: dict = field(default_factory=default_surfaces)
    realtime: RealtimeParams = field(default_factory=RealtimeParams)
    events: tuple = ()
    stations: tuple[StationConfig, ...] = ()
    source: str = ""
    #: the resolution: every key with its value, layer and origin (for ``twin show``)
    resolution: Any = field(default=None, compare=False, repr=False)

    def __getattr__(self, name: str) -> Any:
        # only called for names that are not fields: the single station's sections
        if name.startswith("__") or name in ("stations",):
            raise AttributeError(name)
        stations = object.__getattribute__(self, "stations")
        if name in StationConfig.__dataclass_fields__:
            if len(stations) == 1:
                return getattr(stations[0], name)
            raise AttributeError(
                f"scenario {self.name!r} has {len(stations)} stations: use "
                f".station(name).{name} ({', '.join(s.name for s in stations)})"
            )
        raise AttributeError(f"'Scenario' object has no attribute {name!r}")

    @property
    def station_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.stations)

    def station_config(self, name: str | None = None) -> StationConfig:
        """Station ``name`` (default: the only one)."""
        if name is None:
            if len(self.stations) != 1:
                raise ScenarioError(f"scenario {self.name!r} has several stations: name one")
            return self.stations[0]
        for s in self.stations:
            if s.name == name:
                return s
        raise ScenarioError(
            f"scenario {self.name!r} has no station {name!r}; known: "
            f"{', '.join(self.station_names)}"
        )

    def with_station(self, name: str | None = None, **sections: Any) -> Scenario:
        """A copy with station ``name``'s (default: the only one's) sections replaced, e.g.
        ``sc.with_station(loader=DIControllerParams(mode="open_loop"))``."""
        st = self.station_config(name)
        new = dataclasses.replace(st, **sections)
        return dataclasses.replace(
            self, stations=tuple(new if s is st else s for s in self.stations)
        )

    def to_dict(self) -> dict[str, Any]:
        """The resolved tree the run used (rig sections, events, each station's sections)."""
        d: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "station": self.station,
            "kind": self.kind,
            "run": dataclasses.asdict(self.run),
        }
        rig = KINDS[self.kind].rig_sections
        if "flight" in rig:
            d["flight"] = dataclasses.asdict(self.flight)
        if "manoeuvre" in rig:
            d["manoeuvre"] = dataclasses.asdict(self.manoeuvre)
        if "surfaces" in rig:
            d["surfaces"] = {k: dataclasses.asdict(v) for k, v in self.surfaces.items()}
        if "realtime" in rig:
            d["realtime"] = dataclasses.asdict(self.realtime)
        d["events"] = [dataclasses.asdict(e) for e in self.events]
        d["stations"] = {s.name: s.to_dict() for s in self.stations}
        return d
