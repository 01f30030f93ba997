"""Declared layouts of the compiled state: every slot of every flat array named once.

The compiled loop works on flat float rows (one per station and component: parameters, state,
bookkeeping) and on tables of log channels. Each component declares its rows here, once, in a
``layouts.py`` module of its package:

- :class:`Layout`: the slots of one row, each with name, unit, description and, for parameter
  rows, the expression that fills it from the component's parameter sets (``fill``);
- :class:`Codes`: an enumeration the compiled code switches on (modes, causes, event kinds);
- :class:`Channels`: a table of logged channels, each with the compiled expression that gives
  its value; the row writer is generated from it.

From these declarations ``python -m twin.core.layout`` writes the package's ``slots.py``: plain
source with the index constants (``HP_BETA = 0``), the channel tables and the compiled row
writers, so that numba sees literal constants (``cache=True`` works, see :mod:`twin.core.jit`)
and no table is interpreted at run time (a generated writer costs the same as a hand-written
one; an interpreted table does not). ``tests/unit/test_layouts.py`` fails when a generated file
is stale, a slot is declared twice or two constants of the twin share a name. Packing a
parameter row is interpreted (:meth:`Layout.pack`): it runs once per build.

Adding a slot or a channel is one declaration plus ``python -m twin.core.layout``.
"""

from __future__ import annotations

import ast
import importlib
import keyword
import re
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from twin.core.errors import TwinError

__all__ = [
    "Channel",
    "Channels",
    "Codes",
    "Layout",
    "Slot",
    "check_generated",
    "declaration_modules",
    "generate",
    "slot",
]

_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_PREFIX = re.compile(r"^[A-Z][A-Z0-9]*$")
_CONST = re.compile(r"\b[A-Z][A-Z0-9_]*[A-Z0-9]\b")


def _check_name(what: str, name: str) -> None:
    if not _NAME.match(name) or keyword.iskeyword(name):
        raise TwinError(f"{what} {name!r}: must be a lower-case identifier")


@dataclass(frozen=True)
class Slot:
    """One slot (or a run of ``size`` slots) of a row."""

    name: str
    unit: str
    doc: str
    size: int = 1
    fill: Callable[[Any], Any] | None = None


def slot(name: str, unit: str, doc: str, fill: Callable[[Any], Any] | None = None,
         size: int = 1) -> Slot:  # fmt: skip
    """Declare a slot: ``name`` (lower case; its constant is ``PREFIX_NAME``), SI ``unit``,
    what it holds, and for parameter rows ``fill(ctx)``, the value packed from the build
    context (an array of ``size`` for a run of slots)."""
    return Slot(name, unit, doc, size, fill)


@dataclass(frozen=True)
class Layout:
    """The slots of one flat row of the compiled state.

    ``after``: the row continues another layout's row (its slots start at that layout's size),
    for a component whose state extends the one of the functions it calls.
    """

    title: str
    prefix: str
    slots: tuple[Slot, ...]
    after: Layout | None = None
    dtype: str = "float64"
    _index: dict[str, int] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not _PREFIX.match(self.prefix):
            raise TwinError(f"layout {self.title!r}: prefix {self.prefix!r} must be upper case")
        object.__setattr__(self, "slots", tuple(self.slots))
        i = self.after.size if self.after is not None else 0
        for s in self.slots:
            _check_name(f"layout {self.title!r}: slot", s.name)
            if s.name in self._index:
                raise TwinError(f"layout {self.title!r}: slot {s.name!r} declared twice")
            if s.size < 1:
                raise TwinError(f"layout {self.title!r}: slot {s.name!r} has size {s.size}")
            self._index[s.name] = i
            i += s.size
        object.__setattr__(self, "_size", i)

    @property
    def size(self) -> int:
        """Length of the row (with the slots of ``after``)."""
        return self._size  # type: ignore[attr-defined]

    @property
    def count_name(self) -> str:
        return f"N_{self.prefix}"

    def index(self, name: str) -> int:
        """Index of slot ``name``."""
        try:
            return self._index[name]
        except KeyError:
            raise TwinError(f"layout {self.title!r} has no slot {name!r}") from None

    def constant(self, name: str) -> str:
        return f"{self.prefix}_{name.upper()}"

    def constants(self) -> list[tuple[str, int, str]]:
        """(name, value, comment) of every index constant and the row length."""
        out = []
        for s in self.slots:
            size = f" [{s.size}]" if s.size > 1 else ""
            unit = f"{s.unit}: " if s.unit not in ("", "1") else ""
            out.append((self.constant(s.name), self._index[s.name], f"{unit}{s.doc}{size}"))
        out.append((self.count_name, self.size, f"length of the {self.title} row"))
        return out

    def pack(self, ctx: Any, out: np.ndarray | None = None) -> np.ndarray:
        """The row filled from ``ctx`` by each slot's ``fill`` (slots without one stay 0).

        ``out`` may be given (a row of :attr:`size`) to fill the slots of ``after`` first.
        """
        row = np.zeros(self.size, dtype=self.dtype) if out is None else out
        for s in self.slots:
            if s.fill is None:
                continue
            i = self._index[s.name]
            value = s.fill(ctx)
            if s.size == 1:
                row[i] = value
            else:
                arr = np.asarray(value, dtype=self.dtype).ravel()
                if arr.shape != (s.size,):
                    raise TwinError(
                        f"layout {self.title!r}: slot {s.name!r} filled with {arr.size} values, "
                        f"declared {s.size}"
                    )
                row[i : i + s.size] = arr
        return row

    def unpack(self, row: np.ndarray) -> dict[str, Any]:
        """Slot name -> value (a list for runs of slots) of a row, for reports and tests."""
        out: dict[str, Any] = {}
        for s in self.slots:
            i = self._index[s.name]
            out[s.name] = float(row[i]) if s.size == 1 else [float(v) for v in row[i : i + s.size]]
        return out

    def all_slots(self) -> tuple[Slot, ...]:
        """The slots of ``after`` followed by this layout's own."""
        return (self.after.all_slots() if self.after is not None else ()) + self.slots


