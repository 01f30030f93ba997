"""Project exceptions.

Every error a user can cause (bad scenario, bad parameter, unstable run) is one of these, with a
message that names the field, the value and the unit, so the CLI can print it on one line.
"""

__all__ = ["DivergenceError", "ParameterError", "ScenarioError", "TwinError"]


class TwinError(Exception):
    """Base class of all errors raised by the twin."""


class ParameterError(TwinError, ValueError):
    """A parameter is out of range, has the wrong type or contradicts another one."""


class ScenarioError(TwinError, ValueError):
    """A scenario file is malformed, has unknown keys or invalid values."""


class DivergenceError(TwinError, RuntimeError):
    """The simulation produced a non-finite or out-of-bounds state."""
