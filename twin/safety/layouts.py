"""Declared rows of the supervisors and the fault injection (:mod:`twin.safety`).

Generated into :mod:`twin.safety.slots`. The supervisor limits of an air-load station are
packed from a context ``c`` with ``c.p`` (:class:`~twin.safety.supervisor.SafetyParams`),
``c.sensors`` (the packed sensor table), ``c.supply_pressure_pa``, ``c.force_mode`` and
``c.has_dut``; the loader's from ``c.p`` (:class:`~twin.safety.loader_supervisor.
LoaderSafetyParams`), ``c.gear_ratio``, ``c.current_limit_a``, ``c.ktn`` and ``c.dt``.
"""

from __future__ import annotations

import math

from twin.core.layout import Codes, Layout, slot
from twin.safety.event_kinds import EVENT_TABLE, LOADER_EVENT_TABLE
from twin.sensors.layouts import SENSOR_FIELDS, SENSORS

_STD, _RES = SENSOR_FIELDS.index("std"), SENSOR_FIELDS.index("res")
_NSEN = len(SENSORS.names)

# ---- shared by both supervisors -------------------------------------------------------------
FAULT_MODES = Codes("injected sensor fault mode", "FM",
                    ("ok", "dropout", "bias", "stuck", "fixed", "nan"))  # fmt: skip
LOG_KINDS = Codes("trip-log entry", "LOG", ("trip", "reset"), start=1)
EVENT_COUNTERS = Layout("event schedule and trip-log counters", "EVC", (
    slot("next", "1", "next event row to apply"),
    slot("nlog", "1", "trip-log entries written"),
), dtype="int64")  # fmt: skip

# ---- air-load station supervisor ------------------------------------------------------------
TRIP_CAUSES = Codes("air-load supervisor trip cause", "TRIP", (
    "armed", "estop", "sensor_nan", "sensor_range", "sensor_stuck", "sensor_disagreement",
    "force_limit", "force_error", "dut_position", "supply_pressure_low", "watchdog",
    "valve_monitor", "leak_flow", "comm_loss",
))  # fmt: skip

SAFETY_LIMITS = Layout("air-load supervisor limits", "VP", (
    slot("on", "1", "1: armed", lambda c: 1.0 if c.p.enabled else 0.0),
    slot("dut_trip", "N", "DUT-side force trip level", lambda c: c.p.dut_force_trip_n),
    slot("err", "N", "force-error trip level", lambda c: c.p.force_error_trip_n),
    slot("err_t", "s", "force-error debounce", lambda c: c.p.force_error_time_s),
    slot("xmin", "m", "DUT position lower limit", lambda c: c.p.dut_position_min_m),
    slot("xmax", "m", "DUT position upper limit", lambda c: c.p.dut_position_max_m),
    slot("lc_range", "N", "load-cell range", lambda c: c.p.load_cell_range_n),
    slot("pmin", "Pa", "pressure transducer range minimum", lambda c: c.p.pressure_range_min_pa),
    slot("pmax", "Pa", "pressure transducer range maximum", lambda c: c.p.pressure_range_max_pa),
    slot("margin", "1", "out-of-range margin (fraction of span)",
         lambda c: c.p.sensor_range_margin),
    slot("stuck_t", "s", "stuck-sensor time", lambda c: c.p.sensor_stuck_time_s),
    slot("dis", "N", "load cell vs pressure force disagreement level",
         lambda c: c.p.sensor_disagreement_trip_n),
    slot("dis_t", "s", "disagreement debounce", lambda c: c.p.sensor_disagreement_time_s),
    slot("sup_min", "Pa", "supply pressure switch level",
         lambda c: c.p.supply_pressure_min_fraction * c.supply_pressure_pa),
    slot("sup_t", "s", "supply pressure switch debounce", lambda c: c.p.supply_low_time_s),
    slot("wd_t", "s", "watchdog timeout", lambda c: c.p.watchdog_timeout_s),
    slot("ps_set", "Pa", "supply pressure set point", lambda c: c.supply_pressure_pa),
    slot("err_on", "1", "1: the force-error check applies (force mode)",
         lambda c: 1.0 if c.force_mode else 0.0),
    slot("x_on", "1", "1: the DUT position checks apply (a moving DUT)",
         lambda c: 1.0 if c.has_dut else 0.0),
    slot("vm", "1", "valve monitor trip level", lambda c: c.p.valve_monitor_trip),
    slot("vm_t", "s", "valve monitor debounce", lambda c: c.p.valve_monitor_time_s),
    slot("leak", "m^3/s", "oil-balance leak trip level", lambda c: c.p.leak_flow_trip_m3_s),
    slot("leak_tau", "s", "leak estimate low-pass time", lambda c: c.p.leak_filter_time_s),
    slot("leak_t", "s", "leak trip debounce", lambda c: c.p.leak_time_s),
    slot("stuck_on", "1", "1: stuck test armed, per sensor (noise above resolution)",
         lambda c: [1.0 if (c.sensors[i, _STD] > 0.0 and c.sensors[i, _STD] > c.sensors[i, _RES])
                    else 0.0 for i in range(_NSEN)], size=_NSEN),
))  # fmt: skip