@dataclass(frozen=True)
class Codes:
    """Consecutive integer codes of an enumeration (``PREFIX_NAME = start + i``)."""

    title: str
    prefix: str
    names: tuple[str, ...]
    start: int = 0

    def __post_init__(self) -> None:
        if not _PREFIX.match(self.prefix):
            raise TwinError(f"codes {self.title!r}: prefix {self.prefix!r} must be upper case")
        object.__setattr__(self, "names", tuple(self.names))
        if len(set(self.names)) != len(self.names):
            raise TwinError(f"codes {self.title!r}: a name is declared twice")
        for n in self.names:
            _check_name(f"codes {self.title!r}: name", n)

    def code(self, name: str) -> int:
        try:
            return self.start + self.names.index(name)
        except ValueError:
            raise TwinError(f"codes {self.title!r} have no {name!r}; known: {list(self.names)}"
                            ) from None  # fmt: skip

    def name(self, code: int) -> str:
        return self.names[int(code) - self.start]

    @property
    def count_name(self) -> str:
        return f"N_{self.prefix}"

    def constants(self) -> list[tuple[str, int, str]]:
        out = [(f"{self.prefix}_{n.upper()}", self.start + i, n)
               for i, n in enumerate(self.names)]  # fmt: skip
        out.append((self.count_name, len(self.names), f"number of {self.title} codes"))
        return out


@dataclass(frozen=True)
class Channel:
    """A logged channel: name, SI unit, description and the compiled expression of its value
    (``None`` for channels filled outside the compiled loop)."""

    name: str
    unit: str
    doc: str
    expr: str | None = None


@dataclass(frozen=True)
class Channels:
    """A table of logged channels and, when its channels have expressions, the compiled writer
    ``writer(args)`` that stores one row: ``preamble`` lines bind the names the expressions use,
    ``row`` is the row variable and ``offset`` the expression of the first column."""

    title: str
    prefix: str
    table_name: str
    channels: tuple[Channel, ...]
    writer: str | None = None
    args: str = ""
    preamble: tuple[str, ...] = ()
    row: str = "r"
    offset: str = "0"

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(self.channels))
        object.__setattr__(self, "preamble", tuple(self.preamble))
        seen = set()
        for c in self.channels:
            _check_name(f"channels {self.title!r}: channel", c.name)
            if c.name in seen:
                raise TwinError(f"channels {self.title!r}: channel {c.name!r} declared twice")
            seen.add(c.name)
            if self.writer is not None and c.expr is None:
                raise TwinError(f"channels {self.title!r}: channel {c.name!r} has no expression")

    @property
    def count_name(self) -> str:
        return f"N_{self.prefix}"

    def table(self) -> tuple[tuple[str, str, str], ...]:
        """(name, unit, description) of each channel, in column order."""
        return tuple((c.name, c.unit, c.doc) for c in self.channels)

    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    def constants(self) -> list[tuple[str, int, str]]:
        out = [(f"{self.prefix}_{c.name.upper()}", i, f"{c.unit}: {c.name}")
               for i, c in enumerate(self.channels)]  # fmt: skip
        out.append((self.count_name, len(self.channels), f"channels of the {self.title}"))
        return out

    def writer_lines(self) -> list[str]:
        if self.writer is None:
            return []
        lines = ["", "", "@njit", f"def {self.writer}({self.args}):",
                 f'    """Write one row of the {self.title} (generated)."""']  # fmt: skip
        lines += [f"    {p}" for p in self.preamble]
        lines.append(f"    c0 = {self.offset}")
        for c in self.channels:
            lines.append(f"    {self.row}[c0 + {self.prefix}_{c.name.upper()}] = {c.expr}")
        return lines

    def expressions(self) -> str:
        return "\n".join([*self.preamble, *(c.expr or "" for c in self.channels), self.offset])


