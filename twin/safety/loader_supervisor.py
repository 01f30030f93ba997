r"""Control-loader supervisor and fault injection: the safety chain of the pilot's active stick.

Equation page
-------------
The analogue of the air-load stations' by-pass supervisor (:mod:`twin.safety.supervisor`) for the
control loader ([CL], SPEC 3). It runs in the stick's compiled loop at every control tick
(10 kHz), before the dynamic-inversion controller and independently of it (a separate
real-time task with its own sensor, the motor encoder), and trips on the first of:

=========================  ====================================================================
cause                      condition (all limits are ``[loader_safety]`` parameters)
=========================  ====================================================================
``estop``                  the E-stop input (an ``estop`` event)
``sensor_nan``             the grip force sensor or the LVDT reads NaN or infinite
``sensor_range``           the grip force beyond ``grip_force_range_n``, or the LVDT beyond
                           ``lvdt_range_rad``, by more than ``sensor_range_margin`` of the range
                           (a broken bridge or secondary drives the amplifier to its rail)
``watchdog``               no controller tick for ``watchdog_timeout_s`` (overrun)
``sensor_disagreement``    LVDT and motor encoder (through the gear ratio) differ by more than
                           ``lvdt_encoder_disagreement_rad`` for ``lvdt_encoder_time_s``
``stick_angle``            the stick (LVDT or encoder) beyond ``stick_angle_limit_rad`` with
                           the motor pushing it outward by more than
                           ``stick_angle_torque_n_m`` (the pilot may hold the stick on its
                           stops; the loader must not drive it there)
``stick_rate``             the stick rate (filtered encoder derivative) above
                           ``stick_rate_limit_rad_s``
``current_limit``          the amplifier's current at its limit (within 0.1 %) in one direction
                           for ``current_limit_time_s`` (runaway against the pilot)
=========================  ====================================================================

The motor encoder: the gearbox is rigid in the twin (its inertia is the joint's armature), so
the encoder on the motor shaft reads :math:`N\theta` quantised to ``encoder_counts_per_rev``;
backlash and gearbox compliance are not modelled. A grip-force drop-out or a small bias has no
independent check (one force sensor); the loader then renders the wrong model, which the angle
and rate limits bound.

A trip **latches**: the amplifier's power stage is disabled (motor current zero, whatever the
controller or a faulty amplifier asks; no brake is modelled: the stick is left to its passive
feel, damper and gearbox friction) and the controller is held in reset, its model stick at the
measured angle, until a ``reset`` event re-arms the loader (bumpless: the model restarts where
the stick is); a condition that persists trips again at the next tick. Every trip and reset is
logged (time, cause, value, limit, the pilot's force and the stick angle).

Fault injection (``[[events]]`` of a ``kind = "stick"`` scenario, applied at the first control
tick at or after ``time_s``): LVDT failure (its rail), stuck, NaN; grip force drop-out (0 N),
bias, failure (its rail), NaN; motor runaway (the amplifier drives the current to its limit in
one direction); controller overrun (no controller ticks for a duration: the current is held);
``estop`` and ``reset``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from twin.core.jit import njit
from twin.core.params import ParamSet, param

__all__ = [
    "LOADER_CAUSES",
    "LOADER_EVENT_KINDS",
    "LOADER_SENSORS",
    "LoaderEventParams",
    "LoaderSafetyParams",
    "loader_apply_event",
    "loader_supervise",
    "pack_loader_events",
    "pack_loader_safety",
]

LOADER_CAUSES = (
    "armed", "estop", "sensor_nan", "sensor_range", "watchdog", "sensor_disagreement",
    "stick_angle", "stick_rate", "current_limit",
)  # fmt: skip
(T_NONE, T_ESTOP, T_NAN, T_RANGE, T_WATCHDOG, T_DISAGREE, T_ANGLE, T_RATE,
 T_CURRENT) = range(len(LOADER_CAUSES))  # fmt: skip
LOADER_SENSORS = ("grip_force", "lvdt", "motor_encoder")
SN_F, SN_X, SN_ENC = 0, 1, 2

# ---- packed limits (N_LP,) -------------------------------------------------------------------
(LP_ON, LP_F_RANGE, LP_X_RANGE, LP_MARGIN, LP_WD_T, LP_DIS, LP_DIS_T, LP_ANGLE, LP_ANGLE_T,
 LP_RATE, LP_IMAX, LP_I_T, LP_ENC_Q, LP_GEAR, LP_RATE_A, LP_KTN) = range(16)  # fmt: skip
N_LP = 16

# ---- supervisor state (N_LV,) ----------------------------------------------------------------
(LV_CAUSE, LV_ESTOP, LV_LAST_CTRL, LV_DIS_T, LV_I_T, LV_ENC_PREV, LV_RATE, LV_I_SIGN,
 LV_PRIMED) = range(9)  # fmt: skip
N_LV = 9

# ---- faults (N_LF,): per-sensor mode and value, runaway direction, overrun end ---------------
FM_OK, FM_DROPOUT, FM_BIAS, FM_STUCK, FM_FIXED, FM_NAN = 0, 1, 2, 3, 4, 5
LF_MODE, LF_VAL = 0, 2  # 2 modes (grip force, LVDT), 2 values
LF_RUNAWAY, LF_OVERRUN_UNTIL = 4, 5
N_LF = 6

LOADER_EVENT_KINDS = (
    "lvdt_failure", "lvdt_stuck", "grip_force_dropout", "grip_force_bias", "grip_force_failure",
    "sensor_nan", "motor_runaway", "controller_overrun", "estop", "reset",
)  # fmt: skip
(E_X_FAIL, E_X_STUCK, E_F_DROPOUT, E_F_BIAS, E_F_FAIL, E_NAN, E_RUNAWAY, E_OVERRUN, E_ESTOP,
 E_RESET) = range(1, len(LOADER_EVENT_KINDS) + 1)  # fmt: skip
EV_TICK, EV_CODE, EV_A = 0, 1, 2
N_EV = 3
RAIL = -1.25  # assumed: a failed channel reads its amplifier's negative rail, -125 % of range

# ---- log rows: (tick, cause, value, limit, kind, sensor or -1, pilot force, stick angle) ----
LOG_TRIP, LOG_RESET = 1.0, 2.0
N_LOG = 8
MAX_LOG = 64
ES_NEXT, ES_NLOG = 0, 1


@dataclass(frozen=True)
class LoaderSafetyParams(ParamSet):
    """Control-loader supervisor limits (``[loader_safety]``)."""

    enabled: bool = param(True, "", "assumed: the loader's safety chain is armed", kind=bool)
    stick_angle_limit_rad: float = param(
        0.30, "rad", "assumed: 0.05 rad inside the +-0.35 rad hard stops (twin/mjcf/stick)",
        gt=0.0, le=0.35,
    )  # fmt: skip
    stick_angle_torque_n_m: float = param(
        6.0, "N m", "assumed: outward motor torque (3 A) above what the DI controller spends "
        "following the model stick to its travel (measured <= 4.6 N m, stick-strong-long)",
        ge=0.0,
    )  # fmt: skip
    stick_rate_limit_rad_s: float = param(
        8.0, "rad/s", "assumed: above a pilot's fastest stick input (about 5 rad/s) and the "
        "model stick's free swing at full travel (sqrt(K1/J) x 0.35 = 7.9 rad/s)", gt=0.0,
    )  # fmt: skip
    rate_filter_hz: float = param(
        100.0, "Hz", "assumed: low-pass of the encoder's backward difference", gt=0.0
    )
    current_limit_time_s: float = param(
        0.1, "s", "assumed: the current-limited limit cycles of [CL] Figs 4-8 and 17 (shipped "
        "scenarios) sit at the limit for up to 54 ms at a time; a runaway holds it", gt=0.0,
        le=10.0,
    )  # fmt: skip
    grip_force_range_n: float = param(
        250.0, "N", "assumed: grip force sensor range (pilot forces of [CL] up to 60 N)", gt=0.0
    )
    lvdt_range_rad: float = param(
        0.40, "rad", "assumed: LVDT/RVDT span covers the +-0.35 rad stops", gt=0.35
    )
    sensor_range_margin: float = param(
        0.05, "1", "assumed: as the air-load stations' [safety].sensor_range_margin", gt=0.0,
        le=1.0,
    )  # fmt: skip
    lvdt_encoder_disagreement_rad: float = param(
        0.015, "rad", "assumed: 2.5 x the largest LVDT noise plus lag seen against the true "
        "angle (5.9 mrad, stick-noise-high)", gt=0.0,
    )  # fmt: skip
    lvdt_encoder_time_s: float = param(
        0.005, "s", "assumed: debounce of the disagreement trip", ge=0.0, le=10.0
    )
    watchdog_timeout_s: float = param(
        5.0e-4, "s", "assumed: as the air-load stations (5 missed ticks of 0.1 ms)", gt=0.0,
        le=1.0,
    )  # fmt: skip
    encoder_counts_per_rev: int = param(
        4096, "1", "assumed: motor encoder, 1024 lines x 4 (quadrature)", kind=int, ge=1
    )


@dataclass(frozen=True)
class LoaderEventParams(ParamSet):
    """One injected fault or operator input of a control-loader scenario (``[[events]]``)."""

    kind: str = param("estop", "", "scenario", kind=str, choices=LOADER_EVENT_KINDS)
    time_s: float = param(0.0, "s", "scenario: when the event happens", ge=0.0)
    sensor: str = param("", "", "scenario: grip_force|lvdt (sensor_nan)", kind=str)
    bias_n: float = param(0.0, "N", "scenario: grip_force_bias offset", ge=-1e4, le=1e4)
    direction: float = param(
        0.0, "1", "scenario: motor_runaway side, +1 or -1 (of the current limit)", ge=-1.0, le=1.0
    )
    duration_s: float = param(
        0.0, "s", "scenario: controller_overrun length (missed control ticks)", ge=0.0, le=1e3
    )

    NEEDS: ClassVar[dict[str, tuple[str, ...]]] = {
        "grip_force_bias": ("bias_n",),
        "sensor_nan": ("sensor",),
        "motor_runaway": ("direction",),
        "controller_overrun": ("duration_s",),
    }

    def _check(self) -> None:
        defaults = LoaderEventParams.__dataclass_fields__
        allowed = set(self.NEEDS.get(self.kind, ()))
        for name in ("sensor", "bias_n", "direction", "duration_s"):
            if name not in allowed and getattr(self, name) != defaults[name].default:
                self._fail(name, f"does not apply to kind = {self.kind!r}")
        for name in allowed:
            if getattr(self, name) == defaults[name].default:
                self._fail(name, f"must be set for kind = {self.kind!r}")
        if self.kind == "sensor_nan" and self.sensor not in LOADER_SENSORS[:2]:
            self._fail("sensor", f"must be one of {list(LOADER_SENSORS[:2])}")
        if self.kind == "motor_runaway" and abs(self.direction) != 1.0:
            self._fail("direction", "must be +1 or -1")
        if self.kind == "controller_overrun" and self.duration_s <= 0.0:
            self._fail("duration_s", "must be > 0")


def pack_loader_safety(p: LoaderSafetyParams, gear_ratio: float, current_limit_a: float,
                       ktn_n_m_a: float, dt_s: float) -> np.ndarray:  # fmt: skip
    """Row (N_LP,) of the loader supervisor's limits."""
    v = np.zeros(N_LP)
    v[LP_ON] = 1.0 if p.enabled else 0.0
    v[LP_F_RANGE], v[LP_X_RANGE] = p.grip_force_range_n, p.lvdt_range_rad
    v[LP_MARGIN] = p.sensor_range_margin
    v[LP_WD_T] = p.watchdog_timeout_s
    v[LP_DIS], v[LP_DIS_T] = p.lvdt_encoder_disagreement_rad, p.lvdt_encoder_time_s
    v[LP_ANGLE], v[LP_ANGLE_T] = p.stick_angle_limit_rad, p.stick_angle_torque_n_m
    v[LP_RATE] = p.stick_rate_limit_rad_s
    v[LP_IMAX], v[LP_I_T] = current_limit_a, p.current_limit_time_s
    v[LP_ENC_Q] = 2.0 * math.pi / p.encoder_counts_per_rev
    v[LP_GEAR] = gear_ratio
    v[LP_RATE_A] = 1.0 - math.exp(-2.0 * math.pi * p.rate_filter_hz * dt_s)
    v[LP_KTN] = ktn_n_m_a
    return v