SAFETY_STATE = Layout("air-load supervisor state", "VS", (
    slot("cause", "1", "latched trip cause (TRIP_*), 0 armed"),
    slot("trip_t", "1", "physics step of the trip"),
    slot("err_t", "s", "force-error timer"),
    slot("dis_t", "s", "disagreement timer"),
    slot("sup_t", "s", "supply pressure timer"),
    slot("last_ctrl", "1", "physics step of the last controller tick"),
    slot("estop", "1", "E-stop input"),
    slot("vm_t", "s", "valve monitor timer"),
    slot("leak_q", "m^3/s", "low-passed oil-balance leak estimate"),
    slot("leak_t", "s", "leak timer"),
    slot("leak_pa", "Pa", "last pressure A reading (oil balance)"),
    slot("leak_pb", "Pa", "last pressure B reading (oil balance)"),
    slot("leak_on", "1", "1: the oil balance has its first readings"),
    slot("stuck_t", "s", "stuck timers, per sensor", size=_NSEN),
    slot("last", "", "last outputs, per sensor", size=_NSEN),
    slot("comm", "1", "communication-loss input (1: the external inputs stopped)"),
    slot("comm_silence", "s", "how long no input had arrived when it was raised"),
    slot("comm_limit", "s", "the input timeout it was judged against"),
))  # fmt: skip

STATION_FAULTS = Layout("injected faults of a station", "FL", (
    slot("mode", "1", "fault mode per sensor (FM_*)", size=_NSEN),
    slot("val", "", "fault value per sensor (bias, stuck or fixed reading)", size=_NSEN),
    slot("overrun_until", "1", "physics step at which the controller resumes"),
))  # fmt: skip

EVENT_KINDS = Codes("air-load event kind", "EVK", tuple(k.name for k in EVENT_TABLE), start=1)
EVENT_ROW = Layout("air-load event schedule row", "EV", (
    slot("tick", "1", "physics step at which it applies"),
    slot("station", "1", "station index, -1 all"),
    slot("code", "1", "kind (EVK_*)"),
    slot("a", "", "first argument (event_kinds)"),
    slot("b", "", "second argument"),
))  # fmt: skip

TRIP_LOG_ROW = Layout("air-load trip-log row", "TL", (
    slot("tick", "1", "physics step"),
    slot("station", "1", "station index"),
    slot("cause", "1", "trip cause (TRIP_*)"),
    slot("dut_force", "N", "true force on the DUT"),
    slot("value", "", "value that tripped"),
    slot("limit", "", "its limit"),
    slot("kind", "1", "LOG_TRIP or LOG_RESET"),
    slot("sensor", "1", "sensor code (SEN_*) or -1"),
))  # fmt: skip

# ---- control-loader supervisor --------------------------------------------------------------
LOADER_TRIP_CAUSES = Codes("loader supervisor trip cause", "LTRIP", (
    "armed", "estop", "sensor_nan", "sensor_range", "watchdog", "sensor_disagreement",
    "stick_angle", "stick_rate", "current_limit",
))  # fmt: skip
#: grip force, LVDT, motor encoder (LOADER_SENSOR_NAMES)
LOADER_SENSORS = Codes("loader sensor", "LSEN", ("f", "x", "enc"))

