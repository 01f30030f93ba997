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

Fault injection (``[[events]]`` in a scenario, applied at the first physics step at or after
``time_s``): load-cell drop-out (output 0 N), bias and stuck value; pressure-sensor failure
(the transducer's open-loop reading, below range); a NaN channel; servo-valve spool stuck and
hard-over; hose burst / external leak (a sharp-edged orifice of the given diameter from a
chamber to atmosphere); supply loss (pump stopped; an ideal source decays to return with a time
constant); controller overrun (no control ticks for a duration; commands held). ``estop`` and
``reset`` are operator inputs in the same list.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from twin.core.errors import ScenarioError
from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.hydraulics.circuit import (
    D_QS,
    D_QT,
    D_UDEL,
    H_AA,
    H_AB,
    H_AIR,
    H_BETA,
    H_NPOLY,
    H_PATM,
    H_SLIM,
    H_STROKE,
    H_VA0,
    H_VB0,
    H_VCA,
    H_VCB,
    H_XMODEL,
    S_BYPASS,
    S_LEAK_A,
    S_LEAK_B,
    S_PS,
    S_SPOOL_FAULT,
    S_SPOOL_HO,
    S_SUPPLY_LOST,
    S_SUPPLY_TAU,
    S_X,
    SPOOL_HARDOVER,
    SPOOL_STUCK,
)
from twin.hydraulics.cylinder import chamber_volumes
from twin.hydraulics.oil import effective_bulk_modulus
from twin.sensors.models import N_SEN, SEN_LC, SEN_PA, SEN_PB, SEN_X, SP_RES, SP_STD

__all__ = [
    "CAUSES",
    "EVENT_KINDS",
    "EventParams",
    "SafetyParams",
    "apply_sensor_fault",
    "pack_events",
    "pack_safety",
    "supervise",
]

# ---- trip causes (log and channel codes) -----------------------------------------------------
CAUSES = (
    "armed", "estop", "sensor_nan", "sensor_range", "sensor_stuck", "sensor_disagreement",
    "force_limit", "force_error", "dut_position", "supply_pressure_low", "watchdog",
    "valve_monitor", "leak_flow",
)  # fmt: skip
(
    T_NONE, T_ESTOP, T_NAN, T_RANGE, T_STUCK, T_DISAGREE, T_FORCE, T_ERROR, T_POSITION,
    T_SUPPLY, T_WATCHDOG, T_VALVE, T_LEAK,
) = range(len(CAUSES))  # fmt: skip
SENSOR_NAMES = ("load_cell", "pressure_a", "pressure_b", "dut_position")

# ---- packed supervisor parameters (ns, N_VP) ------------------------------------------------
(
    VP_ON, VP_DUT_TRIP, VP_ERR, VP_ERR_T, VP_XMIN, VP_XMAX, VP_LC_RANGE, VP_PMIN, VP_PMAX,
    VP_MARGIN, VP_STUCK_T, VP_DIS, VP_DIS_T, VP_SUP_MIN, VP_SUP_T, VP_WD_T, VP_PS_SET,
    VP_ERR_ON, VP_X_ON, VP_VM, VP_VM_T, VP_LEAK, VP_LEAK_TAU, VP_LEAK_T,
) = range(24)  # fmt: skip
VP_STUCK_ON = 24  # 4 flags, one per sensor
N_VP = VP_STUCK_ON + N_SEN

# ---- supervisor state (ns, N_VS) ------------------------------------------------------------
VS_CAUSE, VS_TRIP_T, VS_ERR_T, VS_DIS_T, VS_SUP_T, VS_LAST_CTRL, VS_ESTOP = 0, 1, 2, 3, 4, 5, 6
VS_VM_T = 7
VS_LEAK_Q, VS_LEAK_T, VS_LEAK_PA, VS_LEAK_PB, VS_LEAK_ON = 8, 9, 10, 11, 12
VS_STUCK_T = 13  # 4 timers
VS_LAST = VS_STUCK_T + N_SEN  # 4 last outputs
N_VS = VS_LAST + N_SEN

# ---- fault state (ns, N_FL): per-sensor mode and value, controller overrun ------------------
FM_OK, FM_DROPOUT, FM_BIAS, FM_STUCK, FM_FIXED, FM_NAN = 0, 1, 2, 3, 4, 5
FL_MODE = 0  # 4 modes
FL_VAL = FL_MODE + N_SEN  # 4 values
FL_OVERRUN_UNTIL = FL_VAL + N_SEN  # physics step index the controller resumes at
N_FL = FL_OVERRUN_UNTIL + 1

# ---- events: rows (tick, station or -1 = all, code, a, b) -----------------------------------
EVENT_KINDS = (
    "load_cell_dropout", "load_cell_bias", "load_cell_stuck", "pressure_sensor_failure",
    "sensor_nan", "spool_stuck", "spool_hardover", "hose_burst", "external_leak",
    "supply_loss", "controller_overrun", "estop", "reset",
)  # fmt: skip
(
    E_LC_DROPOUT, E_LC_BIAS, E_LC_STUCK, E_P_FAIL, E_NAN, E_SPOOL_STUCK, E_SPOOL_HO,
    E_BURST, E_LEAK, E_SUPPLY, E_OVERRUN, E_ESTOP, E_RESET,
) = range(1, len(EVENT_KINDS) + 1)  # fmt: skip
EV_TICK, EV_STATION, EV_CODE, EV_A, EV_B = 0, 1, 2, 3, 4
N_EV = 5

# ---- trip log rows: (tick, station, cause, DUT force, value, limit, kind, sensor or -1) -----
LOG_TRIP, LOG_RESET = 1.0, 2.0
N_LOG = 8
MAX_LOG = 64
# event-state slots (ints): next event, log entries written
ES_NEXT, ES_NLOG = 0, 1

_CD_ORIFICE = 0.61  # assumed: sharp-edged orifice discharge coefficient (burst, leak)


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


@dataclass(frozen=True)
class EventParams(ParamSet):
    """One injected fault or operator input (an entry of ``[[events]]``)."""

    kind: str = param("estop", "", "scenario", kind=str, choices=EVENT_KINDS)
    time_s: float = param(0.0, "s", "scenario: when the event happens", ge=0.0)
    station: str = param(
        "", "", "scenario: station name ('' = the only station; all stations for estop/reset)",
        kind=str,
    )  # fmt: skip
    sensor: str = param(
        "", "", "scenario: pressure_a|pressure_b (pressure_sensor_failure); load_cell, "
        "pressure_a or pressure_b (sensor_nan)", kind=str,
    )  # fmt: skip
    chamber: str = param("", "", "scenario: a|b (hose_burst, external_leak)", kind=str)
    bias_n: float = param(0.0, "N", "scenario: load_cell_bias offset", ge=-1e6, le=1e6)
    direction: float = param(
        0.0, "1", "scenario: spool_hardover side, +1 or -1 (of the spool limit)", ge=-1.0, le=1.0
    )
    orifice_diameter_m: float = param(
        0.0, "m", "scenario: hose_burst / external_leak equivalent orifice", ge=0.0, le=0.05
    )
    duration_s: float = param(
        0.0, "s", "scenario: controller_overrun length (missed control ticks)", ge=0.0, le=1e3
    )
    decay_time_s: float = param(
        0.0,
        "s",
        "scenario: supply_loss of an ideal source, time constant of the pressure decay "
        "(a pump supply decays by itself)",
        ge=0.0,
        le=1e3,
    )

    #: fields each kind needs (besides kind, time_s, station) and must be set
    NEEDS: ClassVar[dict[str, tuple[str, ...]]] = {
        "load_cell_bias": ("bias_n",),
        "pressure_sensor_failure": ("sensor",),
        "sensor_nan": ("sensor",),
        "spool_hardover": ("direction",),
        "hose_burst": ("chamber", "orifice_diameter_m"),
        "external_leak": ("chamber", "orifice_diameter_m"),
        "controller_overrun": ("duration_s",),
    }
    OPTIONAL: ClassVar[dict[str, tuple[str, ...]]] = {"supply_loss": ("decay_time_s",)}

    def _check(self) -> None:
        defaults = EventParams.__dataclass_fields__
        allowed = set(self.NEEDS.get(self.kind, ())) | set(self.OPTIONAL.get(self.kind, ()))
        for name in ("sensor", "chamber", "bias_n", "direction", "orifice_diameter_m",
                     "duration_s", "decay_time_s"):  # fmt: skip
            value = getattr(self, name)
            if name not in allowed and value != defaults[name].default:
                self._fail(name, f"does not apply to kind = {self.kind!r}")
        for name in self.NEEDS.get(self.kind, ()):
            if getattr(self, name) == defaults[name].default:
                self._fail(name, f"must be set for kind = {self.kind!r}")
        if self.kind == "pressure_sensor_failure" and self.sensor not in SENSOR_NAMES[1:3]:
            self._fail("sensor", "must be 'pressure_a' or 'pressure_b'")
        if self.kind == "sensor_nan" and self.sensor not in SENSOR_NAMES[:3]:
            # the DUT position also feeds the DUT's own loop in the twin: a NaN there is the
            # DUT's failure, not the rig's
            self._fail("sensor", f"must be one of {list(SENSOR_NAMES[:3])}")
        if self.chamber and self.chamber not in ("a", "b"):
            self._fail("chamber", "must be 'a' or 'b'")
        if self.kind == "spool_hardover" and abs(self.direction) != 1.0:
            self._fail("direction", "must be +1 or -1")
        if self.kind == "controller_overrun" and self.duration_s <= 0.0:
            self._fail("duration_s", "must be > 0")


def leak_coefficient(diameter_m: float, density_kg_m3: float) -> float:
    """Flow coefficient K [m^3/(s Pa^0.5)] of a sharp-edged orifice: q = K sqrt(dp)."""
    area = math.pi * diameter_m**2 / 4.0
    return _CD_ORIFICE * area * math.sqrt(2.0 / density_kg_m3)


def pack_safety(p: SafetyParams, sensors_packed: np.ndarray, supply_pressure_pa: float,
                force_mode: bool, has_dut: bool) -> np.ndarray:  # fmt: skip
    """Row (N_VP,) of one station's supervisor limits."""
    v = np.zeros(N_VP)
    v[VP_ON] = 1.0 if p.enabled else 0.0
    v[VP_DUT_TRIP] = p.dut_force_trip_n
    v[VP_ERR] = p.force_error_trip_n
    v[VP_ERR_T] = p.force_error_time_s
    v[VP_XMIN], v[VP_XMAX] = p.dut_position_min_m, p.dut_position_max_m
    v[VP_LC_RANGE] = p.load_cell_range_n
    v[VP_PMIN], v[VP_PMAX] = p.pressure_range_min_pa, p.pressure_range_max_pa
    v[VP_MARGIN] = p.sensor_range_margin
    v[VP_STUCK_T] = p.sensor_stuck_time_s
    v[VP_DIS], v[VP_DIS_T] = p.sensor_disagreement_trip_n, p.sensor_disagreement_time_s
    v[VP_SUP_MIN] = p.supply_pressure_min_fraction * supply_pressure_pa
    v[VP_SUP_T] = p.supply_low_time_s
    v[VP_WD_T] = p.watchdog_timeout_s
    v[VP_VM], v[VP_VM_T] = p.valve_monitor_trip, p.valve_monitor_time_s
    v[VP_LEAK], v[VP_LEAK_TAU], v[VP_LEAK_T] = (
        p.leak_flow_trip_m3_s, p.leak_filter_time_s, p.leak_time_s,
    )  # fmt: skip
    v[VP_PS_SET] = supply_pressure_pa
    v[VP_ERR_ON] = 1.0 if force_mode else 0.0
    v[VP_X_ON] = 1.0 if has_dut else 0.0
    for i in range(N_SEN):
        std, res = sensors_packed[i, SP_STD], sensors_packed[i, SP_RES]
        v[VP_STUCK_ON + i] = 1.0 if (std > 0.0 and std > res) else 0.0
    return v


def pack_events(events: tuple, station_names: tuple[str, ...], dt_s: float,
                density_kg_m3: tuple[float, ...], pressure_range: tuple[float, float],
                spool_limit: tuple[float, ...]) -> np.ndarray:  # fmt: skip
    """Rows (n, N_EV) of the event schedule, sorted by time (stable: file order at equal times).

    Station names resolve to indices; '' means the only station (faults) or all (estop,
    reset). The pressure-failure reading is the transducer's open 4-20 mA loop: -25 % of span.
    """
    rows = []
    for n, ev in enumerate(events):
        path = f"events[{n}]"
        if ev.station:
            if ev.station not in station_names:
                raise ScenarioError(
                    f"{path}.station = {ev.station!r}: not a station of this scenario; known: "
                    f"{', '.join(station_names)}"
                )
            st = station_names.index(ev.station)
        elif ev.kind in ("estop", "reset"):
            st = -1
        elif len(station_names) == 1:
            st = 0
        else:
            raise ScenarioError(
                f"{path}.station: must name one of {', '.join(station_names)} for kind = "
                f"{ev.kind!r} (several stations)"
            )
        code = EVENT_KINDS.index(ev.kind) + 1
        a = b = 0.0
        if code == E_LC_BIAS:
            a = ev.bias_n
        elif code == E_P_FAIL:
            a = SENSOR_NAMES.index(ev.sensor)
            lo, hi = pressure_range
            b = lo - 0.25 * (hi - lo)
        elif code == E_NAN:
            a = SENSOR_NAMES.index(ev.sensor)
        elif code == E_SPOOL_HO:
            a = ev.direction * spool_limit[max(st, 0)]
        elif code in (E_BURST, E_LEAK):
            a = 0.0 if ev.chamber == "a" else 1.0
            b = leak_coefficient(ev.orifice_diameter_m, density_kg_m3[max(st, 0)])
        elif code == E_SUPPLY:
            a = ev.decay_time_s
        elif code == E_OVERRUN:
            a = round(ev.duration_s / dt_s)
        tick = math.ceil(ev.time_s / dt_s - 1e-9)
        rows.append((tick, st, code, a, b, n))
    rows.sort(key=lambda r: (r[0], r[5]))
    out = np.zeros((len(rows), N_EV))
    for j, r in enumerate(rows):
        out[j] = r[:N_EV]
    return out


# ---- compiled parts --------------------------------------------------------------------------
@njit
def apply_sensor_fault(flt, i, sensor, value) -> float:
    """The output of sensor ``sensor`` of station ``i`` after its injected fault."""
    mode = int(flt[i, FL_MODE + sensor])
    if mode == FM_OK:
        return value
    if mode == FM_DROPOUT:
        return 0.0
    if mode == FM_BIAS:
        return value + flt[i, FL_VAL + sensor]
    if mode == FM_NAN:
        return math.nan
    return flt[i, FL_VAL + sensor]  # stuck (value at onset) or fixed reading


@njit
def apply_event(pk, e, ns):
    """Apply event row ``e``: set fault flags, the E-stop input or reset the latch."""
    code = int(e[EV_CODE])
    st = int(e[EV_STATION])
    i0, i1 = (0, ns) if st < 0 else (st, st + 1)
    for i in range(i0, i1):
        flt = pk.flt
        if code == E_LC_DROPOUT:
            flt[i, FL_MODE + SEN_LC] = FM_DROPOUT
        elif code == E_LC_BIAS:
            flt[i, FL_MODE + SEN_LC] = FM_BIAS
            flt[i, FL_VAL + SEN_LC] = e[EV_A]
        elif code == E_LC_STUCK:
            flt[i, FL_MODE + SEN_LC] = FM_STUCK
            flt[i, FL_VAL + SEN_LC] = pk.meas[i, 0]
        elif code == E_P_FAIL:
            s = int(e[EV_A])
            flt[i, FL_MODE + s] = FM_FIXED
            flt[i, FL_VAL + s] = e[EV_B]
        elif code == E_NAN:
            flt[i, FL_MODE + int(e[EV_A])] = FM_NAN
        elif code == E_SPOOL_STUCK:
            pk.hs[i, S_SPOOL_FAULT] = SPOOL_STUCK
        elif code == E_SPOOL_HO:
            pk.hs[i, S_SPOOL_FAULT] = SPOOL_HARDOVER
            pk.hs[i, S_SPOOL_HO] = e[EV_A]
        elif code == E_BURST or code == E_LEAK:
            pk.hs[i, S_LEAK_B if e[EV_A] > 0.5 else S_LEAK_A] += e[EV_B]
        elif code == E_SUPPLY:
            pk.hs[i, S_SUPPLY_LOST] = 1.0
            pk.hs[i, S_SUPPLY_TAU] = e[EV_A]
        elif code == E_ESTOP:
            pk.svs[i, VS_ESTOP] = 1.0
        elif code == E_RESET:
            pk.svs[i, VS_ESTOP] = 0.0
            if pk.svs[i, VS_CAUSE] != T_NONE:
                pk.svs[i, VS_CAUSE] = T_NONE
                pk.svs[i, VS_ERR_T] = 0.0
                pk.svs[i, VS_DIS_T] = 0.0
                pk.svs[i, VS_SUP_T] = 0.0
                pk.svs[i, VS_VM_T] = 0.0
                pk.svs[i, VS_LEAK_T] = 0.0
                pk.svs[i, VS_LEAK_ON] = 0.0  # restart the oil balance from the new pressures
                pk.svs[i, VS_LEAK_Q] = 0.0
                for s in range(N_SEN):
                    pk.svs[i, VS_STUCK_T + s] = 0.0
                pk.hs[i, S_BYPASS] = 1.0
                _log(pk.trips, pk.evs, i, e[EV_TICK], LOG_RESET, T_NONE, 0.0, 0.0, 0.0, -1)


@njit
def overrun_start(pk, e, k, ns):
    """A controller overrun from step ``k``: no control ticks for ``e[EV_A]`` steps."""
    st = int(e[EV_STATION])
    i0, i1 = (0, ns) if st < 0 else (st, st + 1)
    for i in range(i0, i1):
        pk.flt[i, FL_OVERRUN_UNTIL] = k + e[EV_A]


@njit
def _log(trips, evs, i, tick, kind, cause, dut_force, value, limit, sensor):
    n = evs[ES_NLOG]
    if n < trips.shape[0]:
        row = trips[n]
        row[0] = tick
        row[1] = i
        row[2] = cause
        row[3] = dut_force
        row[4] = value
        row[5] = limit
        row[6] = kind
        row[7] = sensor
    evs[ES_NLOG] = n + 1


@njit
def _trip(svs, hs, trips, evs, i, k, cause, dut_force, value, limit, sensor):
    svs[VS_CAUSE] = cause
    svs[VS_TRIP_T] = k
    hs[S_BYPASS] = 0.0
    _log(trips, evs, i, k, LOG_TRIP, cause, dut_force, value, limit, sensor)


@njit
def _leak_rate(svp, svs, hp, diag, pa_m, pb_m, x_rod, v_rod, dtc) -> float:
    """Low-passed oil-balance leak flow [m^3/s] of the load circuit (see the module table)."""
    va, vb = chamber_volumes(x_rod, hp[H_AA], hp[H_AB], hp[H_STROKE], hp[H_VA0], hp[H_VB0])
    if hp[H_XMODEL] > 0.5:  # the pressure sensors sit on the containers; count their oil too
        va += hp[H_VCA]
        vb += hp[H_VCB]
    if svs[VS_LEAK_ON] < 0.5:  # first tick: no previous pressures yet
        svs[VS_LEAK_ON] = 1.0
        svs[VS_LEAK_PA] = pa_m
        svs[VS_LEAK_PB] = pb_m
        return 0.0
    ba = effective_bulk_modulus(pa_m, hp[H_BETA], hp[H_AIR], hp[H_NPOLY], hp[H_PATM])
    bb = effective_bulk_modulus(pb_m, hp[H_BETA], hp[H_AIR], hp[H_NPOLY], hp[H_PATM])
    taken = (va / ba * (pa_m - svs[VS_LEAK_PA]) + vb / bb * (pb_m - svs[VS_LEAK_PB])) / dtc
    svs[VS_LEAK_PA] = pa_m
    svs[VS_LEAK_PB] = pb_m
    raw = diag[D_QS] - diag[D_QT] - taken - (hp[H_AA] - hp[H_AB]) * v_rod
    alpha = 1.0 - math.exp(-dtc / svp[VP_LEAK_TAU])
    svs[VS_LEAK_Q] += alpha * (raw - svs[VS_LEAK_Q])
    return svs[VS_LEAK_Q]


@njit
def supervise(svp, svs, hs, hp, diag, trips, evs, i, k, dt, dtc, ratio, dut_force_true,
              f_lc_m, pa_m, pb_m, x_m, f_p, err, x_rod, v_rod):  # fmt: skip
    """One supervisor tick of station ``i`` at physics step ``k`` (a control tick): its limits
    ``svp``, state ``svs``, the load circuit's parameters ``hp``, state ``hs`` and last step's
    bookkeeping ``diag``, the trip log. Returns the trip cause (0 = armed)."""
    if svp[VP_ON] < 0.5 or svs[VS_CAUSE] != T_NONE:
        return int(svs[VS_CAUSE])
    if svs[VS_ESTOP] > 0.5:
        _trip(svs, hs, trips, evs, i, k, T_ESTOP, dut_force_true, 1.0, 0.0, -1)
        return T_ESTOP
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
            _trip(svs, hs, trips, evs, i, k, T_NAN, dut_force_true, y, 0.0, s)
            return T_NAN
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
            _trip(svs, hs, trips, evs, i, k, T_RANGE, dut_force_true, y, lim, s)
            return T_RANGE
        if svp[VP_STUCK_ON + s] > 0.5:
            if y == svs[VS_LAST + s]:
                svs[VS_STUCK_T + s] += dtc
                if svs[VS_STUCK_T + s] >= svp[VP_STUCK_T]:
                    _trip(svs, hs, trips, evs, i, k, T_STUCK, dut_force_true, y, svp[VP_STUCK_T], s)
                    return T_STUCK
            else:
                svs[VS_STUCK_T + s] = 0.0
        svs[VS_LAST + s] = y
    # analytic redundancy: load cell against the pressure force
    dis = abs(f_lc_m - f_p)
    if dis > svp[VP_DIS]:
        svs[VS_DIS_T] += dtc
        if svs[VS_DIS_T] >= svp[VP_DIS_T]:
            _trip(svs, hs, trips, evs, i, k, T_DISAGREE, dut_force_true, dis, svp[VP_DIS], -1)
            return T_DISAGREE
    else:
        svs[VS_DIS_T] = 0.0
    # force on the DUT, from either force measurement
    f_dut = max(abs(f_lc_m), abs(f_p)) / ratio
    if f_dut > svp[VP_DUT_TRIP]:
        _trip(svs, hs, trips, evs, i, k, T_FORCE, dut_force_true, f_dut, svp[VP_DUT_TRIP], -1)
        return T_FORCE
    if svp[VP_ERR_ON] > 0.5:
        if abs(err) > svp[VP_ERR]:
            svs[VS_ERR_T] += dtc
            if svs[VS_ERR_T] >= svp[VP_ERR_T]:
                _trip(svs, hs, trips, evs, i, k, T_ERROR, dut_force_true, abs(err), svp[VP_ERR], -1)
                return T_ERROR
        else:
            svs[VS_ERR_T] = 0.0
    if svp[VP_X_ON] > 0.5 and (x_m < svp[VP_XMIN] or x_m > svp[VP_XMAX]):
        _trip(svs, hs, trips, evs, i, k, T_POSITION, dut_force_true, x_m,
              svp[VP_XMIN] if x_m < svp[VP_XMIN] else svp[VP_XMAX], SEN_X)  # fmt: skip
        return T_POSITION
    ps = hs[S_PS]
    if ps < svp[VP_SUP_MIN]:
        svs[VS_SUP_T] += dtc
        if svs[VS_SUP_T] >= svp[VP_SUP_T]:
            _trip(svs, hs, trips, evs, i, k, T_SUPPLY, dut_force_true, ps, svp[VP_SUP_MIN], -1)
            return T_SUPPLY
    else:
        svs[VS_SUP_T] = 0.0
    # oil balance (before the other checks can return: its filter runs every tick)
    leak = _leak_rate(svp, svs, hp, diag, pa_m, pb_m, x_rod, v_rod, dtc)
    if leak > svp[VP_LEAK]:
        svs[VS_LEAK_T] += dtc
        if svs[VS_LEAK_T] >= svp[VP_LEAK_T]:
            _trip(svs, hs, trips, evs, i, k, T_LEAK, dut_force_true, leak, svp[VP_LEAK], -1)
            return T_LEAK
    else:
        svs[VS_LEAK_T] = 0.0
    # valve monitor: spool against the command it was given (after delay and hysteresis)
    slim = hp[H_SLIM]
    u_in = min(max(diag[D_UDEL], -slim), slim)
    dev = abs(hs[S_X] - u_in)
    if dev > svp[VP_VM]:
        svs[VS_VM_T] += dtc
        if svs[VS_VM_T] >= svp[VP_VM_T]:
            _trip(svs, hs, trips, evs, i, k, T_VALVE, dut_force_true, dev, svp[VP_VM], -1)
            return T_VALVE
    else:
        svs[VS_VM_T] = 0.0
    if (k - svs[VS_LAST_CTRL]) * dt > svp[VP_WD_T] + 0.5 * dt:
        _trip(svs, hs, trips, evs, i, k, T_WATCHDOG, dut_force_true, (k - svs[VS_LAST_CTRL]) * dt,
              svp[VP_WD_T], -1)  # fmt: skip
        return T_WATCHDOG
    return T_NONE
