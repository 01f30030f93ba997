"""Project exceptions.

Every error a user can cause (bad scenario, bad parameter, unstable run) is one of these, with a
message that names the field, the value and the unit, so the CLI can print it on one line.
"""

__all__ = ["DivergenceError", "ParameterError", "ScenarioError", "TwinError", "shown"]


def shown(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for error messages about user values
    (a 400-digit number or a 100 kB string stays one readable line)."""
    try:
        r = repr(value)
    except ValueError:  # an int beyond Python's digit limit for str()
        return f"<integer of about {value.bit_length() * 0.30103:.0f} digits>"  # type: ignore[attr-defined]
    if len(r) <= limit:
        return r
    return f"{r[: limit - 20]}...({len(r)} characters)"


class TwinError(Exception):
    """Base class of all errors raised by the twin."""


class ParameterError(TwinError, ValueError):
    """A parameter is out of range, has the wrong type or contradicts another one."""


class ScenarioError(TwinError, ValueError):
    """A scenario file is malformed, has unknown keys or invalid values."""


class DivergenceError(TwinError, RuntimeError):
    """The simulation produced a non-finite or out-of-bounds state."""
