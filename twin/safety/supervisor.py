r"""Rig supervisor and fault injection: the safety functions of an air-load station.

Equation page
-------------
On the rig the by-pass valve protects the actuator under test whenever anything fails ([AL]
3.3, SPEC 2.1): de-energised, it blocks the servo valve's ports and connects both load
chambers to return, so the load cylinder can only throttle the DUT's motion. The supervisor
decides when. It runs in the compiled tick loop at every control tick (10 kHz), independently
of the force controller (a separate real-time task with its own watchdog, as on a rig's safety
PLC/FPGA), and trips on the first of:

============================  ===============================================================
cause                         condition (all limits are ``[safety]`` parameters)
============================  ===============================================================
``estop``                     the E-stop input (an ``estop`` event)
``comm_loss``                 the external inputs stopped: no input packet for
                              ``realtime.input_timeout_s`` (raised by the packet I/O of
                              :mod:`twin.cosim`, or a ``comm_loss`` event)
``sensor_nan``                a sensor output is NaN or infinite (digital channel failure)
``sensor_range``              a sensor output outside its range by more than
                              ``sensor_range_margin`` of the span (broken wire, 4-20 mA loop
                              open: the reading falls below 4 mA)
``sensor_stuck``              a *noisy* sensor's output identical for ``sensor_stuck_time_s``
                              (noise std above its resolution; an ideal sensor can sit on a
                              floating-point fixed point, so the test is off for it)
``sensor_disagreement``       load-cell force and pressure force
                              :math:`p_A A_A - p_B A_B` differ by more than
                              ``sensor_disagreement_trip_n`` for ``sensor_disagreement_time_s``
                              (analytic redundancy: catches drop-out, bias and stuck values)
``force_limit``               the DUT force from the load cell, or from the pressures, through
                              the lever (:math:`F/R`) above ``dut_force_trip_n``
``force_error``               force error :math:`|F_{ref} - F_{fb}|` above
                              ``force_error_trip_n`` for ``force_error_time_s``
``dut_position``              DUT position sensor outside ``[dut_position_min_m,
                              dut_position_max_m]``
``supply_pressure_low``       supply pressure below ``supply_pressure_min_fraction`` of its set
                              value for ``supply_low_time_s`` (pressure switch)
``watchdog``                  no force-controller tick for ``watchdog_timeout_s`` (overrun)
``valve_monitor``             load servo-valve spool (its LVDT) away from its command (clipped
                              to the spool limit) by ``valve_monitor_trip`` for
                              ``valve_monitor_time_s`` (spool stuck, hard-over)
``leak_flow``                 oil balance: flow meters on the valve's P and T lines, less the
                              oil the chambers (and containers) take up by compression,
                              :math:`q_P - q_T - \sum (V/\beta)\,\dot p_{meas} - (A_A - A_B) v`,
                              low-passed over ``leak_filter_time_s``, above
                              ``leak_flow_trip_m3_s`` for ``leak_time_s`` (hose burst; internal
                              leakage and the cross-port relief cancel out). The meters and the
                              rod's position and speed are taken as ideal; the pressures are
                              the rig's sensors.
============================  ===============================================================

A trip **latches**: the by-pass is commanded de-energised (it opens over its switching time,
:mod:`twin.hydraulics.bypass`) and the load servo valve's drive is switched off (zero command)
until an explicit ``reset`` event re-arms the station; a condition that persists trips again at
the next tick. Every trip and reset is logged (time, station, cause, the true force on the DUT,
the value that tripped and its limit) and reaches ``summary.json``.

The injected faults and operator inputs that exercise it are :mod:`twin.safety.events`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.hydraulics.cylinder import chamber_volumes
from twin.hydraulics.oil import effective_bulk_modulus
from twin.hydraulics.slots import (
    HD_QS,
    HD_QT,
    HD_UDEL,
    HP_AA,
    HP_AB,
    HP_AIR,
    HP_BETA,
    HP_NPOLY,
    HP_PATM,
    HP_SLIM,
    HP_STROKE,
    HP_VA0,
    HP_VB0,
    HP_VCA,
    HP_VCB,
    HP_XMODEL,
    HS_BYPASS,
    HS_PS,
    HS_X,
)
from twin.safety.layouts import SAFETY_LIMITS, TRIP_CAUSES
from twin.safety.slots import (
    EVC_NLOG,
    LOG_TRIP,
    TL_CAUSE,
    TL_DUT_FORCE,
    TL_KIND,
    TL_LIMIT,
    TL_SENSOR,
    TL_STATION,
    TL_TICK,
    TL_VALUE,
    TRIP_ARMED,
    TRIP_COMM_LOSS,
    TRIP_DUT_POSITION,
    TRIP_ESTOP,
    TRIP_FORCE_ERROR,
    TRIP_FORCE_LIMIT,
    TRIP_LEAK_FLOW,
    TRIP_SENSOR_DISAGREEMENT,
    TRIP_SENSOR_NAN,
    TRIP_SENSOR_RANGE,
    TRIP_SENSOR_STUCK,
    TRIP_SUPPLY_PRESSURE_LOW,
    TRIP_VALVE_MONITOR,
    TRIP_WATCHDOG,
    VP_DIS,
    VP_DIS_T,
    VP_DUT_TRIP,
    VP_ERR,
    VP_ERR_ON,
    VP_ERR_T,
    VP_LC_RANGE,
    VP_LEAK,
    VP_LEAK_T,
    VP_LEAK_TAU,
    VP_MARGIN,
    VP_ON,
    VP_PMAX,
    VP_PMIN,
    VP_STUCK_ON,
    VP_STUCK_T,
    VP_SUP_MIN,
    VP_SUP_T,
    VP_VM,
    VP_VM_T,
    VP_WD_T,
    VP_X_ON,
    VP_XMAX,
    VP_XMIN,
    VS_CAUSE,
    VS_COMM,
    VS_COMM_LIMIT,
    VS_COMM_SILENCE,
    VS_DIS_T,
    VS_ERR_T,
    VS_ESTOP,
    VS_LAST,
    VS_LAST_CTRL,
    VS_LEAK_ON,
    VS_LEAK_PA,
    VS_LEAK_PB,
    VS_LEAK_Q,
    VS_LEAK_T,
    VS_STUCK_T,
    VS_SUP_T,
    VS_TRIP_T,
    VS_VM_T,
)
from twin.sensors.slots import N_SEN, SEN_LC, SEN_PA, SEN_PB, SEN_X

__all__ = [
    "CAUSES",
    "MAX_LOG",
    "SafetyParams",
    "pack_safety",
    "supervise",
    "trip_log",
]

#: Trip causes, in the order of their codes (TRIP_*; the ``safety_cause`` channel).
CAUSES = TRIP_CAUSES.names
#: Entries of the trip log (rows of TL_* slots).
MAX_LOG = 64


@dataclass(frozen=True)
class SafetyParams(ParamSet):
    """Rig supervisor limits (one set, applied to every station of a scenario)."""

    enabled: bool = param(
        True, "", "[AL] 3.3: the by-pass protection is armed in every test", kind=bool
    )
    dut_force_limit_n: float = param(
        40.0e3,
        "N",
        "[AL] 3.2: the DUTs are rated for > 40 kN; the force the rig must never put on a DUT "
        "(reported against, not a trip level)",
        gt=0.0,
    )
    dut_force_trip_n: float = param(
        30.0e3, "N", "assumed: 75 % of dut_force_limit_n, on the DUT side of the lever", gt=0.0
    )
    force_error_trip_n: float = param(
        10.0e3,
        "N",
        "assumed: force error (load-cylinder side) above which the loop has lost control; "
        "[AL] 5.2's uncompensated EMA-side DUT steps exceed it and widen it in their scenarios",
        gt=0.0,
    )
    force_error_time_s: float = param(
        0.02, "s", "assumed: debounce of the force-error trip", ge=0.0, le=10.0
    )
    dut_position_min_m: float = param(
        -0.045, "m", "assumed: DUT stroke +-0.05 m (MJCF) less 5 mm", ge=-1.0, le=1.0
    )
    dut_position_max_m: float = param(
        0.045, "m", "assumed: DUT stroke +-0.05 m (MJCF) less 5 mm", ge=-1.0, le=1.0
    )
    load_cell_range_n: float = param(
        100.0e3, "N", "assumed: +-100 kN load-cell amplifier (sensors.load_cell)", gt=0.0
    )
    pressure_range_min_pa: float = param(
        0.0, "Pa", "assumed: 0-400 bar absolute transducers, 4-20 mA", ge=0.0
    )
    pressure_range_max_pa: float = param(
        400.0e5, "Pa", "assumed: 0-400 bar absolute transducers, 4-20 mA", gt=0.0
    )
    sensor_range_margin: float = param(
        0.05,
        "1",
        "assumed: a reading beyond its range by 5 % of the span is a sensor fault (an open "
        "4-20 mA loop reads -25 %)",
        gt=0.0,
        le=1.0,
    )
    sensor_stuck_time_s: float = param(
        0.02, "s", "assumed: 200 identical samples of a noisy sensor at 10 kHz", gt=0.0, le=10.0
    )
    sensor_disagreement_trip_n: float = param(
        5.0e3,
        "N",
        "assumed: load cell vs pressure force; covers seal friction and rod inertia with margin",
        gt=0.0,
    )
    sensor_disagreement_time_s: float = param(
        0.005, "s", "assumed: debounce of the disagreement trip", ge=0.0, le=10.0
    )
    supply_pressure_min_fraction: float = param(
        0.7,
        "1",
        "assumed: supply pressure switch at 70 % of the set supply pressure",
        gt=0.0,
        lt=1.0,
    )
    supply_low_time_s: float = param(
        0.005, "s", "assumed: pressure-switch debounce", ge=0.0, le=10.0
    )
    valve_monitor_trip: float = param(
        0.1,
        "1",
        "[AL] 3.3: the Moog valve has electronic feedback (a spool position signal); assumed: "
        "the monitor trips when the spool departs from its command by 10 % of rated opening",
        gt=0.0,
        le=2.0,
    )
    valve_monitor_time_s: float = param(
        0.005, "s", "assumed: several spool time constants of debounce", ge=0.0, le=10.0
    )
    leak_flow_trip_m3_s: float = param(
        5.0 / 60000.0,
        "m^3/s",
        "assumed: oil-balance leak detection with flow meters on the servo valve's P and T "
        "lines: P - T flow less the oil the chambers' pressures took up, above 5 L/min",
        gt=0.0,
    )
    leak_filter_time_s: float = param(
        0.01, "s", "assumed: low-pass of the leak-flow estimate (meter and derivative noise)",
        gt=0.0, le=10.0,
    )  # fmt: skip
    leak_time_s: float = param(0.005, "s", "assumed: debounce of the leak trip", ge=0.0, le=10.0)
    watchdog_timeout_s: float = param(
        5.0e-4,
        "s",
        "assumed: the controller's heartbeat may miss up to 5 ticks of 0.1 ms ([AL] 3.3)",
        gt=0.0,
        le=1.0,
    )

    def _check(self) -> None:
        if self.dut_position_min_m >= self.dut_position_max_m:
            self._fail("dut_position_min_m", "must be below dut_position_max_m")
        if self.pressure_range_min_pa >= self.pressure_range_max_pa:
            self._fail("pressure_range_min_pa", "must be below pressure_range_max_pa")


def pack_safety(p: SafetyParams, sensors_packed: np.ndarray, supply_pressure_pa: float,
                force_mode: bool, has_dut: bool) -> np.ndarray:  # fmt: skip
    """Row (N_VP,) of one station's supervisor limits."""
    ctx = SimpleNamespace(p=p, sensors=sensors_packed, supply_pressure_pa=supply_pressure_pa,
                          force_mode=force_mode, has_dut=has_dut)  # fmt: skip
    return SAFETY_LIMITS.pack(ctx)


