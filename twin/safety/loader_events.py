r"""Fault injection and operator inputs of the control loader (``[[events]]`` of a
``kind = "stick"`` scenario).

Fault injection (``[[events]]`` of a ``kind = "stick"`` scenario, applied at the first control
tick at or after ``time_s``): LVDT failure (its rail), stuck, NaN; grip force drop-out (0 N),
bias, failure (its rail), NaN; motor runaway (the amplifier drives the current to its limit in
one direction); controller overrun (no controller ticks for a duration: the current is held);
``estop`` and ``reset``.

The kinds, the fields each needs and how its argument is packed are the rows of
:data:`twin.safety.event_kinds.LOADER_EVENT_TABLE`; :func:`loader_apply_event` is their physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import ClassVar

import numpy as np

from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.safety.event_kinds import LOADER_EVENT_TABLE, LOADER_SENSOR_NAMES
from twin.safety.layouts import LOADER_EVENT_KINDS
from twin.safety.loader_supervisor import LoaderSafetyParams, loader_trip_log
from twin.safety.slots import (
    FM_BIAS,
    FM_DROPOUT,
    FM_FIXED,
    FM_NAN,
    FM_OK,
    FM_STUCK,
    LEV_A,
    LEV_CODE,
    LEVK_CONTROLLER_OVERRUN,
    LEVK_ESTOP,
    LEVK_GRIP_FORCE_BIAS,
    LEVK_GRIP_FORCE_DROPOUT,
    LEVK_GRIP_FORCE_FAILURE,
    LEVK_LVDT_FAILURE,
    LEVK_LVDT_STUCK,
    LEVK_MOTOR_RUNAWAY,
    LEVK_RESET,
    LEVK_SENSOR_NAN,
    LF_MODE,
    LF_OVERRUN_UNTIL,
    LF_RUNAWAY,
    LF_VAL,
    LOG_RESET,
    LSEN_F,
    LSEN_X,
    LTRIP_ARMED,
    LV_CAUSE,
    LV_DIS_T,
    LV_ESTOP,
    LV_I_T,
    LV_LAST_CTRL,
    N_LEV,
)

__all__ = ["LOADER_KIND_NAMES", "LoaderEventParams", "loader_apply_event", "loader_sensor_out",
           "pack_loader_events"]  # fmt: skip

#: The loader's event kinds, in the order of their codes (LEVK_*).
LOADER_KIND_NAMES = LOADER_EVENT_KINDS.names
_KIND = {k.name: k for k in LOADER_EVENT_TABLE}


@dataclass(frozen=True)
class LoaderEventParams(ParamSet):
    """One injected fault or operator input of a control-loader scenario (``[[events]]``)."""

    kind: str = param("estop", "", "scenario", kind=str, choices=LOADER_KIND_NAMES)
    time_s: float = param(0.0, "s", "scenario: when the event happens", ge=0.0)
    sensor: str = param("", "", "scenario: grip_force|lvdt (sensor_nan)", kind=str)
    bias_n: float = param(0.0, "N", "scenario: grip_force_bias offset", ge=-1e4, le=1e4)
    direction: float = param(
        0.0, "1", "scenario: motor_runaway side, +1 or -1 (of the current limit)", ge=-1.0, le=1.0
    )
    duration_s: float = param(
        0.0, "s", "scenario: controller_overrun length (missed control ticks)", ge=0.0, le=1e3
    )

    #: fields each kind needs (besides kind and time_s) and must be set
    NEEDS: ClassVar[dict[str, tuple[str, ...]]] = {k.name: k.needs for k in LOADER_EVENT_TABLE}

    def _check(self) -> None:
        defaults = LoaderEventParams.__dataclass_fields__
        allowed = set(self.NEEDS.get(self.kind, ()))
        for name in ("sensor", "bias_n", "direction", "duration_s"):
            if name not in allowed and getattr(self, name) != defaults[name].default:
                self._fail(name, f"does not apply to kind = {self.kind!r}")
        for name in allowed:
            if getattr(self, name) == defaults[name].default:
                self._fail(name, f"must be set for kind = {self.kind!r}")
        if self.kind == "sensor_nan" and self.sensor not in LOADER_SENSOR_NAMES[:2]:
            self._fail("sensor", f"must be one of {list(LOADER_SENSOR_NAMES[:2])}")
        if self.kind == "motor_runaway" and abs(self.direction) != 1.0:
            self._fail("direction", "must be +1 or -1")
        if self.kind == "controller_overrun" and self.duration_s <= 0.0:
            self._fail("duration_s", "must be > 0")


def pack_loader_events(events: tuple, dt_s: float, p: LoaderSafetyParams,
                       current_limit_a: float) -> np.ndarray:  # fmt: skip
    """Rows (n, N_LEV) of the event schedule, sorted by time (file order at equal times)."""
    ctx = SimpleNamespace(
        dt=dt_s,
        lvdt_range_rad=p.lvdt_range_rad,
        grip_force_range_n=p.grip_force_range_n,
        current_limit_a=current_limit_a,
    )
    rows = []
    for n, ev in enumerate(events):
        code = LOADER_EVENT_KINDS.code(ev.kind)
        a, _ = _KIND[ev.kind].pack(ev, ctx)
        tick = math.ceil(ev.time_s / dt_s - 1e-9)
        rows.append((tick, code, a, n))
    rows.sort(key=lambda r: (r[0], r[3]))
    out = np.zeros((len(rows), N_LEV))
    for j, r in enumerate(rows):
        out[j] = r[:N_LEV]
    return out


# ---- compiled parts --------------------------------------------------------------------------
@njit
def loader_sensor_out(flt, s, value) -> float:
    """Output of sensor ``s`` (0 grip force, 1 LVDT) after its injected fault."""
    mode = int(flt[LF_MODE + s])
    if mode == FM_OK:
        return value
    if mode == FM_DROPOUT:
        return 0.0
    if mode == FM_BIAS:
        return value + flt[LF_VAL + s]
    if mode == FM_NAN:
        return math.nan
    return flt[LF_VAL + s]  # stuck (value at onset) or the rail


@njit
def loader_apply_event(e, flt, svs, trips, evs, k, f_m, th_m, force, angle):
    """Apply event row ``e`` at tick ``k`` (``f_m``, ``th_m``: the sensors' outputs before it)."""
    code = int(e[LEV_CODE])
    if code == LEVK_LVDT_FAILURE:
        flt[LF_MODE + LSEN_X] = FM_FIXED
        flt[LF_VAL + LSEN_X] = e[LEV_A]
    elif code == LEVK_LVDT_STUCK:
        flt[LF_MODE + LSEN_X] = FM_STUCK
        flt[LF_VAL + LSEN_X] = th_m
    elif code == LEVK_GRIP_FORCE_DROPOUT:
        flt[LF_MODE + LSEN_F] = FM_DROPOUT
    elif code == LEVK_GRIP_FORCE_BIAS:
        flt[LF_MODE + LSEN_F] = FM_BIAS
        flt[LF_VAL + LSEN_F] = e[LEV_A]
    elif code == LEVK_GRIP_FORCE_FAILURE:
        flt[LF_MODE + LSEN_F] = FM_FIXED
        flt[LF_VAL + LSEN_F] = e[LEV_A]
    elif code == LEVK_SENSOR_NAN:
        flt[LF_MODE + int(e[LEV_A])] = FM_NAN
    elif code == LEVK_MOTOR_RUNAWAY:
        flt[LF_RUNAWAY] = e[LEV_A]
    elif code == LEVK_CONTROLLER_OVERRUN:
        flt[LF_OVERRUN_UNTIL] = k + e[LEV_A]
    elif code == LEVK_ESTOP:
        svs[LV_ESTOP] = 1.0
    elif code == LEVK_RESET:
        svs[LV_ESTOP] = 0.0
        if svs[LV_CAUSE] != LTRIP_ARMED:
            svs[LV_CAUSE] = LTRIP_ARMED
            svs[LV_DIS_T] = 0.0
            svs[LV_I_T] = 0.0
            svs[LV_LAST_CTRL] = k
            loader_trip_log(trips, evs, k, LOG_RESET, LTRIP_ARMED, 0.0, 0.0, -1, force, angle)
