"""The tables of injectable events: one row per kind of fault or operator input.

A row names the kind, says what it does, lists the fields of ``[[events]]`` it needs (and may
take) and packs its two arguments for the compiled loop; the physics of each kind lives in
:func:`twin.safety.events.apply_event` (air-load stations) and
:func:`twin.safety.loader_events.loader_apply_event` (control loader), switched on the codes
generated from these tables (``EVK_*``, ``LEVK_*``). Adding a kind is one row here plus its
physics there.

Pack functions take the event's parameters ``e`` and a context ``c``: for the air-load stations
``c.dt`` [s], ``c.station`` (index, -1 = all), ``c.pressure_range`` (min, max) [Pa],
``c.spool_limit`` and ``c.density`` (of the station's circuit); for the loader ``c.dt``,
``c.lvdt_range_rad``, ``c.grip_force_range_n`` and ``c.current_limit_a``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = [
    "EVENT_TABLE",
    "LOADER_EVENT_TABLE",
    "LOADER_SENSOR_NAMES",
    "SENSOR_NAMES",
    "EventKind",
    "leak_coefficient",
]

#: Air-load station sensors, in the order of their codes (SEN_*).
SENSOR_NAMES = ("load_cell", "pressure_a", "pressure_b", "dut_position")
#: Control-loader sensors, in the order of their codes (LSEN_*).
LOADER_SENSOR_NAMES = ("grip_force", "lvdt", "motor_encoder")

_CD_ORIFICE = 0.61  # assumed: sharp-edged orifice discharge coefficient (burst, leak)
RAIL = -1.25  # assumed: a failed loader channel reads its amplifier's negative rail (-125 %)


def leak_coefficient(diameter_m: float, density_kg_m3: float) -> float:
    """Flow coefficient K [m^3/(s Pa^0.5)] of a sharp-edged orifice: q = K sqrt(dp)."""
    area = math.pi * diameter_m**2 / 4.0
    return _CD_ORIFICE * area * math.sqrt(2.0 / density_kg_m3)


def _none(e: Any, c: Any) -> tuple[float, float]:
    return 0.0, 0.0


@dataclass(frozen=True)
class EventKind:
    """One kind of event: its name, what it does, the fields it needs and may take, whether
    it applies to all stations when none is named, and how its arguments are packed."""

    name: str
    doc: str
    needs: tuple[str, ...] = ()
    optional: tuple[str, ...] = ()
    all_stations: bool = False
    pack: Callable[[Any, Any], tuple[float, float]] = _none


def _open_loop_reading(e: Any, c: Any) -> tuple[float, float]:
    lo, hi = c.pressure_range
    return float(SENSOR_NAMES.index(e.sensor)), lo - 0.25 * (hi - lo)


EVENT_TABLE: tuple[EventKind, ...] = (
    EventKind("load_cell_dropout", "the load-cell output reads 0 N"),
    EventKind("load_cell_bias", "the load-cell output is offset by bias_n", ("bias_n",),
              pack=lambda e, c: (e.bias_n, 0.0)),
    EventKind("load_cell_stuck", "the load-cell output holds its value at the onset"),
    EventKind("pressure_sensor_failure", "a pressure transducer reads its open 4-20 mA loop "
              "(-25 % of span)", ("sensor",), pack=_open_loop_reading),
    EventKind("sensor_nan", "a sensor channel reads NaN", ("sensor",),
              pack=lambda e, c: (float(SENSOR_NAMES.index(e.sensor)), 0.0)),
    EventKind("spool_stuck", "the load servo valve's spool sticks where it is"),
    EventKind("spool_hardover", "the spool is driven to its limit (direction +1 or -1)",
              ("direction",), pack=lambda e, c: (e.direction * c.spool_limit, 0.0)),
    EventKind("hose_burst", "a sharp-edged orifice from a chamber to atmosphere",
              ("chamber", "orifice_diameter_m"),
              pack=lambda e, c: (0.0 if e.chamber == "a" else 1.0,
                                 leak_coefficient(e.orifice_diameter_m, c.density))),
    EventKind("external_leak", "a small external leak of a chamber (as hose_burst)",
              ("chamber", "orifice_diameter_m"),
              pack=lambda e, c: (0.0 if e.chamber == "a" else 1.0,
                                 leak_coefficient(e.orifice_diameter_m, c.density))),
    EventKind("supply_loss", "the pump stops; an ideal source decays over decay_time_s",
              optional=("decay_time_s",), pack=lambda e, c: (e.decay_time_s, 0.0)),
    EventKind("controller_overrun", "the force controller misses its ticks for duration_s",
              ("duration_s",), pack=lambda e, c: (float(round(e.duration_s / c.dt)), 0.0)),
    EventKind("estop", "the operator's E-stop", all_stations=True),
    EventKind("reset", "re-arms a tripped station", all_stations=True),
    EventKind("comm_loss", "the external inputs stopped arriving (raised by the packet I/O "
              "after realtime.input_timeout_s; injected here, it trips at once)",
              all_stations=True),
)  # fmt: skip

LOADER_EVENT_TABLE: tuple[EventKind, ...] = (
    EventKind("lvdt_failure", "the LVDT reads its amplifier's negative rail",
              pack=lambda e, c: (RAIL * c.lvdt_range_rad, 0.0)),
    EventKind("lvdt_stuck", "the LVDT output holds its value at the onset"),
    EventKind("grip_force_dropout", "the grip force sensor reads 0 N"),
    EventKind("grip_force_bias", "the grip force is offset by bias_n", ("bias_n",),
              pack=lambda e, c: (e.bias_n, 0.0)),
    EventKind("grip_force_failure", "the grip force sensor reads its negative rail",
              pack=lambda e, c: (RAIL * c.grip_force_range_n, 0.0)),
    EventKind("sensor_nan", "a sensor channel (grip_force or lvdt) reads NaN", ("sensor",),
              pack=lambda e, c: (float(LOADER_SENSOR_NAMES.index(e.sensor)), 0.0)),
    EventKind("motor_runaway", "the amplifier drives its current limit (direction +1 or -1)",
              ("direction",), pack=lambda e, c: (e.direction * c.current_limit_a, 0.0)),
    EventKind("controller_overrun", "the controller misses its ticks for duration_s",
              ("duration_s",), pack=lambda e, c: (float(round(e.duration_s / c.dt)), 0.0)),
    EventKind("estop", "the operator's E-stop"),
    EventKind("reset", "re-arms the tripped loader"),
)  # fmt: skip
