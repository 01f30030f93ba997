"""The fault catalogue: one injected fault per case on a loaded, locked station, with and
without the rig supervisor, and the table of what the supervisor did.

Every case starts from the scenario ``ema-safety`` (EMA side, DUT locked: 10 kN held, the fault
at 0.07 s, a 25 kN demand at 0.1 s that exposes latent faults, run to 0.2 s) with the case's
own overrides. ``fault_table()`` runs them all; ``tests/physics/test_safety.py`` asserts each
row; ``scripts/fault_table.py`` prints the table of the closing note.

The control loader has its own catalogue, ``LOADER_FAULT_CASES`` on ``stick-safety`` (a 10 N
push 0.2-0.7 s, the fault at 0.5 s; its supervisor in :mod:`twin.safety.loader_supervisor`),
asserted by ``tests/physics/test_loader_safety.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "FAULT_CASES",
    "LOADER_FAULT_CASES",
    "FaultCase",
    "fault_table",
    "format_fault_table",
    "format_loader_fault_table",
    "loader_fault_table",
    "run_fault_case",
    "run_loader_fault_case",
]

BASE_SCENARIO = "ema-safety"
FAULT_TIME_S = 0.07


@dataclass(frozen=True)
class FaultCase:
    """One injected fault: the event, extra overrides, the expected trip cause (None: the
    supervisor is not expected to trip) and the longest acceptable trip delay [s]."""

    name: str
    event: dict[str, Any]
    cause: str | None
    max_delay_s: float
    overrides: dict[str, Any] = field(default_factory=dict)
    why: str = ""


_NOISY = {
    # rig-like sensor noise ([AL] 6.2 order of magnitude), so the stuck test is live
    "sensors.load_cell.noise_std_n": 10.0,
    "sensors.pressure_a.noise_std_pa": 1.0e4,
    "sensors.pressure_b.noise_std_pa": 1.0e4,
}

FAULT_CASES = (
    FaultCase("load-cell drop-out", {"kind": "load_cell_dropout"}, "sensor_disagreement",
              0.006, why="reads 0 N; the pressures still see 10 kN"),
    FaultCase("load-cell bias +8 kN", {"kind": "load_cell_bias", "bias_n": 8.0e3},
              "sensor_disagreement", 0.006),
    FaultCase("load-cell stuck (noisy sensor)", {"kind": "load_cell_stuck"}, "sensor_stuck",
              0.021, overrides=_NOISY, why="a live noisy channel stops changing"),
    FaultCase("load-cell stuck (ideal sensor)", {"kind": "load_cell_stuck"},
              "force_limit", 0.040,
              why="latent until the 25 kN demand at 0.1 s drives the force away"),
    FaultCase("pressure sensor A failed", {"kind": "pressure_sensor_failure",
                                           "sensor": "pressure_a"}, "sensor_range", 0.0002),
    FaultCase("load-cell channel NaN", {"kind": "sensor_nan", "sensor": "load_cell"},
              "sensor_nan", 0.0002),
    FaultCase("servo-valve spool stuck", {"kind": "spool_stuck"}, "valve_monitor", 0.040,
              why="latent until the demand at 0.1 s"),
    FaultCase("servo-valve hard-over", {"kind": "spool_hardover", "direction": 1.0},
              "force_limit", 0.005),
    FaultCase("servo-valve hard-over, SHA side (1:2 lever)",
              {"kind": "spool_hardover", "direction": 1.0}, "force_limit", 0.005,
              overrides={"station": "sha_station"}),
    FaultCase("hose burst, chamber A (4 mm)", {"kind": "hose_burst", "chamber": "a",
                                               "orifice_diameter_m": 0.004}, "leak_flow",
              0.008, why="16 L/min lost, chamber A falls to 5 bar; the oil balance sees it"),
    FaultCase("hose burst, chamber A, leak monitor off", {"kind": "hose_burst", "chamber": "a",
                                                          "orifice_diameter_m": 0.004},
              "force_error", 0.055, overrides={"safety.leak_flow_trip_m3_s": 1.0},
              why="without the oil balance: the load collapses but the error sits at the 10 kN "
                  "reference, just under its 10 kN trip, until the 25 kN demand"),
    FaultCase("external leak, chamber A (0.3 mm)", {"kind": "external_leak", "chamber": "a",
                                                    "orifice_diameter_m": 0.0003}, None, 0.0,
              why="0.6 L/min: below the oil balance's 5 L/min; the loop compensates"),
    FaultCase("supply loss (ideal source, 20 ms decay)", {"kind": "supply_loss",
                                                          "decay_time_s": 0.02},
              "supply_pressure_low", 0.013),
    FaultCase("supply loss (pump + accumulator, pump stops)", {"kind": "supply_loss"},
              None, 0.0, overrides={"hydraulics.supply.model": "pump_accumulator"},
              why="the 1 L accumulator holds the supply for tens of seconds against the "
                  "locked rod's leakage; the pressure switch trips when it falls"),
    FaultCase("controller overrun (2 ms of missed ticks)", {"kind": "controller_overrun",
                                                            "duration_s": 0.002},
              "watchdog", 0.0006),
    FaultCase("E-stop", {"kind": "estop"}, "estop", 0.0001),
)  # fmt: skip


def _run_case(
    base: str,
    fault_time_s: float,
    enabled_key: str,
    case: FaultCase,
    supervisor: bool,
    out_dir: Path | None,
) -> tuple[dict[str, Any], Path, dict[str, Any] | None, dict[str, Any]]:
    """Run ``case`` on scenario ``base`` with its fault at ``fault_time_s`` and the supervisor
    switched by ``enabled_key``; returns the summary, the run directory, the first trip (or
    None) and the row fields both catalogues share."""
    from twin.api import run as run_scenario
    from twin.api import temporary_run_dir

    ev = {"time_s": fault_time_s, **case.event}
    over = {**case.overrides, "events": [ev], enabled_key: supervisor}
    out = Path(out_dir) if out_dir is not None else temporary_run_dir("twin-fault-")
    s = run_scenario(base, over, out).summary
    trips = [e for e in s["trips"] if e["event"] == "trip"]
    first = trips[0] if trips else None
    row = {
        "case": case.name,
        "supervisor": supervisor,
        "status": s["status"],
        "cause": first["cause"] + (f" ({first['sensor']})" if first["sensor"] else "")
        if first
        else "",
        "trip_delay_s": first["time_s"] - fault_time_s if first else float("nan"),
        "message": s["message"],
        "out_dir": str(out),
    }
    return s, out, first, row


def _table(cases: tuple, run, root: Path | None, prefix: str, without: bool) -> list[dict]:
    """Every case with the supervisor (and, with ``without``, also without it)."""
    rows = []
    for n, case in enumerate(cases):
        for sup in (True, False) if without else (True,):
            d = None if root is None else Path(root) / f"{prefix}{n:02d}-{'on' if sup else 'off'}"
            rows.append(run(case, sup, d))
    return rows


def run_fault_case(
    case: FaultCase, supervisor: bool = True, out_dir: Path | None = None
) -> dict[str, Any]:
    """Run one case; returns its row: trip cause, delay after the fault, peak DUT force after
    the fault, the DUT limit, status."""
    from twin.io.results import load_results

    s, out, first, row = _run_case(BASE_SCENARIO, FAULT_TIME_S, "safety.enabled", case,
                                   supervisor, out_dir)  # fmt: skip
    res = load_results(out, lazy=True)
    station = str(res.attrs["stations"]).split(",")[0]
    dut = np.asarray(res[f"{station}.dut_load"])[res.time >= FAULT_TIME_S]
    return {
        **row,
        "dut_force_at_trip_n": abs(first["dut_force_n"]) if first else float("nan"),
        "peak_dut_force_n": float(np.max(np.abs(dut))),
        "dut_force_limit_n": s["safety"]["dut_force_limit_n"],
    }


def fault_table(root: Path | None = None, without: bool = True) -> list[dict[str, Any]]:
    """Every air-load case with the supervisor (and, with ``without``, also without it)."""
    return _table(FAULT_CASES, run_fault_case, root, "", without)


def format_fault_table(rows: list[dict[str, Any]]) -> str:
    """Markdown: one row per fault, the supervisor's trip and the peak DUT force with and
    without it."""
    on = [r for r in rows if r["supervisor"]]
    off = {r["case"]: r for r in rows if not r["supervisor"]}
    lines = [
        "| injected fault (at 0.07 s) | trip cause | trip after fault | peak DUT force | "
        "below DUT limit | without supervisor |",
        "|---|---|---|---|---|---|",
    ]
    for r in on:
        delay = "no trip" if not r["cause"] else f"{r['trip_delay_s'] * 1e3:.1f} ms"
        lim = r["dut_force_limit_n"]
        ok = "yes" if r["peak_dut_force_n"] < lim else "**NO**"
        o = off.get(r["case"])
        other = f"{o['peak_dut_force_n'] / 1e3:.1f} kN, {o['status']}" if o else ""
        lines.append(
            f"| {r['case']} | {r['cause'] or '-'} | {delay} | "
            f"{r['peak_dut_force_n'] / 1e3:.1f} kN | {ok} ({lim / 1e3:.0f} kN) | {other} |"
        )
    return "\n".join(lines)


# ---- the control loader ------------------------------------------------------------------------
LOADER_BASE_SCENARIO = "stick-safety"
LOADER_FAULT_TIME_S = 0.5

LOADER_FAULT_CASES = (
    FaultCase("motor runaway outward (+12 A)", {"kind": "motor_runaway", "direction": 1.0},
              "stick_angle", 0.07, why="the stick accelerates outward; the rate stays below "
              "8 rad/s (passive damper), the angle limit trips at 0.30 rad"),
    FaultCase("motor runaway inward (-12 A)", {"kind": "motor_runaway", "direction": -1.0},
              "current_limit", 0.101, why="against the pilot's push the stick settles at "
              "-0.295 rad, short of the angle limit; the current sits at its limit"),
    FaultCase("LVDT failure (rail)", {"kind": "lvdt_failure"}, "sensor_range", 0.0001),
    FaultCase("LVDT stuck", {"kind": "lvdt_stuck"}, "sensor_disagreement", 0.15,
              why="against the motor encoder, once the stick has moved 15 mrad"),
    FaultCase("LVDT channel NaN", {"kind": "sensor_nan", "sensor": "lvdt"}, "sensor_nan",
              0.0001),
    FaultCase("grip force sensor failure (rail)", {"kind": "grip_force_failure"},
              "sensor_range", 0.0001),
    FaultCase("grip force channel NaN", {"kind": "sensor_nan", "sensor": "grip_force"},
              "sensor_nan", 0.0001),
    FaultCase("grip force bias +40 N", {"kind": "grip_force_bias", "bias_n": 40.0}, None, 0.0,
              why="one force sensor, no independent check: the stick moves by itself to "
              "0.24 rad, inside the angle limit"),
    FaultCase("grip force drop-out", {"kind": "grip_force_dropout"}, None, 0.0,
              why="one force sensor: the loader holds the stick at the model's rest against "
              "the pilot (a stiff stick, within every limit)"),
    FaultCase("controller overrun (2 ms of missed ticks)",
              {"kind": "controller_overrun", "duration_s": 0.002}, "watchdog", 0.0006),
    FaultCase("E-stop", {"kind": "estop"}, "estop", 0.0001),
)  # fmt: skip


def _peak(x: np.ndarray) -> float:
    """Largest magnitude, NaN for no samples (a run that ended at the fault)."""
    return float(np.max(np.abs(x))) if x.size else float("nan")


def run_loader_fault_case(
    case: FaultCase, supervisor: bool = True, out_dir: Path | None = None
) -> dict[str, Any]:
    """Run one loader case; returns its row: trip cause, delay after the fault, peak stick
    angle after the fault against the stops, peak motor torque from the trip on, status."""
    from twin.experiments.stick import STICK_STOP_RAD
    from twin.io.results import load_results

    _, out, first, row = _run_case(LOADER_BASE_SCENARIO, LOADER_FAULT_TIME_S,
                                   "loader_safety.enabled", case, supervisor, out_dir)  # fmt: skip
    res = load_results(out)
    t = res.time
    th = np.asarray(res["stick.theta"])
    torque = np.asarray(res["stick.servo_torque"])
    return {
        **row,
        "stick_angle_at_trip_rad": first["stick_angle_rad"] if first else float("nan"),
        "peak_stick_angle_rad": _peak(th[t >= LOADER_FAULT_TIME_S]),
        "stick_stop_rad": STICK_STOP_RAD,
        "peak_motor_torque_after_trip_n_m": _peak(torque[t >= first["time_s"]])
        if first
        else float("nan"),
    }


def loader_fault_table(root: Path | None = None, without: bool = True) -> list[dict[str, Any]]:
    """Every loader case with the supervisor (and, with ``without``, also without it)."""
    return _table(LOADER_FAULT_CASES, run_loader_fault_case, root, "stick-", without)


def format_loader_fault_table(rows: list[dict[str, Any]]) -> str:
    """Markdown: one row per loader fault, the trip, the stick's peak against its stops and the
    motor torque from the trip on, and the peak angle without the supervisor."""
    on = [r for r in rows if r["supervisor"]]
    off = {r["case"]: r for r in rows if not r["supervisor"]}
    lines = [
        f"| injected fault (at {LOADER_FAULT_TIME_S} s) | trip cause | trip after fault | "
        "stick angle peak vs stop | motor torque after trip | without supervisor |",
        "|---|---|---|---|---|---|",
    ]
    for r in on:
        delay = "no trip" if not r["cause"] else f"{r['trip_delay_s'] * 1e3:.1f} ms"
        torque = "-" if not r["cause"] else f"{r['peak_motor_torque_after_trip_n_m']:.3g} N m"
        o = off.get(r["case"])
        other = f"{o['peak_stick_angle_rad']:.3f} rad, {o['status']}" if o else ""
        lines.append(
            f"| {r['case']} | {r['cause'] or '-'} | {delay} | "
            f"{r['peak_stick_angle_rad']:.3f} / {r['stick_stop_rad']:.2f} rad | {torque} | "
            f"{other} |"
        )
    return "\n".join(lines)