# ---- compiled parts --------------------------------------------------------------------------
@njit
def trip_log(trips, evs, i, tick, kind, cause, dut_force, value, limit, sensor):
    """Append a trip-log row (TL_*) of station ``i``; counts entries beyond the log's length."""
    n = evs[EVC_NLOG]
    if n < trips.shape[0]:
        row = trips[n]
        row[TL_TICK] = tick
        row[TL_STATION] = i
        row[TL_CAUSE] = cause
        row[TL_DUT_FORCE] = dut_force
        row[TL_VALUE] = value
        row[TL_LIMIT] = limit
        row[TL_KIND] = kind
        row[TL_SENSOR] = sensor
    evs[EVC_NLOG] = n + 1


@njit
def _trip(svs, hs, trips, evs, i, k, cause, dut_force, value, limit, sensor):
    svs[VS_CAUSE] = cause
    svs[VS_TRIP_T] = k
    hs[HS_BYPASS] = 0.0
    trip_log(trips, evs, i, k, LOG_TRIP, cause, dut_force, value, limit, sensor)


@njit
def _leak_rate(svp, svs, hp, diag, pa_m, pb_m, x_rod, v_rod, dtc) -> float:
    """Low-passed oil-balance leak flow [m^3/s] of the load circuit (see the module table)."""
    va, vb = chamber_volumes(x_rod, hp[HP_AA], hp[HP_AB], hp[HP_STROKE], hp[HP_VA0], hp[HP_VB0])
    if hp[HP_XMODEL] > 0.5:  # the pressure sensors sit on the containers; count their oil too
        va += hp[HP_VCA]
        vb += hp[HP_VCB]
    if svs[VS_LEAK_ON] < 0.5:  # first tick: no previous pressures yet
        svs[VS_LEAK_ON] = 1.0
        svs[VS_LEAK_PA] = pa_m
        svs[VS_LEAK_PB] = pb_m
        return 0.0
    ba = effective_bulk_modulus(pa_m, hp[HP_BETA], hp[HP_AIR], hp[HP_NPOLY], hp[HP_PATM])
    bb = effective_bulk_modulus(pb_m, hp[HP_BETA], hp[HP_AIR], hp[HP_NPOLY], hp[HP_PATM])
    taken = (va / ba * (pa_m - svs[VS_LEAK_PA]) + vb / bb * (pb_m - svs[VS_LEAK_PB])) / dtc
    svs[VS_LEAK_PA] = pa_m
    svs[VS_LEAK_PB] = pb_m
    raw = diag[HD_QS] - diag[HD_QT] - taken - (hp[HP_AA] - hp[HP_AB]) * v_rod
    alpha = 1.0 - math.exp(-dtc / svp[VP_LEAK_TAU])
    svs[VS_LEAK_Q] += alpha * (raw - svs[VS_LEAK_Q])
    return svs[VS_LEAK_Q]


