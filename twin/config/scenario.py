"""Scenario files: schema, validation, loading by name with overrides.

A scenario is one TOML file under ``scenarios/``. Every section maps to a validated parameter
set; unknown keys, wrong types, out-of-range values and inconsistent fields are reported as one
:class:`~twin.core.errors.ScenarioError` line naming the key path, the value and the unit.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from twin.actuators.ema import EMAParams
from twin.actuators.sha import (
    SHAControllerParams,
    SHACylinderParams,
    SHAParams,
    SHAServoValveParams,
    SHASupplyParams,
)
from twin.controllers.feedforward import EMAModelParams, FeedForwardParams, SHAModelParams
from twin.controllers.filters import EKFParams
from twin.controllers.force import ForceControllerParams
from twin.controllers.loader import (
    DIControllerParams,
    FrictionParams,
    ModelStickParams,
    StickParams,
)
from twin.core.errors import ParameterError, ScenarioError
from twin.core.params import ParamSet, param
from twin.flight.hinge_moments import SurfaceParams
from twin.flight.params import FlightParams, LoaderFlightParams, ManoeuvreParams, default_surfaces
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.params import (
    BypassValveParams,
    CylinderParams,
    OilParams,
    ServoValveParams,
    SupplyParams,
)
from twin.safety.events import KIND_NAMES as EVENT_KINDS
from twin.safety.events import EventParams
from twin.safety.loader_events import LOADER_KIND_NAMES as LOADER_EVENT_KINDS
from twin.safety.loader_events import LoaderEventParams
from twin.safety.loader_supervisor import LoaderSafetyParams
from twin.safety.supervisor import SafetyParams
from twin.sensors.models import (
    LoadCellSensorParams,
    PositionSensorParams,
    PressureSensorParams,
    SensorSet,
    StickSensorParams,
)

__all__ = [
    "MechanicsParams",
    "ReferenceParams",
    "RunParams",
    "Scenario",
    "ValveCommandParams",
    "list_scenarios",
    "load_scenario",
    "parse_overrides",
    "scenario_dirs",
]

KINDS = ("locked_step", "open_loop", "dut_step", "dut_sine", "mission", "stick")
SHA_SIDE_GAIN_1_N = 1.56e-5  # twin design, 60 deg phase margin (tests/unit/test_linear_design)


@dataclass(frozen=True)
class RunParams(ParamSet):
    """Clock and logging of a run."""

    duration_s: float = param(0.1, "s", "scenario", gt=0.0, le=1.0e5)
    physics_dt_s: float = param(1.0e-4, "s", "[AL] 3.3: 0.1 ms base rate", gt=0.0, le=1.0e-3)
    control_dt_s: float = param(
        1.0e-4, "s", "[AL] 3.3: controllers at 10 kHz (Speedgoat IO133)", gt=0.0, le=1.0e-2
    )
    log_rate_hz: float = param(10000.0, "Hz", "scenario", gt=0.0)
    chunk_s: float = param(
        0.2,
        "s",
        "assumed: the compiled loop runs a chunk at a time, then Python logs, checks and "
        "updates the views; the bound keeps the chunk's buffers small",
        gt=0.0,
        le=10.0,
    )
    seed: int = param(0, "", "scenario: seed of every random source", kind=int, ge=0)
    replay_rate_hz: float = param(
        100.0, "Hz", "assumed: MuJoCo state recorded for replays (replay.h5)", gt=0.0
    )
    force_error_limit_n: float = param(
        35.0e3,
        "N",
        "assumed: a force error this large (near the DUTs' 40 kN stall) means the force loop "
        "has lost control; the run stops as diverged",
        gt=0.0,
    )

    def _check(self) -> None:
        ratio = self.control_dt_s / self.physics_dt_s
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            self._fail(
                "control_dt_s",
                f"must be a whole multiple of physics_dt_s = {self.physics_dt_s!r} s",
            )
        log_ratio = 1.0 / (self.log_rate_hz * self.physics_dt_s)
        if abs(log_ratio - round(log_ratio)) > 1e-6 * log_ratio or round(log_ratio) < 1:
            self._fail("log_rate_hz", "must divide the physics rate 1/physics_dt_s exactly")


@dataclass(frozen=True)
class MechanicsParams(ParamSet):
    """Rig mechanics set from parameters onto the MJCF model at build time."""

    load_cell_stiffness_n_m: float = param(
        1.0e8, "N/m", "assumed: SPEC 2.1 order 1e8 N/m (strain-gauge load cell + clevis)", gt=0.0
    )
    load_cell_damping_ratio: float = param(
        0.2,
        "1",
        "assumed: damping ratio of the rod ringing against the pinned load cell (0.92 kHz)",
        ge=0.0,
        le=2.0,
    )
    dut_locked: bool = param(True, "", "scenario: actuator under test locked", kind=bool)
    gravity_on: bool = param(True, "", "scenario", kind=bool)


@dataclass(frozen=True)
class ReferenceParams(ParamSet):
    """Force reference [N] as a function of time."""

    type: str = param(
        "steps", "", "scenario", kind=str, choices=("steps", "table", "sine", "dut_position")
    )
    times_s: tuple = param((0.0,), "s", "scenario: breakpoints", kind=tuple, ge=0.0)
    force_n: tuple = param((0.0,), "N", "scenario: level from each breakpoint on", kind=tuple)
    force_per_dut_position_n_m: float = param(
        0.0,
        "N/m",
        "[AL] 5.2: load on the DUT proportional to its measured position (type dut_position),"
        " opposing its extension like an aerodynamic spring; the load cylinder's reference is"
        " this DUT-side force times the DUT-to-load lever ratio R ([AL] eq. 28)",
        ge=0.0,
    )
    amplitude_n: float = param(0.0, "N", "scenario: sine amplitude")
    offset_n: float = param(0.0, "N", "scenario: sine offset")
    frequency_hz: float = param(1.0, "Hz", "scenario: sine frequency", gt=0.0)
    start_s: float = param(0.0, "s", "scenario: sine start", ge=0.0)

    def _check(self) -> None:
        if len(self.times_s) != len(self.force_n):
            self._fail("force_n", f"must have as many entries as times_s ({len(self.times_s)})")
        if any(b <= a for a, b in zip(self.times_s, self.times_s[1:], strict=False)):
            self._fail("times_s", "must increase strictly")


@dataclass(frozen=True)
class DUTCommandParams(ParamSet):
    """Position command [m] of the actuator under test."""

    type: str = param("steps", "", "scenario", kind=str, choices=("steps", "table", "sine"))
    times_s: tuple = param((0.0,), "s", "scenario: breakpoints", kind=tuple, ge=0.0)
    position_m: tuple = param((0.0,), "m", "scenario: level from each breakpoint on", kind=tuple)
    amplitude_m: float = param(0.0, "m", "scenario: sine amplitude", ge=0.0, le=0.1)
    offset_m: float = param(0.0, "m", "scenario: sine offset", ge=-0.1, le=0.1)
    frequency_hz: float = param(1.0, "Hz", "scenario: sine frequency", gt=0.0)
    start_s: float = param(0.0, "s", "scenario: sine start", ge=0.0)

    def _check(self) -> None:
        if len(self.times_s) != len(self.position_m):
            self._fail("position_m", f"must have as many entries as times_s ({len(self.times_s)})")
        if any(b <= a for a, b in zip(self.times_s, self.times_s[1:], strict=False)):
            self._fail("times_s", "must increase strictly")
        if any(abs(x) > 0.1 for x in self.position_m):
            self._fail("position_m", "must stay within +-0.1 m")


@dataclass(frozen=True)
class PilotForceParams(ParamSet):
    """The pilot's push at the grip [N] (a pulse, optionally repeated)."""

    force_n: float = param(20.0, "N", "scenario: pulse amplitude (push forward > 0)")
    start_s: float = param(0.2, "s", "scenario", ge=0.0)
    duration_s: float = param(0.1, "s", "scenario: short-acting < 0.3 s, long-acting > 1 s",
                              gt=0.0)  # fmt: skip
    open_loop_current_a: float = param(0.0, "A", "identification: sine current amplitude")
    open_loop_frequency_hz: float = param(0.5, "Hz", "identification: sine frequency", gt=0.0)


