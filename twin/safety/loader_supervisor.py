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

The injected faults and operator inputs are :mod:`twin.safety.loader_events`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.safety.event_kinds import LOADER_SENSOR_NAMES
from twin.safety.layouts import LOADER_LIMITS, LOADER_TRIP_CAUSES
from twin.safety.slots import (
    EVC_NLOG,
    LOG_TRIP,
    LP_ANGLE,
    LP_ANGLE_T,
    LP_DIS,
    LP_DIS_T,
    LP_F_RANGE,
    LP_I_T,
    LP_IMAX,
    LP_KTN,
    LP_MARGIN,
    LP_ON,
    LP_RATE,
    LP_RATE_A,
    LP_WD_T,
    LP_X_RANGE,
    LSEN_ENC,
    LSEN_F,
    LSEN_X,
    LTL_ANGLE,
    LTL_CAUSE,
    LTL_FORCE,
    LTL_KIND,
    LTL_LIMIT,
    LTL_SENSOR,
    LTL_TICK,
    LTL_VALUE,
    LTRIP_ARMED,
    LTRIP_CURRENT_LIMIT,
    LTRIP_ESTOP,
    LTRIP_SENSOR_DISAGREEMENT,
    LTRIP_SENSOR_NAN,
    LTRIP_SENSOR_RANGE,
    LTRIP_STICK_ANGLE,
    LTRIP_STICK_RATE,
    LTRIP_WATCHDOG,
    LV_CAUSE,
    LV_DIS_T,
    LV_ENC_PREV,
    LV_ESTOP,
    LV_I_SIGN,
    LV_I_T,
    LV_LAST_CTRL,
    LV_PRIMED,
    LV_RATE,
)

__all__ = [
    "LOADER_CAUSES",
    "LOADER_SENSORS",
    "MAX_LOG",
    "LoaderSafetyParams",
    "loader_supervise",
    "loader_trip_log",
    "pack_loader_safety",
]

#: Trip causes, in the order of their codes (LTRIP_*).
LOADER_CAUSES = LOADER_TRIP_CAUSES.names
#: Sensor names, in the order of their codes (LSEN_*).
LOADER_SENSORS = LOADER_SENSOR_NAMES
#: Entries of the trip log (rows of LTL_* slots).
MAX_LOG = 64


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


def pack_loader_safety(p: LoaderSafetyParams, gear_ratio: float, current_limit_a: float,
                       ktn_n_m_a: float, dt_s: float) -> np.ndarray:  # fmt: skip
    """Row (N_LP,) of the loader supervisor's limits."""
    ctx = SimpleNamespace(p=p, gear_ratio=gear_ratio, current_limit_a=current_limit_a,
                          ktn=ktn_n_m_a, dt=dt_s)  # fmt: skip
    return LOADER_LIMITS.pack(ctx)


# ---- compiled parts --------------------------------------------------------------------------
@njit
def loader_trip_log(trips, evs, tick, kind, cause, value, limit, sensor, force, angle):
    """Append a trip-log row (LTL_*); counts entries beyond the log's length."""
    n = evs[EVC_NLOG]
    if n < trips.shape[0]:
        r = trips[n]
        r[LTL_TICK], r[LTL_CAUSE], r[LTL_VALUE], r[LTL_LIMIT] = tick, cause, value, limit
        r[LTL_KIND], r[LTL_SENSOR], r[LTL_FORCE], r[LTL_ANGLE] = kind, sensor, force, angle
    evs[EVC_NLOG] = n + 1


@njit
def _trip(svs, trips, evs, k, cause, value, limit, sensor, force, angle):
    svs[LV_CAUSE] = cause
    loader_trip_log(trips, evs, k, LOG_TRIP, cause, value, limit, sensor, force, angle)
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
    if vp[LP_ON] < 0.5 or svs[LV_CAUSE] != LTRIP_ARMED:
        return int(svs[LV_CAUSE])
    if svs[LV_ESTOP] > 0.5:
        return _trip(svs, trips, evs, k, LTRIP_ESTOP, 1.0, 0.0, -1, force, angle)
    if not math.isfinite(f_m):
        return _trip(svs, trips, evs, k, LTRIP_SENSOR_NAN, f_m, 0.0, LSEN_F, force, angle)
    if not math.isfinite(th_m):
        return _trip(svs, trips, evs, k, LTRIP_SENSOR_NAN, th_m, 0.0, LSEN_X, force, angle)
    mg = 1.0 + vp[LP_MARGIN]
    if abs(f_m) > vp[LP_F_RANGE] * mg:
        return _trip(
            svs, trips, evs, k, LTRIP_SENSOR_RANGE, f_m, vp[LP_F_RANGE], LSEN_F, force, angle
        )
    if abs(th_m) > vp[LP_X_RANGE] * mg:
        return _trip(
            svs, trips, evs, k, LTRIP_SENSOR_RANGE, th_m, vp[LP_X_RANGE], LSEN_X, force, angle
        )
    late = (k - svs[LV_LAST_CTRL]) * dt
    if late > vp[LP_WD_T] + 0.5 * dt:
        return _trip(svs, trips, evs, k, LTRIP_WATCHDOG, late, vp[LP_WD_T], -1, force, angle)
    dis = abs(th_m - th_enc)
    if dis > vp[LP_DIS]:
        svs[LV_DIS_T] += dt
        if svs[LV_DIS_T] >= vp[LP_DIS_T]:
            return _trip(
                svs, trips, evs, k, LTRIP_SENSOR_DISAGREEMENT, dis, vp[LP_DIS], LSEN_X, force, angle
            )
    else:
        svs[LV_DIS_T] = 0.0
    # the loader driving the stick outward beyond the angle limit (either angle measurement)
    th = th_m if abs(th_m) > abs(th_enc) else th_enc
    t_out = vp[LP_KTN] * i_prev * (1.0 if th > 0.0 else -1.0)
    if abs(th) > vp[LP_ANGLE] and t_out > vp[LP_ANGLE_T]:
        sensor = LSEN_ENC if th == th_enc else LSEN_X
        return _trip(svs, trips, evs, k, LTRIP_STICK_ANGLE, th, vp[LP_ANGLE], sensor, force, angle)
    w = svs[LV_RATE]
    if abs(w) > vp[LP_RATE]:
        return _trip(svs, trips, evs, k, LTRIP_STICK_RATE, w, vp[LP_RATE], LSEN_ENC, force, angle)
    imax = vp[LP_IMAX]
    sign = 1.0 if i_prev > 0.0 else -1.0
    if abs(i_prev) >= imax * (1.0 - 1e-3):
        if sign != svs[LV_I_SIGN]:
            svs[LV_I_T] = 0.0
        svs[LV_I_SIGN] = sign
        svs[LV_I_T] += dt
        if svs[LV_I_T] >= vp[LP_I_T]:
            return _trip(svs, trips, evs, k, LTRIP_CURRENT_LIMIT, i_prev, imax, -1, force, angle)
    else:
        svs[LV_I_T] = 0.0
    return LTRIP_ARMED
