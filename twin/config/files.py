"""Scenario files: where they are found, ``extends``, ``--set`` overrides, loading by name.

A scenario is a TOML file found by name in ``$TWIN_SCENARIO_PATH`` (folders separated by
``os.pathsep``, searched first) and then the shipped scenarios (package data of ``twin``:
``twin/scenarios/*.toml``, found through :mod:`importlib.resources`, so an installed wheel has
them too); a path to a ``.toml`` file works too. ``extends = "<name or path>"`` starts from
another scenario's tree (a relative path is relative to the extending file) and overrides what
the file names; ``events`` replace the parent's list as a whole.
"""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path
from typing import Any

from twin.config.resolve import Leaf, flatten, resolve_scenario
from twin.config.scenario import Scenario
from twin.core.errors import ScenarioError, shown
from twin.core.resources import shipped_path

__all__ = [
    "list_scenarios",
    "load_scenario",
    "parse_overrides",
    "read_tree",
    "scenario_dirs",
    "scenario_from_dict",
]

MAX_FILE_BYTES = 1_000_000  # a scenario file is text of a few kB
MAX_EXTENDS = 16


def scenario_dirs() -> list[Path]:
    """Folders searched for scenarios by name: $TWIN_SCENARIO_PATH, then the shipped ones."""
    dirs = [Path(p) for p in os.environ.get("TWIN_SCENARIO_PATH", "").split(os.pathsep) if p]
    dirs.append(shipped_path("scenarios"))
    return dirs


def list_scenarios() -> dict[str, Path]:
    """Shipped and user scenarios by name (a user's folder first)."""
    found: dict[str, Path] = {}
    for d in scenario_dirs():
        if d.is_dir():
            for p in sorted(d.glob("*.toml")):
                found.setdefault(p.stem, p)
    return found


def find_scenario(name_or_path: str | Path, relative_to: Path | None = None) -> Path:
    """The file of a scenario name (``twin list``) or ``.toml`` path."""
    text = str(name_or_path)
    if text.endswith(".toml") or os.sep in text or "/" in text:
        p = Path(text)
        if relative_to is not None and not p.is_absolute():
            p = relative_to / p
        if not p.is_file():
            raise ScenarioError(f"scenario file {str(p)!r} does not exist")
        return p
    known = list_scenarios()
    if text not in known:
        from twin.config.registry import did_you_mean

        hint = did_you_mean(text, list(known))
        raise ScenarioError(
            f"unknown scenario {text!r}{hint}" + ("" if hint else f"; known: {', '.join(known)}")
        )
    return known[text]


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        if not path.is_file():
            raise ScenarioError(f"{path}: not a regular file")
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"{path.name}: {size} bytes, a scenario file is at most "
                                f"{MAX_FILE_BYTES}")  # fmt: skip
        with open(path, "rb") as f:
            return tomllib.load(f)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path.name}: not valid TOML: {e}") from None
    except RecursionError:
        raise ScenarioError(f"{path.name}: nested too deeply") from None
    except ValueError as e:  # an integer beyond Python's 4300-digit limit
        raise ScenarioError(f"{path.name}: not a usable TOML value: {e}") from None
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read: {e.strerror or e}") from None


def read_tree(path: Path, _seen: tuple[Path, ...] = ()) -> dict[str, Leaf]:
    """The leaves of a scenario file with the files it extends merged under it."""
    path = path.resolve()
    if path in _seen:
        chain = " -> ".join(p.name for p in (*_seen, path))
        raise ScenarioError(f"extends: a cycle ({chain})")
    if len(_seen) >= MAX_EXTENDS:
        raise ScenarioError(f"extends: more than {MAX_EXTENDS} files deep")
    data = _read_toml(path)
    try:
        leaves = flatten(data, path.name)
    except RecursionError:
        raise ScenarioError(f"{path.name}: nested too deeply") from None
    parent = data.get("extends")
    if parent is None:
        return leaves
    if not isinstance(parent, str) or not parent:
        raise ScenarioError(
            f"{path.name}: extends = {shown(parent)}: must be a scenario name or path"
        )
    base = read_tree(find_scenario(parent, relative_to=path.parent), (*_seen, path))
    base = {k: Leaf(v.value, f"{v.origin}, extended by {path.name}") for k, v in base.items()}
    if "events" in leaves:
        base.pop("events", None)
    base.pop("name", None)
    merged = {**base, **leaves}
    merged.setdefault("name", Leaf(path.stem, path.name))
    return merged


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """``["a.b=1", "c=\"x\""]`` -> ``{"a.b": 1, "c": "x"}``; values are TOML (bare text is a
    string)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"override {shown(item)} must look like key=value")
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", key):
            raise ScenarioError(f"override {shown(item)}: {shown(key)} is not a dotted key")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        except RecursionError:
            raise ScenarioError(f"override {key!r}: nested too deeply") from None
        except ValueError:  # an integer beyond Python's 4300-digit limit
            raise ScenarioError(
                f"override {key!r}: a number of {len(raw.strip())} characters is too large"
            ) from None
        out[key] = value
    return out


def _override_leaves(overrides: dict[str, Any] | list[str] | None) -> dict[str, Leaf]:
    if isinstance(overrides, list):
        overrides = parse_overrides(overrides)
    leaves: dict[str, Leaf] = {}
    for key, value in (overrides or {}).items():
        if isinstance(value, dict):
            # a table sets each of its keys (it does not replace the section)
            leaves.update(flatten(value, "--set", key + "."))
        else:
            leaves[key] = Leaf(value, "--set")
    return leaves


def scenario_from_dict(
    data: dict[str, Any],
    source: str = "<dict>",
    overrides: dict[str, Any] | list[str] | None = None,
) -> Scenario:
    """Validate a scenario tree (the TOML structure as a dict) into a :class:`Scenario`."""
    if not isinstance(data, dict):
        raise ScenarioError(f"a scenario is a table, got {data!r}")
    if "extends" in data:
        raise ScenarioError("extends: only scenario files extend others")
    try:
        leaves = flatten(data, source)
    except RecursionError:
        raise ScenarioError(f"{source}: nested too deeply") from None
    return resolve_scenario(leaves, _override_leaves(overrides), source=source)


def load_scenario(
    name_or_path: str | Path, overrides: dict[str, Any] | list[str] | None = None
) -> Scenario:
    """Load a scenario by name (``twin list``) or path, apply dotted-key overrides, validate.

    Examples
    --------
    >>> sc = load_scenario("ema-locked-step", {"run.duration_s": 0.05})
    >>> sc = load_scenario("mission-roll-pitch",
    ...                    {"stations.ohl.hydraulics.cylinder.extra_volume_a_m3": 2.5e-3})
    """
    path = find_scenario(name_or_path)
    return resolve_scenario(read_tree(path), _override_leaves(overrides), source=str(path))