@dataclass(frozen=True)
class ValveCommandParams(ParamSet):
    """Open-loop valve command [1] (controller.mode = 'open_loop')."""

    amplitude: float = param(0.0, "1", "scenario: sine amplitude", ge=-1.5, le=1.5)
    offset: float = param(0.0, "1", "scenario", ge=-1.5, le=1.5)
    frequency_hz: float = param(1.0, "Hz", "scenario", gt=0.0)
    start_s: float = param(0.0, "s", "scenario", ge=0.0)


_HYD = {
    "oil": OilParams,
    "valve": ServoValveParams,
    "cylinder": CylinderParams,
    "supply": SupplyParams,
    "bypass": BypassValveParams,
}
_SECTIONS = {
    "run": RunParams,
    "mechanics": MechanicsParams,
    "controller": ForceControllerParams,
    "reference": ReferenceParams,
    "valve_command": ValveCommandParams,
    "ekf": EKFParams,
    "flight": FlightParams,
    "manoeuvre": ManoeuvreParams,
    "stick": StickParams,
    "friction": FrictionParams,
    "model_stick": ModelStickParams,
    "loader": DIControllerParams,
    "safety": SafetyParams,
    "loader_safety": LoaderSafetyParams,
}
_SENSORS = {
    "load_cell": LoadCellSensorParams,
    "pressure_a": PressureSensorParams,
    "pressure_b": PressureSensorParams,
    "dut_position": PositionSensorParams,
}
_SHA_HYD = {"valve": SHAServoValveParams, "cylinder": SHACylinderParams, "supply": SHASupplyParams}
_TOP = {
    "name", "description", "station", "kind", "hydraulics", "dut", "feedforward", "sensors",
    "surfaces", "pilot", "stick_sensors", "loader_flight", "events", *_SECTIONS,
}  # fmt: skip