LOADER_LIMITS = Layout("loader supervisor limits", "LP", (
    slot("on", "1", "1: armed", lambda c: 1.0 if c.p.enabled else 0.0),
    slot("f_range", "N", "grip force sensor range", lambda c: c.p.grip_force_range_n),
    slot("x_range", "rad", "LVDT range", lambda c: c.p.lvdt_range_rad),
    slot("margin", "1", "out-of-range margin", lambda c: c.p.sensor_range_margin),
    slot("wd_t", "s", "watchdog timeout", lambda c: c.p.watchdog_timeout_s),
    slot("dis", "rad", "LVDT vs encoder disagreement level",
         lambda c: c.p.lvdt_encoder_disagreement_rad),
    slot("dis_t", "s", "disagreement debounce", lambda c: c.p.lvdt_encoder_time_s),
    slot("angle", "rad", "stick angle limit", lambda c: c.p.stick_angle_limit_rad),
    slot("angle_t", "N m", "outward motor torque above which the angle trips",
         lambda c: c.p.stick_angle_torque_n_m),
    slot("rate", "rad/s", "stick rate limit", lambda c: c.p.stick_rate_limit_rad_s),
    slot("imax", "A", "amplifier current limit", lambda c: c.current_limit_a),
    slot("i_t", "s", "time at the current limit that trips", lambda c: c.p.current_limit_time_s),
    slot("enc_q", "rad", "encoder quantum at the motor",
         lambda c: 2.0 * math.pi / c.p.encoder_counts_per_rev),
    slot("gear", "1", "gear ratio", lambda c: c.gear_ratio),
    slot("rate_a", "1", "rate filter factor per tick",
         lambda c: 1.0 - math.exp(-2.0 * math.pi * c.p.rate_filter_hz * c.dt)),
    slot("ktn", "N m/A", "K_t N at the stick", lambda c: c.ktn),
))  # fmt: skip

LOADER_SAFETY_STATE = Layout("loader supervisor state", "LV", (
    slot("cause", "1", "latched trip cause (LTRIP_*)"),
    slot("estop", "1", "E-stop input"),
    slot("last_ctrl", "1", "physics step of the last controller tick"),
    slot("dis_t", "s", "disagreement timer"),
    slot("i_t", "s", "current-limit timer"),
    slot("enc_prev", "rad", "last encoder angle"),
    slot("rate", "rad/s", "filtered encoder rate"),
    slot("i_sign", "1", "sign of the current at its limit"),
    slot("primed", "1", "1: the rate filter has a previous sample"),
))  # fmt: skip

LOADER_FAULTS = Layout("injected faults of the loader", "LF", (
    slot("mode", "1", "fault mode of the grip force and LVDT (FM_*)", size=2),
    slot("val", "", "fault value of the grip force and LVDT", size=2),
    slot("runaway", "A", "runaway current (0 none)"),
    slot("overrun_until", "1", "physics step at which the controller resumes"),
))  # fmt: skip

LOADER_EVENT_KINDS = Codes("loader event kind", "LEVK",
                           tuple(k.name for k in LOADER_EVENT_TABLE), start=1)  # fmt: skip
LOADER_EVENT_ROW = Layout("loader event schedule row", "LEV", (
    slot("tick", "1", "physics step at which it applies"),
    slot("code", "1", "kind (LEVK_*)"),
    slot("a", "", "argument (event_kinds)"),
))  # fmt: skip

LOADER_TRIP_LOG_ROW = Layout("loader trip-log row", "LTL", (
    slot("tick", "1", "physics step"),
    slot("cause", "1", "trip cause (LTRIP_*)"),
    slot("value", "", "value that tripped"),
    slot("limit", "", "its limit"),
    slot("kind", "1", "LOG_TRIP or LOG_RESET"),
    slot("sensor", "1", "sensor code (LSEN_*) or -1"),
    slot("force", "N", "pilot's force"),
    slot("angle", "rad", "stick angle"),
))  # fmt: skip
