"""Parameter-set machinery shared by every subsystem.

A parameter set is a frozen dataclass whose fields are declared with :func:`param`, which records
the SI unit, where the value comes from, and the admissible range. Construction validates every
field and raises :class:`~twin.core.errors.ParameterError` naming the field, the value and the unit.
Unit conversions happen only at the edges of the twin; everything here is SI, and the unit is part
of each field name (``piston_area_a_m2``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from twin.core.errors import ParameterError, shown

__all__ = ["ParamSet", "describe", "param", "replace_checked"]


def param(
    default: Any,
    unit: str,
    source: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    kind: type = float,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """Declare a parameter field with its unit, its source and its admissible range.

    Parameters
    ----------
    default : value
        Default value (SI).
    unit : str
        SI unit as printed in errors ("Pa", "m^3", "1" for dimensionless).
    source : str
        Where the value comes from: "[AL] 3.3", "datasheet", "assumed: ...".
    gt, ge, lt, le : float, optional
        Strict and non-strict bounds.
    kind : type
        ``float`` (ints accepted and converted), ``int``, ``bool`` or ``str``.
    choices : tuple of str, optional
        Allowed values of a ``str`` parameter.
    """
    meta = {
        "unit": unit,
        "source": source,
        "gt": gt,
        "ge": ge,
        "lt": lt,
        "le": le,
        "kind": kind,
        "choices": choices,
    }
    return dataclasses.field(default=default, metadata=meta)


#: Bounds on what a parameter can hold (assumed: far beyond any rig's use, small enough that
#: a mistyped value is refused before anything is allocated for it).
MAX_INT = 2**63 - 1  # the compiled kernels' int64
MAX_ITEMS = 100_000  # numbers in a list parameter
MAX_CHARS = 10_000  # characters of a string parameter (descriptions)


def _fail(obj: Any, name: str, value: Any, unit: str, why: str) -> None:
    unit_txt = "" if unit in ("", "1") else f" {unit}"
    raise ParameterError(f"{type(obj).__name__}.{name} = {shown(value)}{unit_txt}: {why}")


class ParamSet:
    """Mixin for frozen parameter dataclasses: validates every :func:`param` field."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            meta = f.metadata
            if "unit" not in meta:
                continue
            value = getattr(self, f.name)
            unit = meta["unit"]
            kind = meta["kind"]
            if kind is float:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    _fail(self, f.name, value, unit, "must be a number")
                try:
                    value = float(value)
                except OverflowError:
                    _fail(self, f.name, value, unit, "must be a finite number (too large)")
                if not math.isfinite(value):
                    _fail(self, f.name, value, unit, "must be finite")
                object.__setattr__(self, f.name, value)
            elif kind is int:
                if isinstance(value, bool) or not isinstance(value, int):
                    _fail(self, f.name, value, unit, "must be an integer")
                if not -MAX_INT - 1 <= value <= MAX_INT:
                    _fail(self, f.name, value, unit, "must fit a 64-bit signed integer")
            elif kind is bool:
                if not isinstance(value, bool):
                    _fail(self, f.name, value, unit, "must be true or false")
                continue
            elif kind is tuple:
                if isinstance(value, list):
                    value = tuple(value)
                if not isinstance(value, tuple) or not value:
                    _fail(self, f.name, value, unit, "must be a non-empty list of numbers")
                if len(value) > MAX_ITEMS:
                    _fail(self, f.name, value, unit, f"must hold at most {MAX_ITEMS} numbers")
                for item in value:
                    if isinstance(item, bool) or not isinstance(item, int | float):
                        _fail(self, f.name, value, unit, "must be a list of numbers")
                    try:
                        finite = math.isfinite(item)
                    except OverflowError:
                        finite = False
                    if not finite:
                        _fail(self, f.name, value, unit, "must hold finite numbers")
                value = tuple(float(item) for item in value)
                object.__setattr__(self, f.name, value)
                for item in value:
                    self._check_bounds(f.name, item, value, unit, meta)
                continue
            elif kind is str:
                if not isinstance(value, str):
                    _fail(self, f.name, value, unit, "must be a string")
                if len(value) > MAX_CHARS:
                    _fail(self, f.name, value, unit, f"must be at most {MAX_CHARS} characters")
                if meta["choices"] is not None and value not in meta["choices"]:
                    _fail(self, f.name, value, unit, f"must be one of {list(meta['choices'])}")
                continue
            self._check_bounds(f.name, value, value, unit, meta)
        self._check()

    def _check_bounds(self, name: str, item: float, value: Any, unit: str, meta: Any) -> None:
        what = "must be" if item is value else "must all be"
        if meta["gt"] is not None and not item > meta["gt"]:
            _fail(self, name, value, unit, f"{what} > {meta['gt']:g}")
        if meta["ge"] is not None and not item >= meta["ge"]:
            _fail(self, name, value, unit, f"{what} >= {meta['ge']:g}")
        if meta["lt"] is not None and not item < meta["lt"]:
            _fail(self, name, value, unit, f"{what} < {meta['lt']:g}")
        if meta["le"] is not None and not item <= meta["le"]:
            _fail(self, name, value, unit, f"{what} <= {meta['le']:g}")

    def _check(self) -> None:
        """Cross-field consistency checks; subclasses override."""

    def _fail(self, name: str, why: str) -> None:
        f = {g.name: g for g in dataclasses.fields(self)}[name]  # type: ignore[arg-type]
        _fail(self, name, getattr(self, name), f.metadata.get("unit", ""), why)


def describe(params: Any) -> list[tuple[str, Any, str, str]]:
    """Rows (field, value, unit, source) of a parameter set, for reports and summaries."""
    rows = []
    for f in dataclasses.fields(params):
        if "unit" in f.metadata:
            rows.append((f.name, getattr(params, f.name), f.metadata["unit"], f.metadata["source"]))
    return rows


def replace_checked(params: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` that names unknown fields in a :class:`ParameterError`."""
    names = {f.name for f in dataclasses.fields(params)}
    for key in changes:
        if key not in names:
            raise ParameterError(
                f"{type(params).__name__} has no parameter {key!r}; known: {sorted(names)}"
            )
    return dataclasses.replace(params, **changes)