#: Station defaults applied before a scenario's own values (dotted keys), with their sources.
STATION_DEFAULTS: dict[str, dict[str, Any]] = {
    "ema_station": {
        # assumed: the rig's passive force limiter, cross-port relief at 165 bar x 1.94e-3 m^2
        # = 32.0 kN, 80 % of the DUTs' 40 kN ([AL] 3.2) through the 1:1 lever (the margin
        # covers the load cell's ringing on a hard-over: +3 kN, tests/physics/test_safety.py)
        "hydraulics.cylinder.cross_port_relief_pa": 165.0e5,
    },
    "iron_bird": {},
    "stick": {},
    "sha_station": {
        # [AL] 3.3: SHA-side load cylinder effective piston area
        "hydraulics.cylinder.piston_area_a_m2": 0.001159,
        "hydraulics.cylinder.piston_area_b_m2": 0.001159,
        # assumed: total volume at mid-stroke 2.9e-4 m^3 as on the EMA side ([AL] 5.2 basic)
        "hydraulics.cylinder.dead_volume_a_m3": 8.705e-5,
        "hydraulics.cylinder.dead_volume_b_m3": 8.705e-5,
        # twin design at the same margins as the EMA side (60 deg phase margin), see
        # tests/unit/test_linear_design.py
        "controller.proportional_gain_1_n": SHA_SIDE_GAIN_1_N,
        # assumed: the force limiter at 80 % of the DUTs' 40 kN through the 1:2 lever
        # (20 kN on the load side): 0.8 x 20 kN / 1.159e-3 m^2 = 138 bar
        "hydraulics.cylinder.cross_port_relief_pa": 138.0e5,
    },
    "load_cylinder": {},
}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario."""

    name: str
    description: str
    station: str
    kind: str
    run: RunParams = field(default_factory=RunParams)
    mechanics: MechanicsParams = field(default_factory=MechanicsParams)
    controller: ForceControllerParams = field(default_factory=ForceControllerParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    valve_command: ValveCommandParams = field(default_factory=ValveCommandParams)
    hydraulics: CircuitParams = field(default_factory=CircuitParams)
    dut_command: DUTCommandParams = field(default_factory=DUTCommandParams)
    ema: EMAParams = field(default_factory=EMAParams)
    sha: SHAParams = field(default_factory=SHAParams)
    feedforward: FeedForwardParams = field(default_factory=FeedForwardParams)
    ema_model: EMAModelParams = field(default_factory=EMAModelParams)
    sha_model: SHAModelParams = field(default_factory=SHAModelParams)
    ekf: EKFParams = field(default_factory=EKFParams)
    sensors: SensorSet = field(default_factory=SensorSet)
    flight: FlightParams = field(default_factory=FlightParams)
    manoeuvre: ManoeuvreParams = field(default_factory=ManoeuvreParams)
    surfaces: dict = field(default_factory=default_surfaces)
    stick: StickParams = field(default_factory=StickParams)
    friction: FrictionParams = field(default_factory=FrictionParams)
    model_stick: ModelStickParams = field(default_factory=ModelStickParams)
    loader: DIControllerParams = field(default_factory=DIControllerParams)
    safety: SafetyParams = field(default_factory=SafetyParams)
    loader_safety: LoaderSafetyParams = field(default_factory=LoaderSafetyParams)
    events: tuple = ()
    pilot: Any = None
    stick_sensors: Any = None
    loader_flight: Any = None
    friction_table: Any = None
    source: str = ""

    def __post_init__(self) -> None:

        for name, cls in (("pilot", PilotForceParams), ("stick_sensors", StickSensorParams),
                          ("loader_flight", LoaderFlightParams)):  # fmt: skip
            if getattr(self, name) is None:
                object.__setattr__(self, name, cls())

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (the TOML structure), for summaries."""
        d: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "station": self.station,
            "kind": self.kind,
        }
        other = "safety" if self.kind == "stick" else "loader_safety"
        for sec in _SECTIONS:
            if sec != other:  # the other kind's supervisor: refused in its files, not listed
                d[sec] = dataclasses.asdict(getattr(self, sec))
        d["hydraulics"] = {k: dataclasses.asdict(getattr(self.hydraulics, k)) for k in _HYD}
        d["dut"] = {
            "command": dataclasses.asdict(self.dut_command),
            "ema": dataclasses.asdict(self.ema),
            "sha": {
                **dataclasses.asdict(self.sha.controller),
                **{k: dataclasses.asdict(getattr(self.sha.hydraulics, k)) for k in _SHA_HYD},
            },
        }
        d["sensors"] = {k: dataclasses.asdict(getattr(self.sensors, k)) for k in _SENSORS}
        d["surfaces"] = {k: dataclasses.asdict(v) for k, v in self.surfaces.items()}
        d["events"] = [dataclasses.asdict(e) for e in self.events]
        d["feedforward"] = {
            **dataclasses.asdict(self.feedforward),
            "ema_model": dataclasses.asdict(self.ema_model),
            "sha_model": dataclasses.asdict(self.sha_model),
        }
        return d