@njit
def supervise(svp, svs, hs, hp, diag, trips, evs, i, k, dt, dtc, ratio, dut_force_true,
              f_lc_m, pa_m, pb_m, x_m, f_p, err, x_rod, v_rod):  # fmt: skip
    """One supervisor tick of station ``i`` at physics step ``k`` (a control tick): its limits
    ``svp``, state ``svs``, the load circuit's parameters ``hp``, state ``hs`` and last step's
    bookkeeping ``diag``, the trip log. Returns the trip cause (0 = armed)."""
    if svp[VP_ON] < 0.5 or svs[VS_CAUSE] != TRIP_ARMED:
        return int(svs[VS_CAUSE])
    if svs[VS_ESTOP] > 0.5:
        _trip(svs, hs, trips, evs, i, k, TRIP_ESTOP, dut_force_true, 1.0, 0.0, -1)
        return TRIP_ESTOP
    if svs[VS_COMM] > 0.5:
        _trip(svs, hs, trips, evs, i, k, TRIP_COMM_LOSS, dut_force_true, svs[VS_COMM_SILENCE],
              svs[VS_COMM_LIMIT], -1)  # fmt: skip
        return TRIP_COMM_LOSS
    # sensor validity: finite, in range, not stuck
    outs = (f_lc_m, pa_m, pb_m, x_m)
    lc = svp[VP_LC_RANGE]
    span_p = svp[VP_PMAX] - svp[VP_PMIN]
    mg = svp[VP_MARGIN]
    for s in range(N_SEN):
        y = outs[s]
        if s == SEN_X and svp[VP_X_ON] < 0.5:
            continue
        if not math.isfinite(y):
            _trip(svs, hs, trips, evs, i, k, TRIP_SENSOR_NAN, dut_force_true, y, 0.0, s)
            return TRIP_SENSOR_NAN
        if s == SEN_LC:
            bad = abs(y) > lc * (1.0 + mg)
            lim = lc
        elif s == SEN_PA or s == SEN_PB:
            bad = y < svp[VP_PMIN] - mg * span_p or y > svp[VP_PMAX] + mg * span_p
            lim = svp[VP_PMIN] if y < svp[VP_PMIN] else svp[VP_PMAX]
        else:
            bad = False
            lim = 0.0
        if bad:
            _trip(svs, hs, trips, evs, i, k, TRIP_SENSOR_RANGE, dut_force_true, y, lim, s)
            return TRIP_SENSOR_RANGE
        if svp[VP_STUCK_ON + s] > 0.5:
            if y == svs[VS_LAST + s]:
                svs[VS_STUCK_T + s] += dtc
                if svs[VS_STUCK_T + s] >= svp[VP_STUCK_T]:
                    _trip(
                        svs,
                        hs,
                        trips,
                        evs,
                        i,
                        k,
                        TRIP_SENSOR_STUCK,
                        dut_force_true,
                        y,
                        svp[VP_STUCK_T],
                        s,
                    )
                    return TRIP_SENSOR_STUCK
            else:
                svs[VS_STUCK_T + s] = 0.0
        svs[VS_LAST + s] = y
    # analytic redundancy: load cell against the pressure force
    dis = abs(f_lc_m - f_p)
    if dis > svp[VP_DIS]:
        svs[VS_DIS_T] += dtc
        if svs[VS_DIS_T] >= svp[VP_DIS_T]:
            _trip(
                svs,
                hs,
                trips,
                evs,
                i,
                k,
                TRIP_SENSOR_DISAGREEMENT,
                dut_force_true,
                dis,
                svp[VP_DIS],
                -1,
            )
            return TRIP_SENSOR_DISAGREEMENT
    else:
        svs[VS_DIS_T] = 0.0
    # force on the DUT, from either force measurement
    f_dut = max(abs(f_lc_m), abs(f_p)) / ratio
    if f_dut > svp[VP_DUT_TRIP]:
        _trip(
            svs, hs, trips, evs, i, k, TRIP_FORCE_LIMIT, dut_force_true, f_dut, svp[VP_DUT_TRIP], -1
        )
        return TRIP_FORCE_LIMIT
    if svp[VP_ERR_ON] > 0.5:
        if abs(err) > svp[VP_ERR]:
            svs[VS_ERR_T] += dtc
            if svs[VS_ERR_T] >= svp[VP_ERR_T]:
                _trip(
                    svs,
                    hs,
                    trips,
                    evs,
                    i,
                    k,
                    TRIP_FORCE_ERROR,
                    dut_force_true,
                    abs(err),
                    svp[VP_ERR],
                    -1,
                )
                return TRIP_FORCE_ERROR
        else:
            svs[VS_ERR_T] = 0.0
    if svp[VP_X_ON] > 0.5 and (x_m < svp[VP_XMIN] or x_m > svp[VP_XMAX]):
        _trip(svs, hs, trips, evs, i, k, TRIP_DUT_POSITION, dut_force_true, x_m,
              svp[VP_XMIN] if x_m < svp[VP_XMIN] else svp[VP_XMAX], SEN_X)  # fmt: skip
        return TRIP_DUT_POSITION
    ps = hs[HS_PS]
    if ps < svp[VP_SUP_MIN]:
        svs[VS_SUP_T] += dtc
        if svs[VS_SUP_T] >= svp[VP_SUP_T]:
            _trip(
                svs,
                hs,
                trips,
                evs,
                i,
                k,
                TRIP_SUPPLY_PRESSURE_LOW,
                dut_force_true,
                ps,
                svp[VP_SUP_MIN],
                -1,
            )
            return TRIP_SUPPLY_PRESSURE_LOW
    else:
        svs[VS_SUP_T] = 0.0
    # oil balance (before the other checks can return: its filter runs every tick)
    leak = _leak_rate(svp, svs, hp, diag, pa_m, pb_m, x_rod, v_rod, dtc)
    if leak > svp[VP_LEAK]:
        svs[VS_LEAK_T] += dtc
        if svs[VS_LEAK_T] >= svp[VP_LEAK_T]:
            _trip(svs, hs, trips, evs, i, k, TRIP_LEAK_FLOW, dut_force_true, leak, svp[VP_LEAK], -1)
            return TRIP_LEAK_FLOW
    else:
        svs[VS_LEAK_T] = 0.0
    # valve monitor: spool against the command it was given (after delay and hysteresis)
    slim = hp[HP_SLIM]
    u_in = min(max(diag[HD_UDEL], -slim), slim)
    dev = abs(hs[HS_X] - u_in)
    if dev > svp[VP_VM]:
        svs[VS_VM_T] += dtc
        if svs[VS_VM_T] >= svp[VP_VM_T]:
            _trip(
                svs, hs, trips, evs, i, k, TRIP_VALVE_MONITOR, dut_force_true, dev, svp[VP_VM], -1
            )
            return TRIP_VALVE_MONITOR
    else:
        svs[VS_VM_T] = 0.0
    if (k - svs[VS_LAST_CTRL]) * dt > svp[VP_WD_T] + 0.5 * dt:
        late = (k - svs[VS_LAST_CTRL]) * dt
        _trip(svs, hs, trips, evs, i, k, TRIP_WATCHDOG, dut_force_true, late, svp[VP_WD_T], -1)
        return TRIP_WATCHDOG
    return TRIP_ARMED