def pack_loader_events(events: tuple, dt_s: float, p: LoaderSafetyParams,
                       current_limit_a: float) -> np.ndarray:  # fmt: skip
    """Rows (n, N_EV) of the event schedule, sorted by time (file order at equal times)."""
    rows = []
    for n, ev in enumerate(events):
        code = LOADER_EVENT_KINDS.index(ev.kind) + 1
        a = 0.0
        if code == E_X_FAIL:
            a = RAIL * p.lvdt_range_rad
        elif code == E_F_FAIL:
            a = RAIL * p.grip_force_range_n
        elif code == E_F_BIAS:
            a = ev.bias_n
        elif code == E_NAN:
            a = LOADER_SENSORS.index(ev.sensor)
        elif code == E_RUNAWAY:
            a = ev.direction * current_limit_a
        elif code == E_OVERRUN:
            a = round(ev.duration_s / dt_s)
        tick = math.ceil(ev.time_s / dt_s - 1e-9)
        rows.append((tick, code, a, n))
    rows.sort(key=lambda r: (r[0], r[3]))
    out = np.zeros((len(rows), N_EV))
    for j, r in enumerate(rows):
        out[j] = r[:N_EV]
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
def _log(trips, evs, tick, kind, cause, value, limit, sensor, force, angle):
    n = evs[ES_NLOG]
    if n < trips.shape[0]:
        r = trips[n]
        r[0], r[1], r[2], r[3] = tick, cause, value, limit
        r[4], r[5], r[6], r[7] = kind, sensor, force, angle
    evs[ES_NLOG] = n + 1


