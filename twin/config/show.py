"""``twin show``: a resolved scenario as TOML, each key with its unit, origin and default; and
the generated reference of every scenario key (``docs/scenario-keys.md``)."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from twin.config.parts import KINDS, PARTS, RIGS
from twin.config.registry import (
    RIG_FIELDS,
    RIG_RULES,
    RIG_SCOPE,
    RULES,
    SECTIONS,
    section_fields,
)
from twin.config.scenario import Scenario
from twin.core.errors import ScenarioError
from twin.safety.event_kinds import EVENT_TABLE, LOADER_EVENT_TABLE

__all__ = ["key_reference", "show_scenario", "toml_value"]


def toml_value(v: Any) -> str:
    """A value as TOML."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, tuple | list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return json.dumps(str(v))


def _origin(layer: str, origin: str) -> str:
    if layer == "default":
        return f"default ({origin})"
    if layer in ("set", "set_station"):
        return "--set"
    return origin


def _section_lines(sc: Scenario, station: str, path: str, header: str) -> list[str]:
    from twin.config.resolve import _unused_reason

    st = sc.station_config(station) if station else None
    lines = ["", f"[{header}]"]
    for name, f in section_fields(path).items():
        lay = sc.resolution.layers(station, path, name)
        layer, leaf = lay[-1]
        value = leaf.value
        # the station's default: the component's, or its part's or kind's over it
        default = [lf for ly, lf in lay if ly in ("default", "part", "kind")][-1].value
        unit = f.metadata["unit"]
        parts = [unit or "-", _origin(layer, leaf.origin)]
        if layer != "default" and value != default:
            parts.append(f"default {toml_value(default)}")
        idle = sc.resolution.idle.get((station, path, name))
        if idle:
            parts.append(f"IDLE: {idle}")
        # a key the station's settings leave unused is shown as a comment (setting it would be
        # refused), so that the output loads back as the same scenario
        if st is None:
            why = next((r.why for r in RIG_RULES if r.section == path and name in r.fields
                        and not r.when(_rig_sets(sc), sc.kind)), "")  # fmt: skip
        else:
            why = _unused_reason(st, sc.kind, path, name, "set_station", type(sc.resolution)())
        if station and f"{path}.{name}" in RIG_FIELDS and len(sc.stations) > 1:
            why = "shared only: " + RIG_FIELDS[f"{path}.{name}"]
        mark = ""
        if why:
            mark = "# "
            parts.append(f"not used: {why}")
        lines.append(f"{mark}{name} = {toml_value(value)}  # {' | '.join(parts)}")
    return lines


def _rig_sets(sc: Scenario) -> dict[str, Any]:
    sets = {"run": sc.run, "flight": sc.flight, "manoeuvre": sc.manoeuvre, "realtime": sc.realtime}
    sets.update({f"surfaces.{k}": v for k, v in sc.surfaces.items()})
    return sets


def show_scenario(sc: Scenario, station: str | None = None) -> str:
    """The resolved scenario as TOML (comments: unit | where the value comes from | the
    component default when it differs); ``station`` limits the stations to one."""
    if sc.resolution is None:
        raise ScenarioError("this scenario was not resolved from a tree (no origins to show)")
    kind = KINDS[sc.kind]
    if station is not None and station not in sc.station_names:
        raise ScenarioError(
            f"--station {station!r}: not a station of {sc.name!r}; known: "
            f"{', '.join(sc.station_names)}"
        )
    out = [
        f"# {sc.name}: {sc.description}",
        f"# kind {sc.kind!r} on {sc.station!r}; from {sc.source or '<dict>'}",
        "# each key: value  # unit | where the value comes from | component default",
        f"name = {toml_value(sc.name)}",
        f"description = {toml_value(sc.description)}",
        f"station = {toml_value(sc.station)}",
        f"kind = {toml_value(sc.kind)}",
    ]
    for path in SECTIONS:
        if path in RIG_SCOPE and path.split(".", 1)[0] in kind.rig_sections:
            out += _section_lines(sc, "", path, path)
    single = len(sc.stations) == 1
    if not single:
        # station sections' fields that act on the whole rig (set shared)
        first = sc.stations[0].name
        for key in RIG_FIELDS:
            path, name = key.rsplit(".", 1)
            layer, leaf = sc.resolution.layers(first, path, name)[-1]
            out += ["", f"[{path}]", f"{name} = {toml_value(leaf.value)}  # "
                    f"{section_fields(path)[name].metadata['unit'] or '-'} | "
                    f"{_origin(layer, leaf.origin)} | {RIG_FIELDS[key]}"]  # fmt: skip
    for st in sc.stations:
        if station is not None and st.name != station:
            continue
        if not single:
            out += ["", f"# ---- station {st.name}: {st.part}"
                        + (f", {st.surface}" if st.surface else "")]  # fmt: skip
        for path in PARTS[st.part].sections:
            if path in kind.not_used:
                continue
            header = path if single else f"stations.{st.name}.{path}"
            out += _section_lines(sc, st.name, path, header)
    for e in sc.events:
        out += ["", "[[events]]"]
        for f in dataclasses.fields(e):
            v = getattr(e, f.name)
            if v != f.default or f.name in ("kind", "time_s"):
                out.append(f"{f.name} = {toml_value(v)}")
    return "\n".join(out) + "\n"


