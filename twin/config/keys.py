"""The keys of a resolved scenario: every value it holds, with unit, layer, origin and default.

These are the keys ``--set`` and campaign files take (``section.field`` shared, or
``stations.<name>.section.field`` for one station), ``twin show`` prints and the generated key
reference (``docs/scenario-keys.md``) lists.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from twin.config.parts import KINDS, PARTS
from twin.config.registry import RIG_SCOPE, SECTIONS, section_fields
from twin.config.scenario import Scenario

__all__ = ["KeyInfo", "scenario_keys"]


@dataclass(frozen=True)
class KeyInfo:
    """One key of a scenario: value, SI unit, the layer and origin of the value, the default
    (the component's, or its part's or kind's over it) and the component's source."""

    key: str
    value: Any
    unit: str
    layer: str
    origin: str
    default: Any
    source: str


def _info(sc: Scenario, station: str, section: str, name: str, key: str) -> KeyInfo:
    f = section_fields(section)[name]
    lay = sc.resolution.layers(station, section, name)
    layer, leaf = lay[-1]
    default = [lf for ly, lf in lay if ly in ("default", "part", "kind")][-1].value
    return KeyInfo(key, leaf.value, f.metadata["unit"], layer, leaf.origin, default,
                   f.metadata["source"])  # fmt: skip


def scenario_keys(sc: Scenario, per_station: bool | None = None) -> dict[str, KeyInfo]:
    """Every key of the scenario's rig sections (those its kind reads) and of its stations'
    sections (those their parts read): shared keys, and with ``per_station`` (default: when
    the rig has several stations) each station's own ``stations.<name>.`` keys."""
    kind = KINDS[sc.kind]
    per_station = len(sc.stations) > 1 if per_station is None else per_station
    out: dict[str, KeyInfo] = {}
    for path in SECTIONS:
        if path in RIG_SCOPE:
            if path.split(".", 1)[0] not in kind.rig_sections:
                continue
            for name in section_fields(path):
                key = f"{path}.{name}"
                out[key] = _info(sc, "", path, name, key)
            continue
        users = [st for st in sc.stations if path in PARTS[st.part].sections
                 and path not in kind.not_used]  # fmt: skip
        if not users:
            continue
        for name in section_fields(path):
            key = f"{path}.{name}"
            out[key] = _info(sc, users[0].name, path, name, key)
            if per_station:
                for st in users:
                    skey = f"stations.{st.name}.{key}"
                    out[skey] = _info(sc, st.name, path, name, skey)
    return out