@njit
def loader_apply_event(e, flt, svs, trips, evs, k, f_m, th_m, force, angle):
    """Apply event row ``e`` at tick ``k`` (``f_m``, ``th_m``: the sensors' outputs before it)."""
    code = int(e[EV_CODE])
    if code == E_X_FAIL:
        flt[LF_MODE + SN_X] = FM_FIXED
        flt[LF_VAL + SN_X] = e[EV_A]
    elif code == E_X_STUCK:
        flt[LF_MODE + SN_X] = FM_STUCK
        flt[LF_VAL + SN_X] = th_m
    elif code == E_F_DROPOUT:
        flt[LF_MODE + SN_F] = FM_DROPOUT
    elif code == E_F_BIAS:
        flt[LF_MODE + SN_F] = FM_BIAS
        flt[LF_VAL + SN_F] = e[EV_A]
    elif code == E_F_FAIL:
        flt[LF_MODE + SN_F] = FM_FIXED
        flt[LF_VAL + SN_F] = e[EV_A]
    elif code == E_NAN:
        flt[LF_MODE + int(e[EV_A])] = FM_NAN
    elif code == E_RUNAWAY:
        flt[LF_RUNAWAY] = e[EV_A]
    elif code == E_OVERRUN:
        flt[LF_OVERRUN_UNTIL] = k + e[EV_A]
    elif code == E_ESTOP:
        svs[LV_ESTOP] = 1.0
    elif code == E_RESET:
        svs[LV_ESTOP] = 0.0
        if svs[LV_CAUSE] != T_NONE:
            svs[LV_CAUSE] = T_NONE
            svs[LV_DIS_T] = 0.0
            svs[LV_I_T] = 0.0
            svs[LV_LAST_CTRL] = k
            _log(trips, evs, k, LOG_RESET, T_NONE, 0.0, 0.0, -1, force, angle)


