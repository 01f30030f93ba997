"""Metrics computed from a run's recorded channels (written into ``summary.json``)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "locked_step_metrics",
    "mission_metrics",
    "open_loop_metrics",
    "step_metrics",
    "stick_metrics",
    "tracking_metrics",
]


def _crossing(t: np.ndarray, y: np.ndarray, level: float, rising: bool) -> float:
    """First time y crosses ``level`` (linear interpolation), nan if never."""
    s = (y - level) if rising else (level - y)
    idx = np.flatnonzero(s >= 0.0)
    if idx.size == 0:
        return float("nan")
    i = idx[0]
    if i == 0:
        return float(t[0])
    f = -s[i - 1] / (s[i] - s[i - 1])
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def step_metrics(
    t: np.ndarray, y: np.ndarray, t0: float, t1: float, target: float, settle_fraction: float = 0.2
) -> dict[str, float]:
    """Response metrics of a step applied at ``t0`` and held to ``t1``.

    Returns rise time (10 to 90 %), t63 (time to 63.2 %), overshoot [% of step], and the
    steady-state error target - mean(y) over the last ``settle_fraction`` of the window; and
    t63 and overshoot of the response relative to its own settled value (the mean over the
    same last part), ``t63_settled_s`` and ``overshoot_settled_pct``: the response time of a
    loop whose static error (a P loop's, a valve's null bias) moves where it settles.
    """
    sel = (t >= t0) & (t < t1)
    tt, yy = t[sel], y[sel]
    y0 = float(yy[0])
    step = target - y0
    rising = step > 0
    if step == 0.0:
        return {"step_n": 0.0}
    t10 = _crossing(tt, yy, y0 + 0.1 * step, rising)
    t90 = _crossing(tt, yy, y0 + 0.9 * step, rising)
    t63 = _crossing(tt, yy, y0 + 0.632 * step, rising)
    peak = yy.max() if rising else yy.min()
    overshoot = (
        max(0.0, (peak - target) / step * 100.0)
        if rising
        else max(0.0, (target - peak) / -step * 100.0)
    )
    tail = tt >= t1 - settle_fraction * (t1 - t0)
    settled = float(yy[tail].mean())
    ss = float(target - settled)
    own = settled - y0
    t63_own = _crossing(tt, yy, y0 + 0.632 * own, own > 0) if own != 0.0 else float("nan")
    peak_own = yy.max() if own > 0 else yy.min()
    over_own = max(0.0, (peak_own - settled) / own * 100.0) if own != 0.0 else float("nan")
    return {
        "t_start_s": float(t0),
        "from_n": y0,
        "target_n": float(target),
        "step_n": float(step),
        "rise_time_s": t90 - t10,
        "t63_s": t63 - t0,
        "overshoot_pct": float(overshoot),
        "steady_state_error_n": ss,
        "t63_settled_s": t63_own - t0,
        "overshoot_settled_pct": float(over_own),
    }


def locked_step_metrics(sc: Any, res: Any, st: str) -> dict[str, Any]:
    """Per force step of station ``st``: rise time, t63, overshoot, steady-state error (and
    the P-loop's predicted steady-state error); the RMS force error and peak valve command."""
    from twin.hydraulics.steady import locked_steady_state_error

    cfg = sc.station_config(st) if len(sc.stations) > 1 else sc.stations[0]
    t = res.time
    y = res[f"{st}.force_meas"]
    times = [*list(cfg.reference.times_s), sc.run.duration_s]
    levels = list(cfg.reference.force_n)
    steps = []
    for i in range(1, len(levels)):
        if levels[i] == levels[i - 1] or times[i] >= t[-1]:
            continue
        times[i + 1] = min(times[i + 1], float(t[-1]) + (t[1] - t[0]))
        m = step_metrics(t, y, times[i], times[i + 1], levels[i])
        m["predicted_steady_state_error_n"] = locked_steady_state_error(
            cfg.hydraulics, cfg.controller.proportional_gain_1_n, levels[i]
        )
        steps.append(m)
    err = res[f"{st}.force_ref"] - y
    return {
        "steps": steps,
        "rms_force_error_n": float(np.sqrt(np.mean(err**2))),
        "peak_valve_command": float(np.max(np.abs(res[f"{st}.valve_cmd"]))),
    }


def open_loop_metrics(res: Any, st: str) -> dict[str, Any]:
    """Rod travel and chamber A pressure range of an open-loop run."""
    return {
        "rod_travel_m": float(np.ptp(res[f"{st}.x_rod"])),
        "peak_p_a_pa": float(np.max(res[f"{st}.p_a"])),
        "min_p_a_pa": float(np.min(res[f"{st}.p_a"])),
    }


DUT_STALL_N = 40.0e3  # [AL] 3.2: both DUTs' stall load slightly over 40 kN


def tracking_metrics(res: Any, st: str, step: bool) -> dict[str, Any]:
    """Force tracking and DUT position tracking of a moving-DUT run.

    Force error = reference - load-cell force, over the run after the first DUT command change
    (``step``) or the whole run (a sine); DUT metrics from its position command and position,
    with the DUT's step response when ``step``.
    """
    t = res.time
    cmd = res[f"{st}.dut_cmd"]
    x = res[f"{st}.dut_x"]
    changes = np.flatnonzero(np.abs(np.diff(cmd)) > 0)
    t0 = float(t[changes[0] + 1]) if (step and changes.size) else float(t[0])
    sel = t >= t0
    err = res[f"{st}.force_ref"][sel] - res[f"{st}.force_meas"][sel]
    out: dict[str, Any] = {
        "force_error_rms_n": float(np.sqrt(np.mean(err**2))),
        "force_error_peak_n": float(np.max(np.abs(err))),
        "force_ref_peak_n": float(np.max(np.abs(res[f"{st}.force_ref"]))),
        "peak_dut_load_pct_stall": float(np.max(np.abs(res[f"{st}.dut_load"])) / DUT_STALL_N * 100),
        "dut_position_error_rms_m": float(np.sqrt(np.mean((cmd[sel] - x[sel]) ** 2))),
        "dut_peak_speed_m_s": float(np.max(np.abs(res[f"{st}.dut_v"]))),
        "valve_cmd_peak": float(np.max(np.abs(res[f"{st}.valve_cmd"]))),
    }
    if step and changes.size:
        target = float(cmd[-1])
        m = step_metrics(t, x, t0, float(t[-1]) + (t[1] - t[0]), target)
        out["dut_t63_s"] = m["t63_s"]
        out["dut_rise_time_s"] = m["rise_time_s"]
        out["dut_final_error_m"] = m["steady_state_error_n"]
        out["dut_overshoot_pct"] = m["overshoot_pct"]
    return out


def mission_metrics(sc: Any, res: Any) -> dict[str, Any]:
    """Per station: force tracking, peak load against stall, position tracking; and the flight."""
    t = res.time
    fly = res["flight.flight_time"] >= 0.0
    stations = {}
    for cfg in sc.stations:
        prefix, part, surf = cfg.name, cfg.part, cfg.surface
        e = (res[f"{prefix}.force_ref"] - res[f"{prefix}.force_meas"])[fly]
        pe = (res[f"{prefix}.dut_cmd"] - res[f"{prefix}.dut_x"])[fly]
        stations[prefix] = {
            "actuator": "EMA" if part == "ema_station" else "SHA",
            "surface": surf,
            "force_ref_peak_n": float(np.max(np.abs(res[f"{prefix}.force_ref"][fly]))),
            "force_error_rms_n": float(np.sqrt(np.mean(e**2))),
            "force_error_peak_n": float(np.max(np.abs(e))),
            "peak_dut_load_pct_stall": float(
                np.max(np.abs(res[f"{prefix}.dut_load"][fly])) / DUT_STALL_N * 100
            ),
            "position_error_rms_m": float(np.sqrt(np.mean(pe**2))),
            "position_error_peak_m": float(np.max(np.abs(pe))),
        }
    start = np.flatnonzero(fly)[0]
    return {
        "stations": stations,
        "flight": {
            "trim_mach": float(res["flight.mach"][start]),
            "trim_altitude_m": float(res["flight.altitude"][start]),
            "roll_angle_range_deg": [
                float(np.degrees(res["flight.phi"][fly].min())),
                float(np.degrees(res["flight.phi"][fly].max())),
            ],
            "pitch_angle_range_deg": [
                float(np.degrees(res["flight.theta"][fly].min())),
                float(np.degrees(res["flight.theta"][fly].max())),
            ],
            "qbar_max_pa": float(np.max(res["flight.qbar"][fly])),
            "flight_time_s": float(t[-1] - t[start]),
        },
    }


def stick_metrics(sc: Any, res: Any) -> dict[str, Any]:
    """Control loader: plant-against-model tracking, current, friction estimate, and the
    late motion (limit cycle or decay)."""
    t = res.time
    e = res["stick.theta"] - res["stick.theta_model"]
    i = res["stick.current"]
    late = t > t[-1] - 1.0
    th = res["stick.theta"]
    moving = np.abs(res["stick.theta_rate"]) > 0.05
    fe = res["stick.friction_estimate"]
    return {
        "tracking_error_rms_rad": float(np.sqrt(np.mean(e**2))),
        "tracking_error_peak_rad": float(np.max(np.abs(e))),
        "current_rms_a": float(np.sqrt(np.mean(i**2))),
        "current_peak_a": float(np.max(np.abs(i))),
        "stick_peak_rad": float(np.max(np.abs(th))),
        "late_oscillation_amplitude_rad": float(0.5 * np.ptp(th[late])),
        "friction_estimate_mean_abs_moving_n_m": float(np.mean(np.abs(fe[moving])))
        if np.any(moving)
        else 0.0,
        "true_coulomb_n_m": sc.stations[0].friction.coulomb_n_m,
    }