# ---- the reference of every key -------------------------------------------------------------
def _bounds(meta: dict[str, Any]) -> str:
    b = []
    for k, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        if meta.get(k) is not None:
            b.append(f"{sym} {meta[k]:g}")
    if meta.get("choices"):
        b.append(" \\| ".join(meta["choices"]))
    return ", ".join(b)


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def key_reference() -> str:
    """Markdown reference of every section and key (written to ``docs/scenario-keys.md``)."""
    out = [
        "# Scenario keys",
        "",
        "Generated from `twin/config/registry.py`, `twin/config/parts.py` and the parameter sets",
        "by `python -m twin.config.show` (a test fails when this file is stale).",
        "",
        "A key is `<section>.<field>`, shared by every station of the scenario (or rig-wide),",
        "or `stations.<name>.<section>.<field>` for one station; the same keys work in a",
        "scenario file (`[stations.ohl.controller]`), with `twin run --set` and in campaign",
        "files. A station's value comes from, lowest first: the component's default, the part's",
        "default, the kind's default, the shared section, the station section, `--set`. A key",
        "that is set must be used: a key nothing reads is refused, with the reason.",
        "`twin show SCENARIO` prints a scenario's resolved keys with their origins.",
        "",
        "## Parts",
        "",
        "| part | actuator | sections | defaults |",
        "|---|---|---|---|",
    ]
    for p in PARTS.values():
        d = "; ".join(
            f"`{k}` = {toml_value(v.value)} ({_md(v.source)})" for k, v in p.defaults.items()
        )
        out.append(f"| `{p.name}` | {p.dut} | {', '.join(f'`{s}`' for s in p.sections)} | "
                   f"{d or '-'} |")  # fmt: skip
    out += ["", "## Rigs", ""]
    for r in RIGS.values():
        out.append(f"`{r.name}`: {r.doc}. Stations: "
                   + ", ".join(f"`{s.name}` ({s.part}, {s.surface}, sign {s.sign:+g})"
                               for s in r.stations) + ".")  # fmt: skip
    out += ["", "## Kinds", "", "| kind | runs on | rig sections | station sections not read | "
            "defaults |", "|---|---|---|---|---|"]  # fmt: skip
    for k in KINDS.values():
        nu = "; ".join(f"`{s}` ({_md(why)})" for s, why in k.not_used.items())
        df = "; ".join(f"{part}: `{key}` = {toml_value(v.value)}" for part, kv in k.defaults.items()
                       for key, v in kv.items())  # fmt: skip
        out.append(f"| `{k.name}` | {', '.join([*k.rigs, *k.parts])} | "
                   f"{', '.join(k.rig_sections)} | {nu or '-'} | {df or '-'} |")  # fmt: skip
    out += ["", "## Sections", ""]
    for path, sec in SECTIONS.items():
        scope = "rig-wide" if sec.scope == "rig" else "per station (shared or `[stations.<name>]`)"
        readers = [p for p, q in PARTS.items() if path in q.sections]
        out += [f"### `[{path}]`", "", f"{sec.doc}; {scope}"
                + (f"; read by {', '.join(readers)}" if readers else "") + "."]  # fmt: skip
        rules = [r for r in (*RULES, *RIG_RULES) if r.section == path]
        for r in rules:
            what = ", ".join(f"`{f}`" for f in r.fields) if r.fields else "the section"
            out.append(f"- {what}: {r.why}.")
        for key, why in RIG_FIELDS.items():
            if key.rsplit(".", 1)[0] == path:
                out.append(f"- `{key.rsplit('.', 1)[1]}`: shared only, {why}.")
        out += ["", "| key | unit | default | range | source |", "|---|---|---|---|---|"]
        for name, f in section_fields(path).items():
            m = f.metadata
            out.append(f"| `{name}` | {m['unit'] or '-'} | {_md(toml_value(f.default))} | "
                       f"{_bounds(m) or '-'} | {_md(m['source'])} |")  # fmt: skip
        out.append("")
    out += ["## Events", "", "`[[events]]` of the air-load stations:", "",
            "| kind | what | needs | may take |", "|---|---|---|---|"]  # fmt: skip
    for k in EVENT_TABLE:
        out.append(f"| `{k.name}` | {_md(k.doc)} | {', '.join(k.needs) or '-'} | "
                   f"{', '.join(k.optional) or '-'} |")  # fmt: skip
    out += ["", "`[[events]]` of the control loader (`kind = \"stick\"`):", "",
            "| kind | what | needs |", "|---|---|---|"]  # fmt: skip
    for k in LOADER_EVENT_TABLE:
        out.append(f"| `{k.name}` | {_md(k.doc)} | {', '.join(k.needs) or '-'} |")
    return "\n".join(out) + "\n"


def main() -> int:  # pragma: no cover - a developer's command
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "docs" / "scenario-keys.md"
    path.parent.mkdir(exist_ok=True)
    path.write_text(key_reference())
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    from twin.config import show as _show

    raise SystemExit(_show.main())
