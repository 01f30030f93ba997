"""The twin's unit strings as FMI 2.0 units: SI base-unit exponents (and a factor).

A unit string is a product of symbols separated by spaces, each optionally raised to an integer
power (``m^3``), with at most one ``/`` dividing numerator and denominator: ``N m/A``,
``m^3/s``, ``A s/rad``, ``1/N``. ``1`` is dimensionless; ``""`` means no unit.
"""

from __future__ import annotations

import math

__all__ = ["BASE_UNITS", "base_unit"]

#: FMI 2.0 BaseUnit exponents
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

_SYMBOLS: dict[str, tuple[dict[str, int], float]] = {
    "kg": ({"kg": 1}, 1.0),
    "m": ({"m": 1}, 1.0),
    "s": ({"s": 1}, 1.0),
    "A": ({"A": 1}, 1.0),
    "K": ({"K": 1}, 1.0),
    "mol": ({"mol": 1}, 1.0),
    "cd": ({"cd": 1}, 1.0),
    "rad": ({"rad": 1}, 1.0),
    "rev": ({"rad": 1}, 2.0 * math.pi),
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
    "J": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "W": ({"kg": 1, "m": 2, "s": -3}, 1.0),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0),
    "Hz": ({"s": -1}, 1.0),
    "1": ({}, 1.0),
}


def _product(text: str, sign: int, exps: dict[str, int]) -> float:
    factor = 1.0
    for token in text.split():
        sym, _, power = token.partition("^")
        if sym not in _SYMBOLS:
            raise ValueError(f"unit symbol {sym!r} (in {text!r}) is not one of {list(_SYMBOLS)}")
        try:
            p = int(power) if power else 1
        except ValueError:
            raise ValueError(f"unit power {power!r} (in {text!r}) is not an integer") from None
        base, f = _SYMBOLS[sym]
        for k, e in base.items():
            exps[k] = exps.get(k, 0) + sign * p * e
        factor *= f ** (sign * p)
    return factor


def base_unit(unit: str) -> tuple[dict[str, int], float]:
    """SI base-unit exponents (non-zero ones only) and the factor of unit string ``unit``.

    Examples
    --------
    >>> base_unit("N m/A")
    ({'kg': 1, 'm': 2, 's': -2, 'A': -1}, 1.0)
    """
    num, sep, den = unit.partition("/")
    if "/" in den:
        raise ValueError(f"unit {unit!r}: at most one '/'")
    exps: dict[str, int] = {}
    factor = _product(num, 1, exps)
    if sep:
        factor *= _product(den, -1, exps)
    return {k: exps[k] for k in BASE_UNITS if exps.get(k)}, factor