def scenario_dirs() -> list[Path]:
    """Folders searched for scenarios by name: $TWIN_SCENARIO_PATH, then the shipped ones."""
    dirs = [Path(p) for p in os.environ.get("TWIN_SCENARIO_PATH", "").split(os.pathsep) if p]
    dirs.append(Path(__file__).resolve().parents[2] / "scenarios")
    return dirs


def list_scenarios() -> dict[str, Path]:
    """Shipped and user scenarios by name."""
    found: dict[str, Path] = {}
    for d in scenario_dirs():
        if d.is_dir():
            for p in sorted(d.glob("*.toml")):
                found.setdefault(p.stem, p)
    return found


def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(f"scenario file {str(p)!r} does not exist")
        return p
    known = list_scenarios()
    if str(name_or_path) not in known:
        raise ScenarioError(
            f"unknown scenario {str(name_or_path)!r}; known: {', '.join(sorted(known))}"
        )
    return known[str(name_or_path)]


def _build(cls: type, data: Any, path: str) -> Any:
    if not isinstance(data, dict):
        raise ScenarioError(f"{path} must be a table, got {data!r}")
    names = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            raise ScenarioError(
                f"unknown key {path}.{key!s}; known keys of [{path}]: {', '.join(sorted(names))}"
            )
    try:
        return cls(**data)
    except ParameterError as e:
        # "ClassName.field = value unit: why" -> "path.field = value unit: why"
        msg = str(e)
        head, _, rest = msg.partition(".")
        if head == cls.__name__ and rest:
            msg = f"{path}.{rest}"
        raise ScenarioError(msg) from None
    except TypeError as e:
        raise ScenarioError(f"{path}: {e}") from None


