"""Physics-consistency checks of runs for users' own tests: assertion helpers, the checks
behind ``twin check`` and a pytest plugin (``pytest --twin-scenarios DIR``)."""

from twin.testing.assertions import (
    ConsistencyError,
    assert_converges,
    assert_force_path,
    assert_mass_balance,
    assert_no_trip,
    assert_power_balance,
    assert_tracks,
)
from twin.testing.checks import (
    check_run,
    consistency_of,
    convergence,
    format_checks,
    metric_changes,
)

__all__ = [
    "ConsistencyError",
    "assert_converges",
    "assert_force_path",
    "assert_mass_balance",
    "assert_no_trip",
    "assert_power_balance",
    "assert_tracks",
    "check_run",
    "consistency_of",
    "convergence",
    "format_checks",
    "metric_changes",
]
