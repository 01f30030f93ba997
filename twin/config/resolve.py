"""From a scenario tree (TOML) and overrides to a validated :class:`~twin.config.scenario.Scenario`.

Every leaf of the tree is a key: ``<section>.<field>`` shared by the rig's stations (or rig-wide
for ``[run]``, ``[flight]``, ...), ``stations.<name>.<section>.<field>`` for one station. A
station's value comes from the highest of these layers (lowest first): the component's default,
the part's default, the kind's default, the scenario's shared section, its station section,
``--set`` of the shared key, ``--set`` of the station key (:mod:`twin.config.parts`). Every key
that is *set* (in the file, an extended file or ``--set``) must be used: a key that no station
reads, that its part has no use for, or that another setting makes idle
(:data:`twin.config.registry.RULES`) is refused with one line naming it, its value and unit,
and why. Unknown keys get a "did you mean".
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from twin.actuators.sha import SHAParams
from twin.config.parts import KINDS, PARTS, RIGS, Default, RigStation, station_name
from twin.config.registry import (
    RIG_FIELDS,
    RIG_RULES,
    RIG_SCOPE,
    RULES,
    SECTIONS,
    did_you_mean,
    section_fields,
)
from twin.config.scenario import Scenario, StationConfig
from twin.core.errors import ParameterError, ScenarioError, shown
from twin.core.params import MAX_CHARS
from twin.flight.params import default_surfaces
from twin.hydraulics.circuit import CircuitParams
from twin.io.rundir import check_plain_name
from twin.safety.events import KIND_NAMES, EventParams
from twin.safety.loader_events import LOADER_KIND_NAMES, LoaderEventParams
from twin.sensors.models import SensorSet

__all__ = ["LAYERS", "META", "Leaf", "Resolution", "flatten", "resolve_scenario"]

META = ("name", "description", "station", "kind", "extends")
#: layers of a value, lowest first
LAYERS = ("default", "part", "kind", "shared", "station", "set", "set_station")
_SET_LAYERS = frozenset(("shared", "station", "set", "set_station"))
MAX_EVENTS = 10_000


@dataclass(frozen=True)
class Leaf:
    """One value of the tree and where it came from (file and section, or ``--set``)."""

    value: Any
    origin: str


@dataclass
class Resolution:
    """Every key of a resolved scenario: ``keys[(station or "", section, field)]`` is the list
    of (layer, :class:`Leaf`) from lowest to highest; the last one is the value used."""

    keys: dict[tuple[str, str, str], list[tuple[str, Leaf]]] = field(default_factory=dict)
    #: keys that are set but idle because a later layer switched what they belong to
    idle: dict[tuple[str, str, str], str] = field(default_factory=dict)

    def layers(self, station: str, section: str, name: str) -> list[tuple[str, Leaf]]:
        return self.keys.get((station, section, name), [])

    def winner(self, station: str, section: str, name: str) -> tuple[str, Leaf] | None:
        lay = self.layers(station, section, name)
        return lay[-1] if lay else None


def _fmt(value: Any, unit: str) -> str:
    u = f" {unit}" if unit not in ("", "1") else ""
    return f"{shown(value)}{u}"


def flatten(tree: dict[str, Any], origin: str, prefix: str = "") -> dict[str, Leaf]:
    """Leaves of a (sub)tree as dotted keys; tables recurse, everything else is a value."""
    out: dict[str, Leaf] = {}
    for k, v in tree.items():
        if not isinstance(k, str):
            raise ScenarioError(f"{prefix}{k!r}: keys must be strings")
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            if not v:
                out[key] = Leaf(v, origin)  # an empty table is refused where it is classified
            out.update(flatten(v, origin, key + "."))
        else:
            out[key] = Leaf(v, origin)
    return out


def _split_key(key: str) -> tuple[str, str]:
    """(section, field) of a dotted key: the longest known section prefix."""
    parts = key.split(".")
    for n in range(len(parts) - 1, 0, -1):
        sec = ".".join(parts[:n])
        if sec in SECTIONS:
            if n != len(parts) - 1:
                raise ScenarioError(
                    f"unknown key {key}: [{sec}] has fields, not tables"
                    f"{did_you_mean(key, _all_keys())}"
                )
            return sec, parts[-1]
    raise ScenarioError(f"unknown key {key}{did_you_mean(key, _all_keys())}")


def _check_rig_used(sets: dict[str, Any], kind: str, res: Resolution) -> None:
    """Refuse a set rig-wide key that the kind or another rig-wide choice leaves idle."""
    for rule in RIG_RULES:
        if rule.when(sets, kind):
            continue
        for name in rule.fields:
            layer, leaf = res.keys[("", rule.section, name)][-1]
            if layer not in _SET_LAYERS:
                continue
            if rule.on and max(_layer_of(res, "", s) for s in rule.on) > LAYERS.index(layer):
                res.idle[("", rule.section, name)] = rule.why
                continue
            unit = section_fields(rule.section)[name].metadata["unit"]
            raise ScenarioError(f"{rule.section}.{name} = {_fmt(leaf.value, unit)}: {rule.why}")


def _check_table(key: str) -> None:
    parts = key.split(".")
    if parts[0] == "stations":
        parts = parts[2:]
    name = ".".join(parts)
    if not name or any(p == name or p.startswith(name + ".") for p in SECTIONS):
        return
    raise ScenarioError(f"unknown table [{key}]{did_you_mean(name, list(SECTIONS))}")


def _all_keys() -> list[str]:
    return [f"{p}.{f}" for p in SECTIONS for f in section_fields(p)]


def _check_field(section: str, name: str, key: str) -> None:
    fields = section_fields(section)
    if name not in fields:
        hint = did_you_mean(name, list(fields))
        raise ScenarioError(
            f"unknown key {key}{hint}"
            + ("" if hint else f" (known keys of [{section}]: {', '.join(sorted(fields))})")
        )


# ---- the layers -----------------------------------------------------------------------------
@dataclass
class _Tree:
    """The parsed layers of one scenario: meta keys, shared and station leaves, events."""

    meta: dict[str, Leaf]
    shared: dict[tuple[str, str], Leaf]
    station: dict[tuple[str, str, str], Leaf]
    events: tuple[Any, str] | None  # (list, origin)


def _classify(leaves: dict[str, Leaf], what: str) -> _Tree:
    meta: dict[str, Leaf] = {}
    shared: dict[tuple[str, str], Leaf] = {}
    station: dict[tuple[str, str, str], Leaf] = {}
    events = None
    for key, leaf in leaves.items():
        head = key.split(".", 1)[0]
        if key in META:
            meta[key] = leaf
            continue
        if key == "events":
            events = (leaf.value, leaf.origin)
            continue
        if head == "events":
            raise ScenarioError("events must be an array of tables ([[events]]), got a table")
        if isinstance(leaf.value, dict):  # an empty table sets nothing: its name must exist
            _check_table(key)
            continue
        if head == "stations":
            parts = key.split(".")
            if len(parts) < 4:
                raise ScenarioError(
                    f"{key}: station sections are [stations.<name>.<section>], e.g. "
                    "[stations.ohl.controller]"
                )
            name, rest = parts[1], ".".join(parts[2:])
            sec, fld = _split_key(rest)
            _check_field(sec, fld, key)
            if sec in RIG_SCOPE:
                raise ScenarioError(
                    f"{key}: [{sec}] is the rig's, not a station's; set it in [{sec}]"
                )
            if f"{sec}.{fld}" in RIG_FIELDS:
                raise ScenarioError(
                    f"{key}: {RIG_FIELDS[sec + '.' + fld]}; set it in [{sec}] for the rig"
                )
            station[(name, sec, fld)] = leaf
            continue
        sec, fld = _split_key(key)
        _check_field(sec, fld, key)
        shared[(sec, fld)] = leaf
    return _Tree(meta, shared, station, events)


def _stations_of(station: str, kind: str) -> tuple[RigStation, ...]:
    if station in RIGS:
        return RIGS[station].stations
    return (RigStation(station_name(station), station),)


def _check_meta(meta: dict[str, Any]) -> tuple[str, str, str, str]:
    for key in ("name", "station", "kind"):
        if key not in meta:
            raise ScenarioError(f"missing key {key!r}")
    for key in ("name", "description", "station", "kind"):
        if key in meta and not isinstance(meta[key], str):
            raise ScenarioError(f"{key} = {shown(meta[key])}: must be a string")
    check_plain_name("name", meta["name"])
    if len(meta.get("description", "")) > MAX_CHARS:
        raise ScenarioError(
            f"description = {shown(meta['description'])}: must be at most {MAX_CHARS} characters"
        )
    kind, station = meta["kind"], meta["station"]
    if kind not in KINDS:
        raise ScenarioError(f"kind = {shown(kind)}: must be one of {list(KINDS)}")
    k = KINDS[kind]
    if not k.runs_on(station):
        known = [*k.rigs, *k.parts]
        if station not in PARTS and station not in RIGS:
            raise ScenarioError(
                f"station = {shown(station)}: not a station part or rig; known: "
                f"{', '.join([*PARTS, *RIGS])}"
            )
        raise ScenarioError(
            f"station = {shown(station)}: kind = {shown(kind)} runs on {', '.join(known)}"
        )
    return meta["name"], meta.get("description", ""), station, kind


# ---- building the parameter sets ------------------------------------------------------------
def _key(st: str, section: str, name: str, layer: str) -> str:
    if layer in ("station", "set_station"):
        return f"stations.{st}.{section}.{name}"
    return f"{section}.{name}"


def _where(st: str, section: str, name: str, layer: str, leaf: Leaf) -> str:
    key = _key(st, section, name, layer)
    return f"{key} ({leaf.origin})" if layer in ("default", "part", "kind") else key


def _build(cls: type, section: str, values: dict[str, tuple[str, Leaf]], st: str) -> Any:
    kwargs = {n: lf.value for n, (_, lf) in values.items()}
    try:
        return cls(**kwargs)
    except ParameterError as e:
        # "ClassName.field = value unit: why" -> "<key> = value unit: why"
        msg = str(e)
        head, _, rest = msg.partition(".")
        name, _, tail = rest.partition(" = ")
        if head == cls.__name__ and name in values:
            layer, leaf = values[name]
            raise ScenarioError(f"{_where(st, section, name, layer, leaf)} = {tail}") from None
        raise ScenarioError(f"[{section}]: {msg}") from None
    except TypeError as e:
        raise ScenarioError(f"[{section}]: {e}") from None


def _assemble(name: str, part: str, rs: RigStation, sets: dict[str, Any]) -> StationConfig:
    def get(path: str) -> Any:
        return sets[path]

    try:
        hyd = CircuitParams(
            oil=get("hydraulics.oil"), valve=get("hydraulics.valve"),
            cylinder=get("hydraulics.cylinder"), supply=get("hydraulics.supply"),
            bypass=get("hydraulics.bypass"),
        )  # fmt: skip
    except ParameterError as e:
        raise ScenarioError(f"{_station_prefix(name)}hydraulics: {e}") from None
    try:
        sha_hyd = CircuitParams(valve=get("dut.sha.valve"), cylinder=get("dut.sha.cylinder"),
                                supply=get("dut.sha.supply"))  # fmt: skip
    except ParameterError as e:
        raise ScenarioError(f"{_station_prefix(name)}dut.sha: {e}") from None
    return StationConfig(
        name=name, part=part, sections=PARTS[part].sections, surface=rs.surface,
        surface_sign=rs.sign, mechanics=get("mechanics"), controller=get("controller"),
        reference=get("reference"), valve_command=get("valve_command"), hydraulics=hyd,
        dut_command=get("dut.command"), dut_fmu=get("dut"), ema=get("dut.ema"),
        sha=SHAParams(hydraulics=sha_hyd, controller=get("dut.sha")),
        feedforward=get("feedforward"), ema_model=get("feedforward.ema_model"),
        sha_model=get("feedforward.sha_model"), ekf=get("ekf"),
        sensors=SensorSet(load_cell=get("sensors.load_cell"),
                          pressure_a=get("sensors.pressure_a"),
                          pressure_b=get("sensors.pressure_b"),
                          dut_position=get("sensors.dut_position")),
        safety=get("safety"), stick=get("stick"), friction=get("friction"),
        model_stick=get("model_stick"), loader=get("loader"),
        loader_safety=get("loader_safety"), pilot=get("pilot"),
        stick_sensors=get("stick_sensors"), loader_flight=get("loader_flight"),
    )  # fmt: skip


def _station_prefix(name: str) -> str:
    return f"stations.{name}."


# ---- whether a set key is used --------------------------------------------------------------
def _layer_of(res: Resolution, station: str, key: str) -> int:
    section, _, name = key.rpartition(".")
    w = res.winner(station, section, name)
    return LAYERS.index(w[0]) if w else 0


def _unused_reason(st: StationConfig, kind: str, section: str, name: str, layer: str,
                   res: Resolution) -> str:  # fmt: skip
    """Why key ``section.name``, set in ``layer``, does nothing on station ``st`` ("" if it
    is used, or if it was left idle by a later layer's choice: then it is noted in
    ``res.idle``)."""
    part = PARTS[st.part]
    if section not in part.sections:
        users = [p for p, q in PARTS.items() if section in q.sections]
        return (f"not used by the {st.part} ({part.doc.split(':')[0]}); read by "
                f"{', '.join(users) if users else 'no part'}")  # fmt: skip
    k = KINDS[kind]
    if section in k.not_used:
        return f"not used by kind {shown(kind)} ({k.not_used[section]})"
    for rule in RULES:
        if rule.section == section and (not rule.fields or name in rule.fields):
            if not rule.when(st, kind):
                if max(_layer_of(res, st.name, s) for s in rule.on) > LAYERS.index(layer):
                    res.idle[(st.name, section, name)] = rule.why
                    continue
                return rule.why
    return ""


def _check_used(sc_stations: list[StationConfig], kind: str, res: Resolution) -> None:
    by_name = {s.name: s for s in sc_stations}
    for (stname, section, name), layers in res.keys.items():
        if not stname:
            continue
        top_layer, leaf = layers[-1]
        if top_layer not in _SET_LAYERS:
            continue
        unit = section_fields(section)[name].metadata["unit"]
        why = _unused_reason(by_name[stname], kind, section, name, top_layer, res)
        if why:
            if top_layer in ("station", "set_station") or len(sc_stations) == 1:
                key = _key(stname, section, name, top_layer)
                raise ScenarioError(f"{key} = {_fmt(leaf.value, unit)}: {why}")
    # a shared key must be used by at least one station, and win there
    shared_keys = {(sec, nm) for (stn, sec, nm), lay in res.keys.items()
                   if stn and any(layer in ("shared", "set") for layer, _ in lay)}  # fmt: skip
    for section, name in sorted(shared_keys):
        reasons = []
        used = False
        leaf = None
        for st in sc_stations:
            lay = res.layers(st.name, section, name)
            shared = [(ly, lf) for ly, lf in lay if ly in ("shared", "set")]
            if not shared:
                continue
            layer, leaf = shared[-1]
            top = lay[-1][0]
            why = _unused_reason(st, kind, section, name, layer, res)
            if why:
                reasons.append(f"{st.name}: {why}")
            elif top in ("station", "set_station"):
                reasons.append(f"{st.name}: overridden by stations.{st.name}.{section}.{name}")
            else:
                used = True
        if not used and leaf is not None and reasons:
            unit = section_fields(section)[name].metadata["unit"]
            if len(sc_stations) == 1:
                why = reasons[0].split(": ", 1)[1]
            else:
                why = "used by no station (" + "; ".join(reasons) + ")"
            raise ScenarioError(f"{section}.{name} = {_fmt(leaf.value, unit)}: {why}")


# ---- events ---------------------------------------------------------------------------------
def _events(raw: Any, kind: str, station_names: tuple[str, ...], end_steps: int, dt: float,
            end_s: float) -> tuple:  # fmt: skip
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ScenarioError(f"events must be an array of tables ([[events]]), got {shown(raw)}")
    if len(raw) > MAX_EVENTS:
        raise ScenarioError(f"events: {len(raw)} entries, at most {MAX_EVENTS}")
    stick = KINDS[kind].events == "loader"
    cls, own, other = ((LoaderEventParams, LOADER_KIND_NAMES, KIND_NAMES) if stick
                       else (EventParams, KIND_NAMES, LOADER_KIND_NAMES))  # fmt: skip
    out = []
    for n, e in enumerate(raw):
        path = f"events[{n}]"
        if not isinstance(e, dict):
            raise ScenarioError(f"{path} must be a table, got {shown(e)}")
        if "kind" not in e:
            raise ScenarioError(f"{path}.kind: missing; known: {', '.join(own)}")
        ek = e["kind"]
        if isinstance(ek, str) and ek not in own and ek in other:
            what = "an air-load station event" if stick else "a control-loader event"
            raise ScenarioError(
                f"{path}.kind = {shown(ek)}: {what}, not for kind = {shown(kind)}; known: "
                f"{', '.join(own)}"
            )
        names = {f.name for f in dataclasses.fields(cls)}
        for key in e:
            if key not in names:
                raise ScenarioError(
                    f"unknown key {path}.{key!s}{did_you_mean(str(key), sorted(names))}; known "
                    f"keys of [[events]]: {', '.join(sorted(names))}"
                )
        try:
            ev = cls(**e)
        except ParameterError as err:
            msg = str(err)
            head, _, rest = msg.partition(".")
            raise ScenarioError(f"{path}.{rest}" if head == cls.__name__ else msg) from None
        if not stick and ev.station and ev.station not in station_names:
            raise ScenarioError(
                f"{path}.station = {shown(ev.station)}: not a station of this scenario; known: "
                f"{', '.join(station_names)}"
            )
        if math.ceil(ev.time_s / dt - 1e-9) >= end_steps:
            raise ScenarioError(
                f"{path}.time_s = {shown(ev.time_s)} s: after the run's end at {end_s:.6g} s"
            )
        out.append(ev)
    return tuple(out)


# ---- the whole scenario ---------------------------------------------------------------------
def resolve_scenario(
    file_leaves: dict[str, Leaf], overrides: dict[str, Leaf] | None = None, source: str = ""
) -> Scenario:
    """Validate the leaves of a scenario file (with its ``extends`` merged in) and the
    overrides into a :class:`Scenario` (raises :class:`ScenarioError` with one line)."""
    tree = _classify(file_leaves, "file")
    over = _classify(overrides or {}, "--set")
    meta = {k: lf.value for k, lf in {**tree.meta, **over.meta}.items()}
    meta.pop("extends", None)
    name, description, station, kind = _check_meta(meta)
    rig = _stations_of(station, kind)
    names = tuple(rs.name for rs in rig)
    for stn, sec, fld in [*tree.station, *over.station]:
        if stn not in names:
            raise ScenarioError(
                f"stations.{stn}.{sec}.{fld}: {stn!r} is not a station of {shown(station)}; known: "
                f"{', '.join(names)}{did_you_mean(stn, list(names))}"
            )
    res = Resolution()
    k = KINDS[kind]
    # rig sections: default, file, --set
    rig_sets: dict[str, Any] = {}
    for path, sec in SECTIONS.items():
        if path not in RIG_SCOPE:
            continue
        values: dict[str, tuple[str, Leaf]] = {}
        surface = (dataclasses.asdict(default_surfaces()[path.split(".", 1)[1]])
                   if path.startswith("surfaces.") else {})  # fmt: skip
        for fname, f in section_fields(path).items():
            src = f.metadata["source"]
            if fname in surface and surface[fname] != f.default:
                src = f"assumed: the {path.split('.', 1)[1]}'s (flight.params.default_surfaces)"
            lay = [("default", Leaf(surface.get(fname, f.default), src))]
            if (path, fname) in tree.shared:
                lay.append(("shared", tree.shared[(path, fname)]))
            if (path, fname) in over.shared:
                lay.append(("set", over.shared[(path, fname)]))
            res.keys[("", path, fname)] = lay
            if len(lay) > 1:
                base = path.split(".", 1)[0]
                if base not in k.rig_sections:
                    leaf = lay[-1][1]
                    raise ScenarioError(
                        f"{path}.{fname} = {_fmt(leaf.value, f.metadata['unit'])}: [{base}] is "
                        f"not used by kind {shown(kind)}"
                    )
                values[fname] = lay[-1]
        if surface:
            for fname in section_fields(path):
                values.setdefault(fname, res.keys[("", path, fname)][0])
        rig_sets[path] = _build(sec.cls, path, values, "")
    _check_rig_used(rig_sets, kind, res)
    run = rig_sets["run"]
    # station sections
    stations = []
    for rs in rig:
        part = PARTS[rs.part]
        sets: dict[str, Any] = {}
        for path, sec in SECTIONS.items():
            if path in RIG_SCOPE:
                continue
            values = {}
            for fname, f in section_fields(path).items():
                key = f"{path}.{fname}"
                lay: list[tuple[str, Leaf]] = [("default", Leaf(f.default, f.metadata["source"]))]
                d: Default | None = part.defaults.get(key)
                if d is not None:
                    lay.append(("part", Leaf(d.value, f"{rs.part} default: {d.source}")))
                d = k.defaults.get(rs.part, {}).get(key)
                if d is not None:
                    lay.append(("kind", Leaf(d.value, f"{kind} default: {d.source}")))
                for layer, src in (("shared", tree.shared), ("set", over.shared)):
                    if (path, fname) in src:
                        lay.append((layer, src[(path, fname)]))
                # a file's station key sits above the file's shared key; --set above both
                st_file = tree.station.get((rs.name, path, fname))
                if st_file is not None:
                    i = next((j for j, (ly, _) in enumerate(lay) if ly == "set"), len(lay))
                    lay.insert(i, ("station", st_file))
                st_set = over.station.get((rs.name, path, fname))
                if st_set is not None:
                    lay.append(("set_station", st_set))
                res.keys[(rs.name, path, fname)] = lay
                if len(lay) > 1:
                    values[fname] = lay[-1]
            sets[path] = _build(sec.cls, path, values, rs.name)
        stations.append(_assemble(rs.name, rs.part, rs, sets))
    _check_used(stations, kind, res)
    for st in stations:
        _check_station(st, kind, res)
    end_s = run.duration_s + (rig_sets["flight"].settle_s if k.settles else 0.0)
    raw_events = over.events if over.events is not None else tree.events
    events = _events(raw_events[0] if raw_events else None, kind, names,
                     round(end_s / run.physics_dt_s), run.physics_dt_s, end_s)  # fmt: skip
    surfaces = {p.split(".", 1)[1]: v for p, v in rig_sets.items() if p.startswith("surfaces.")}
    return Scenario(
        name=name, description=description, station=station, kind=kind, run=run,
        flight=rig_sets["flight"], manoeuvre=rig_sets["manoeuvre"], surfaces=surfaces,
        realtime=rig_sets["realtime"], events=events, stations=tuple(stations), source=source,
        resolution=res,
    )  # fmt: skip


def _check_station(st: StationConfig, kind: str, res: Resolution) -> None:
    """Consistency across the sections of one station."""
    part = PARTS[st.part]
    if part.is_loader:
        return
    if part.dut == "none" and not st.mechanics.dut_locked:
        raise ScenarioError(f"mechanics.dut_locked = false: the {st.part} has no DUT")
    moving = part.dut != "none" and not st.mechanics.dut_locked
    if st.feedforward.enabled and not moving:
        raise ScenarioError(
            "feedforward.enabled = true needs a moving DUT (mechanics.dut_locked = false on a "
            "station with a DUT)"
        )
    if st.reference.type == "dut_position" and part.dut == "none" and _force(st):
        raise ScenarioError(f"reference.type = 'dut_position': the {st.part} has no DUT")


def _force(st: StationConfig) -> bool:
    return st.controller.mode == "force"