Item = Layout | Codes | Channels


# ---- generation ----------------------------------------------------------------------------
_TWIN = Path(__file__).resolve().parents[1]


def declaration_modules() -> list[str]:
    """Every ``twin/<package>/layouts.py`` (found by file, so none can be forgotten)."""
    return sorted(
        "twin." + ".".join(p.relative_to(_TWIN).with_suffix("").parts)
        for p in _TWIN.rglob("layouts.py")
    )


def _items(mod: Any) -> list[Item]:
    """The layouts, codes and channel tables *assigned* in ``mod`` (not those it imports)."""
    tree = ast.parse(Path(mod.__file__).read_text())
    names = [t.id for node in tree.body if isinstance(node, ast.Assign | ast.AnnAssign)
             for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
             if isinstance(t, ast.Name)]  # fmt: skip
    return [v for n in names if isinstance(v := getattr(mod, n), Layout | Codes | Channels)]


def _constant_table(modules: Iterable[str]) -> dict[str, tuple[str, int]]:
    """Constant name -> (generated module, value) over all declarations; duplicates refused."""
    table: dict[str, tuple[str, int]] = {}
    for name in modules:
        gen = name.rsplit(".", 1)[0] + ".slots"
        for item in _items(importlib.import_module(name)):
            for const, value, _ in item.constants():
                if const in table and table[const] != (gen, value):
                    raise TwinError(f"constant {const} declared in {table[const][0]} and {gen}")
                table[const] = (gen, value)
    return table


def render(name: str, table: dict[str, tuple[str, int]] | None = None) -> str:
    """Source of the generated ``slots`` module of declaration module ``name``."""
    mod = importlib.import_module(name)
    table = _constant_table(declaration_modules()) if table is None else table
    gen = name.rsplit(".", 1)[0] + ".slots"
    items = _items(mod)
    src = "twin/" + "/".join(name.split(".")[1:]) + ".py"
    head = [
        f'"""Slot indices, codes and channel tables of ``{gen.rsplit(".", 1)[0]}``.',
        "",
        f"Generated from ``{src}`` by ``python -m twin.core.layout``:",
        "do not edit; change the declaration and generate again (a test fails when this file",
        'is stale)."""',
        "",
        "# fmt: off",
    ]
    body: list[str] = []
    writers: list[str] = []
    imports: dict[str, set[str]] = {}
    for item in items:
        body.append("")
        if isinstance(item, Layout):
            body.append(f"# {item.title} ({item.prefix}_*)")
        elif isinstance(item, Codes):
            body.append(f"# {item.title} codes ({item.prefix}_*)")
        else:
            body.append(f"# {item.title} ({item.prefix}_*)")
        for const, value, comment in item.constants():
            body.append(f"{const} = {value}  # {comment}")
        if isinstance(item, Channels):
            body.append(f"{item.table_name} = (")
            for c in item.channels:
                body.append(f"    ({c.name!r}, {c.unit!r}, {c.doc!r}),")
            body.append(")")
            if item.writer is not None:
                writers += item.writer_lines()
                for const in set(_CONST.findall(item.expressions())):
                    where = table.get(const)
                    if where is not None and where[0] != gen:
                        imports.setdefault(where[0], set()).add(const)
    lines = head
    if writers:
        imports.setdefault("twin.core.jit", set()).add("njit")
        lines.append("")
        for m in sorted(imports):
            lines.append(f"from {m} import {', '.join(sorted(imports[m]))}")
    lines += body + writers
    return "\n".join(lines) + "\n"


def generated_path(name: str) -> Path:
    return _TWIN.joinpath(*name.split(".")[1:-1], "slots.py")


def generate(write: bool = True) -> list[Path]:
    """Render every declaration module's ``slots.py``; write the changed ones (or, with
    ``write=False``, only list them). Returns the paths that differ(ed)."""
    mods = declaration_modules()
    table = _constant_table(mods)
    changed = []
    for name in mods:
        path = generated_path(name)
        text = render(name, table)
        if not path.exists() or path.read_text() != text:
            changed.append(path)
            if write:
                path.write_text(text)
    return changed


def check_generated() -> list[Path]:
    """Generated files that are missing or stale (empty when all are current)."""
    return generate(write=False)


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "--check":
        stale = check_generated()
        for p in stale:
            print(f"stale: {p}")
        return 1 if stale else 0
    for p in generate():
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    # run the imported module's main (isinstance checks need twin.core.layout, not __main__)
    from twin.core import layout as _layout

    sys.exit(_layout.main())