def _set_path(data: dict[str, Any], dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    node = data
    for p in parts[:-1]:
        nxt = node.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise ScenarioError(f"override {dotted!r}: {p!r} is not a table")
        node = nxt
    node[parts[-1]] = value


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """``["a.b=1", "c=\"x\""]`` -> ``{"a.b": 1, "c": "x"}``; values are TOML (bare text is a
    string)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"override {item!r} must look like key=value")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        out[key] = value
    return out


def _split(data: Any, path: str, nested: set[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    if not isinstance(data, dict):
        raise ScenarioError(f"{path} must be a table, got {data!r}")
    flat = {k: v for k, v in data.items() if k not in nested}
    sub = {k: v for k, v in data.items() if k in nested}
    return flat, sub


def _build_dut(data: Any) -> dict[str, Any]:
    flat, sub = _split(data, "dut", {"command", "ema", "sha"})
    for key in flat:
        raise ScenarioError(f"unknown key dut.{key}; known tables: dut.command, dut.ema, dut.sha")
    kw: dict[str, Any] = {}
    if "command" in sub:
        kw["dut_command"] = _build(DUTCommandParams, sub["command"], "dut.command")
    if "ema" in sub:
        kw["ema"] = _build(EMAParams, sub["ema"], "dut.ema")
    if "sha" in sub:
        sflat, ssub = _split(sub["sha"], "dut.sha", set(_SHA_HYD))
        ctl = _build(SHAControllerParams, sflat, "dut.sha")
        hyd = {k: _build(cls, ssub.get(k, {}), f"dut.sha.{k}") for k, cls in _SHA_HYD.items()}
        try:
            kw["sha"] = SHAParams(hydraulics=CircuitParams(**hyd), controller=ctl)
        except ParameterError as e:
            raise ScenarioError(f"dut.sha: {e}") from None
    return kw


def _build_ff(data: Any) -> dict[str, Any]:
    flat, sub = _split(data, "feedforward", {"ema_model", "sha_model"})
    kw: dict[str, Any] = {"feedforward": _build(FeedForwardParams, flat, "feedforward")}
    if "ema_model" in sub:
        kw["ema_model"] = _build(EMAModelParams, sub["ema_model"], "feedforward.ema_model")
    if "sha_model" in sub:
        kw["sha_model"] = _build(SHAModelParams, sub["sha_model"], "feedforward.sha_model")
    return kw


def _merge_defaults(data: dict[str, Any]) -> dict[str, Any]:
    """Station defaults under the scenario's own values."""
    defaults = STATION_DEFAULTS.get(data.get("station", ""), {})
    out: dict[str, Any] = {}
    for key, value in defaults.items():
        _set_path(out, key, value)

    def merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
        for k, v in b.items():
            if isinstance(v, dict) and isinstance(a.get(k), dict):
                merge(a[k], v)
            else:
                a[k] = v
        return a

    return merge(out, data)


def scenario_from_dict(data: dict[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a nested dict (TOML structure) into a :class:`Scenario`."""
    for key in data:
        if key not in _TOP:
            raise ScenarioError(f"unknown key {key!s}; known top-level keys: {sorted(_TOP)}")
    for key in ("name", "station", "kind"):
        if key not in data:
            raise ScenarioError(f"missing key {key!r}")
    for key in ("name", "description", "station", "kind"):
        if key in data and not isinstance(data[key], str):
            raise ScenarioError(f"{key} = {data[key]!r}: must be a string")
    if data["kind"] not in KINDS:
        raise ScenarioError(f"kind = {data['kind']!r}: must be one of {list(KINDS)}")
    from twin.mjcf import mjcf_path

    try:
        mjcf_path(data["station"])
    except ParameterError as e:
        raise ScenarioError(f"station = {data['station']!r}: {e}") from None
    data = _merge_defaults(data)
    kw: dict[str, Any] = {}
    for sec, cls in _SECTIONS.items():
        if sec in data:
            kw[sec] = _build(cls, data[sec], sec)
    if "dut" in data:
        kw.update(_build_dut(data["dut"]))
    if "feedforward" in data:
        kw.update(_build_ff(data["feedforward"]))

    for sec, cls in (("pilot", PilotForceParams), ("stick_sensors", StickSensorParams),
                     ("loader_flight", LoaderFlightParams)):  # fmt: skip
        if sec in data:
            kw[sec] = _build(cls, data[sec], sec)
    stick = data["kind"] == "stick"
    if "safety" in data and stick:
        raise ScenarioError(
            "safety: [safety] is the air-load stations' supervisor; the control loader "
            "(kind = 'stick') takes [loader_safety]"
        )
    if "loader_safety" in data and not stick:
        raise ScenarioError(
            f"loader_safety: [loader_safety] is the control loader's supervisor (kind = "
            f"'stick'); kind = {data['kind']!r} takes [safety]"
        )
    if "events" in data:
        evs = data["events"]
        if not isinstance(evs, list):
            raise ScenarioError(f"events must be an array of tables ([[events]]), got {evs!r}")
        cls, own, other = ((LoaderEventParams, LOADER_EVENT_KINDS, EVENT_KINDS) if stick
                           else (EventParams, EVENT_KINDS, LOADER_EVENT_KINDS))  # fmt: skip
        for n, e in enumerate(evs):
            kind = e.get("kind") if isinstance(e, dict) else None
            if isinstance(kind, str) and kind not in own and kind in other:
                what = "an air-load station event" if stick else "a control-loader event"
                raise ScenarioError(
                    f"events[{n}].kind = {kind!r}: {what}, not for kind = {data['kind']!r}; "
                    f"known: {', '.join(own)}"
                )
        kw["events"] = tuple(_build(cls, e, f"events[{n}]") for n, e in enumerate(evs))
    if "surfaces" in data:
        surf = data["surfaces"]
        if not isinstance(surf, dict):
            raise ScenarioError(f"surfaces must be a table, got {surf!r}")
        base = default_surfaces()
        for key, value in surf.items():
            if key not in base:
                raise ScenarioError(f"unknown key surfaces.{key}; known: {', '.join(base)}")
            if not isinstance(value, dict):
                raise ScenarioError(f"surfaces.{key} must be a table, got {value!r}")
            merged = {**dataclasses.asdict(base[key]), **value}
            base[key] = _build(SurfaceParams, merged, f"surfaces.{key}")
        kw["surfaces"] = base
    if "sensors" in data:
        sens = data["sensors"]
        if not isinstance(sens, dict):
            raise ScenarioError(f"sensors must be a table, got {sens!r}")
        skw = {}
        for key, value in sens.items():
            if key not in _SENSORS:
                raise ScenarioError(
                    f"unknown key sensors.{key}; known: {', '.join(sorted(_SENSORS))}"
                )
            skw[key] = _build(_SENSORS[key], value, f"sensors.{key}")
        kw["sensors"] = SensorSet(**skw)
    hyd = data.get("hydraulics", {})
    if not isinstance(hyd, dict):
        raise ScenarioError(f"hydraulics must be a table, got {hyd!r}")
    hkw = {}
    for key, value in hyd.items():
        if key not in _HYD:
            raise ScenarioError(f"unknown key hydraulics.{key}; known: {', '.join(sorted(_HYD))}")
        hkw[key] = _build(_HYD[key], value, f"hydraulics.{key}")
    try:
        circuit = CircuitParams(**hkw)
    except ParameterError as e:
        raise ScenarioError(f"hydraulics: {e}") from None
    return Scenario(
        name=data["name"],
        description=data.get("description", ""),
        station=data["station"],
        kind=data["kind"],
        hydraulics=circuit,
        source=source,
        **kw,
    )


def load_scenario(
    name_or_path: str | Path, overrides: dict[str, Any] | list[str] | None = None
) -> Scenario:
    """Load a scenario by name (``twin list``) or path, apply dotted-key overrides, validate.

    Examples
    --------
    >>> sc = load_scenario("ema-locked-step", {"run.duration_s": 0.05})
    """
    path = _resolve(name_or_path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{path.name}: not valid TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{path.name}: not valid TOML: {e}") from None
    if isinstance(overrides, list):
        overrides = parse_overrides(overrides)
    for key, value in (overrides or {}).items():
        _set_path(data, key, value)
    return scenario_from_dict(data, source=str(path))