@njit
def _trip(svs, trips, evs, k, cause, value, limit, sensor, force, angle):
    svs[LV_CAUSE] = cause
    _log(trips, evs, k, LOG_TRIP, cause, value, limit, sensor, force, angle)
    return cause


@njit
def loader_supervise(vp, svs, trips, evs, k, dt, f_m, th_m, th_enc, i_prev, force, angle):
    """One supervisor tick at step ``k``: the grip force and LVDT outputs, the encoder angle
    (at the stick), the amplifier's current of the last tick; ``force``/``angle`` (the true
    pilot force and stick angle) go to the log. Returns the trip cause (0 = armed)."""
    # the supervisor's own rate: filtered backward difference of the encoder
    if svs[LV_PRIMED] > 0.5:
        raw = (th_enc - svs[LV_ENC_PREV]) / dt
        svs[LV_RATE] += vp[LP_RATE_A] * (raw - svs[LV_RATE])
    svs[LV_PRIMED] = 1.0
    svs[LV_ENC_PREV] = th_enc
    if vp[LP_ON] < 0.5 or svs[LV_CAUSE] != T_NONE:
        return int(svs[LV_CAUSE])
    if svs[LV_ESTOP] > 0.5:
        return _trip(svs, trips, evs, k, T_ESTOP, 1.0, 0.0, -1, force, angle)
    if not math.isfinite(f_m):
        return _trip(svs, trips, evs, k, T_NAN, f_m, 0.0, SN_F, force, angle)
    if not math.isfinite(th_m):
        return _trip(svs, trips, evs, k, T_NAN, th_m, 0.0, SN_X, force, angle)
    mg = 1.0 + vp[LP_MARGIN]
    if abs(f_m) > vp[LP_F_RANGE] * mg:
        return _trip(svs, trips, evs, k, T_RANGE, f_m, vp[LP_F_RANGE], SN_F, force, angle)
    if abs(th_m) > vp[LP_X_RANGE] * mg:
        return _trip(svs, trips, evs, k, T_RANGE, th_m, vp[LP_X_RANGE], SN_X, force, angle)
    late = (k - svs[LV_LAST_CTRL]) * dt
    if late > vp[LP_WD_T] + 0.5 * dt:
        return _trip(svs, trips, evs, k, T_WATCHDOG, late, vp[LP_WD_T], -1, force, angle)
    dis = abs(th_m - th_enc)
    if dis > vp[LP_DIS]:
        svs[LV_DIS_T] += dt
        if svs[LV_DIS_T] >= vp[LP_DIS_T]:
            return _trip(svs, trips, evs, k, T_DISAGREE, dis, vp[LP_DIS], SN_X, force, angle)
    else:
        svs[LV_DIS_T] = 0.0
    # the loader driving the stick outward beyond the angle limit (either angle measurement)
    th = th_m if abs(th_m) > abs(th_enc) else th_enc
    t_out = vp[LP_KTN] * i_prev * (1.0 if th > 0.0 else -1.0)
    if abs(th) > vp[LP_ANGLE] and t_out > vp[LP_ANGLE_T]:
        return _trip(svs, trips, evs, k, T_ANGLE, th, vp[LP_ANGLE], SN_ENC if th == th_enc
                     else SN_X, force, angle)  # fmt: skip
    w = svs[LV_RATE]
    if abs(w) > vp[LP_RATE]:
        return _trip(svs, trips, evs, k, T_RATE, w, vp[LP_RATE], SN_ENC, force, angle)
    imax = vp[LP_IMAX]
    sign = 1.0 if i_prev > 0.0 else -1.0
    if abs(i_prev) >= imax * (1.0 - 1e-3):
        if sign != svs[LV_I_SIGN]:
            svs[LV_I_T] = 0.0
        svs[LV_I_SIGN] = sign
        svs[LV_I_T] += dt
        if svs[LV_I_T] >= vp[LP_I_T]:
            return _trip(svs, trips, evs, k, T_CURRENT, i_prev, imax, -1, force, angle)
    else:
        svs[LV_I_T] = 0.0
    return T_NONE
