"""Declared layouts (twin.core.layout): generated code current, slots that never overlap, one
name per constant across the twin, and no hand-numbered copies left in the code."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import numpy as np
import pytest

from twin.core.errors import TwinError
from twin.core.layout import (
    Channel,
    Channels,
    Codes,
    Layout,
    _constant_table,
    _items,
    check_generated,
    declaration_modules,
    slot,
)

TWIN = Path(__file__).resolve().parents[2] / "twin"


def _all_items():
    for name in declaration_modules():
        yield from _items(importlib.import_module(name))


def test_generated_slot_modules_are_current():
    """A change of a declaration without ``python -m twin.core.layout`` fails here."""
    stale = check_generated()
    assert not stale, f"stale generated files (run python -m twin.core.layout): {stale}"


def test_every_package_with_declarations_has_its_generated_module():
    for name in declaration_modules():
        assert (TWIN.joinpath(*name.split(".")[1:-1]) / "slots.py").exists(), name


def test_slots_of_every_layout_are_contiguous_and_disjoint():
    for item in _all_items():
        if not isinstance(item, Layout):
            continue
        covered = np.zeros(item.size, dtype=int)
        for s in item.all_slots():
            owner = item if s in item.slots else item.after
            i = owner.index(s.name)
            covered[i : i + s.size] += 1
        assert np.all(covered == 1), f"{item.title}: slots overlap or leave gaps: {covered}"


def test_no_two_constants_of_the_twin_share_a_name():
    table = _constant_table(declaration_modules())  # raises on a clash
    prefixes = {}
    for item in _all_items():
        if isinstance(item, Layout | Codes | Channels):
            assert prefixes.setdefault(item.prefix, item.title) == item.title, (
                f"prefix {item.prefix} used by {prefixes[item.prefix]!r} and {item.title!r}"
            )
    assert len(table) > 300


def test_no_module_defines_a_generated_constant_by_hand():
    """The index constants live only in the generated slots modules."""
    table = _constant_table(declaration_modules())
    found = []
    for path in TWIN.rglob("*.py"):
        if path.name == "slots.py":
            continue
        for node in ast.parse(path.read_text()).body:
            targets = node.targets if isinstance(node, ast.Assign) else []
            for t in targets:
                names = [t] if isinstance(t, ast.Name) else getattr(t, "elts", [])
                found += [(path.name, n.id) for n in names
                          if isinstance(n, ast.Name) and n.id in table]  # fmt: skip
    assert not found, found


def test_pack_fills_each_slot_from_its_declaration():
    lay = Layout("demo", "DEMO", (
        slot("a", "m", "first", lambda c: c["a"]),
        slot("v", "1", "a run", lambda c: [1.0, 2.0, 3.0], size=3),
        slot("z", "s", "left zero"),
    ))  # fmt: skip
    row = lay.pack({"a": 7.0})
    np.testing.assert_array_equal(row, [7.0, 1.0, 2.0, 3.0, 0.0])
    assert lay.unpack(row) == {"a": 7.0, "v": [1.0, 2.0, 3.0], "z": 0.0}
    assert [c[:2] for c in lay.constants()] == [("DEMO_A", 0), ("DEMO_V", 1), ("DEMO_Z", 4),
                                                 ("N_DEMO", 5)]  # fmt: skip


def test_declaration_errors_name_the_slot():
    with pytest.raises(TwinError, match="'a' declared twice"):
        Layout("demo", "DEMO", (slot("a", "m", "x"), slot("a", "m", "y")))
    with pytest.raises(TwinError, match="filled with 2 values, declared 3"):
        Layout("demo", "DEMO", (slot("v", "1", "x", lambda c: [1, 2], size=3),)).pack(None)
    with pytest.raises(TwinError, match="no expression"):
        Channels("t", "T", "T_TABLE", (Channel("x", "m", "x"),), writer="w")
    with pytest.raises(TwinError, match="have no 'c'"):
        Codes("modes", "MD", ("a", "b")).code("c")


def test_channel_tables_and_their_writers_agree():
    """Every channel of a compiled table is written by its generated writer, once."""
    from twin.engine import slots as eng

    for item in _all_items():
        if isinstance(item, Channels) and item.writer is not None:
            src = (TWIN / "engine" / "slots.py").read_text() if item.prefix in ("CH", "SCH") \
                else None  # fmt: skip
            if src is None:
                continue
            fn = src[src.index(f"def {item.writer}(") :]
            for c in item.channels:
                assert fn.count(f"[c0 + {item.prefix}_{c.name.upper()}]") == 1, c.name
    assert len(eng.STATION_CHANNELS) == eng.N_CH
