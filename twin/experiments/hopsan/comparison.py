"""Hopsan's own run of the *Position Servo* case against the twin's: loading Hopsan's logged
signals, restart states, peaks, limit cycles and the comparison metrics."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from twin.core.errors import ParameterError
from twin.core.resources import shipped_path
from twin.experiments.hopsan.case import PositionServoCase
from twin.experiments.hopsan.runner import START_KEYS

__all__ = ["HOPSAN_CSV", "compare_with_hopsan", "hopsan_state_at", "limit_cycle",
           "load_hopsan_run", "peak", "segment_restarts"]  # fmt: skip

#: Hopsan's own run (HopsanCLI 2.24.0), copied with its provenance.
HOPSAN_CSV: Path = shipped_path(
    "data", "peers", "hopsan-position-servo", "hopsan_2.24_key_signals.csv"
)


# Hopsan CSV column -> channel name
_HOPSAN_COLUMNS = {
    "Time": "time",
    "Step#out#Value": "reference",
    "Position_Sensor#out#Value": "position",
    "Mass#P2#Velocity": "velocity",
    "4_3_Servo_Valve#in#Value": "valve_input",
    "4_3_Servo_Valve#xv#Value": "spool",
    "Pressure_Relief_Valve#xv#Value": "relief_opening",
    "4_3_Servo_Valve#PA#Pressure": "p_a",
    "4_3_Servo_Valve#PB#Pressure": "p_b",
    "4_3_Servo_Valve#PP#Pressure": "p_s",
    "4_3_Servo_Valve#PA#Flow": "q_a",
    "4_3_Servo_Valve#PB#Flow": "q_b",
    "Cylinder_C#P3#Force": "force",
}


def hopsan_state_at(hopsan: dict[str, np.ndarray], t_s: float) -> dict[str, float]:
    """Hopsan's logged state at its last sample at or before ``t_s``, as a ``start`` for
    :func:`run_position_servo` (spool rate by a central difference of the logged spool)."""
    i = int(np.searchsorted(hopsan["time"], t_s, side="right")) - 1
    if not 0 < i < len(hopsan["time"]) - 1:
        raise ParameterError(f"t_s = {t_s!r} s: outside Hopsan's logged interior")
    th, xv = hopsan["time"], hopsan["spool"]
    out = {k: float(hopsan[k][i]) for k in START_KEYS if k != "spool_rate"}
    out["spool_rate"] = float((xv[i + 1] - xv[i - 1]) / (th[i + 1] - th[i - 1]))
    return out


def load_hopsan_run(path: str | Path | None = None) -> dict[str, np.ndarray]:
    """Hopsan's run as arrays named like :data:`CHANNELS` (plus ``relief_opening``, Hopsan's
    relief-valve equivalent flow coefficient [m^3/(s Pa^0.5)])."""
    path = Path(path) if path is not None else HOPSAN_CSV
    with path.open() as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {_HOPSAN_COLUMNS.get(col, col): data[:, i] for i, col in enumerate(header)}


def peak(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """Largest value of ``x`` on ``[t0, t1)`` and its time, refined by a parabola through the
    largest sample and its neighbours (Hopsan logs every ~1.5 ms)."""
    idx = np.flatnonzero((t >= t0) & (t < t1))
    i = int(idx[np.argmax(x[idx])])
    if 0 < i < len(x) - 1:
        ta, tb, tc = t[i - 1], t[i], t[i + 1]
        xa, xb, xc = x[i - 1], x[i], x[i + 1]
        c2 = ((xa - xb) / (ta - tb) - (xc - xb) / (tc - tb)) / (ta - tc)
        c1 = (xa - xb) / (ta - tb) - c2 * (ta + tb)
        if c2 < 0.0:
            tp = -c1 / (2.0 * c2)
            if ta <= tp <= tc:
                xp = xb + c1 * (tp - tb) + c2 * (tp * tp - tb * tb)
                return float(xp), float(tp)
    return float(x[i]), float(t[i])


def limit_cycle(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> tuple[float, float, float]:
    """Frequency [Hz] (from upward crossings of the mean), amplitude (half peak-to-peak) and
    mean of an oscillation ``x`` on ``[t0, t1)``."""
    m = (t >= t0) & (t < t1)
    tt, xx = t[m], x[m] - x[m].mean()
    i = np.flatnonzero((xx[:-1] < 0.0) & (xx[1:] >= 0.0))
    if len(i) < 2:
        raise ParameterError(f"no oscillation between {t0!r} s and {t1!r} s")
    tz = tt[i] - xx[i] * (tt[i + 1] - tt[i]) / (xx[i + 1] - xx[i])
    return (
        float((len(tz) - 1) / (tz[-1] - tz[0])),
        float(0.5 * (xx.max() - xx.min())),
        float(x[m].mean()),
    )


def compare_with_hopsan(
    twin: dict[str, np.ndarray],
    hopsan: dict[str, np.ndarray],
    case: PositionServoCase | None = None,
) -> dict:
    """Position metrics of a twin run against Hopsan's, on Hopsan's sample times.

    Returns a dict: ``rms_position_m`` (RMS of the difference over Hopsan's samples within the
    twin run's time span), ``rms_pct_of_step`` (of ``reference_step_m``), ``max_abs_position_m``,
    ``t_from_s``, ``t_to_s``, and for each peak the twin run covers (``peak1`` before the step
    time, ``peak2`` after) the twin's and Hopsan's value [m] and time [s] with the value error in
    % and the time error in s.
    """
    case = case or PositionServoCase()
    th, xh = hopsan["time"], hopsan["position"]
    tt, xt = twin["time"], twin["position"]
    keep = (th >= tt[0] - 1e-12) & (th <= tt[-1] + 1e-12)
    diff = np.interp(th[keep], tt, xt) - xh[keep]
    out: dict = {
        "rms_position_m": float(np.sqrt(np.mean(diff**2))),
        "max_abs_position_m": float(np.abs(diff).max()),
        "t_from_s": float(th[keep][0]),
        "t_to_s": float(th[keep][-1]),
    }
    out["rms_pct_of_step"] = 100.0 * out["rms_position_m"] / abs(case.reference_step_m)
    t_step = case.reference_step_time_s
    for name, (a, b) in (("peak1", (0.0, t_step)), ("peak2", (t_step, np.inf))):
        if tt[0] > a + 1e-12:
            continue
        vh, tph = peak(th, xh, a, b)
        vt, tpt = peak(tt, xt, a, b)
        out[name] = {
            "hopsan_m": vh,
            "hopsan_s": tph,
            "twin_m": vt,
            "twin_s": tpt,
            "value_error_pct": 100.0 * (vt - vh) / vh,
            "time_error_s": tpt - tph,
        }
    return out


def segment_restarts(
    hopsan: dict[str, np.ndarray],
    case: PositionServoCase | None = None,
    *,
    t_starts_s: np.ndarray | None = None,
    length_s: float = 0.05,
    timesteps_s: tuple[float, ...] = (1.0e-4, 2.5e-5),
    min_pressure_pa: float = 2.0e5,
) -> list[dict[str, float]]:
    """The twin restarted from Hopsan's logged state at each of ``t_starts_s`` (default every
    0.1 s from 0.05 s) and run for ``length_s`` at each of ``timesteps_s``, against Hopsan over
    the segment: separates the twin's discretisation (its difference shrinks with its step, at
    first order to a quarter at a quarter of the step) from what it cannot change (Hopsan's
    transmission-line delays and filters, and the part of the state Hopsan's log does not give).

    Restarts where a chamber is below ``min_pressure_pa`` are skipped (a cavitated chamber's void
    volume is not in Hopsan's log). Rows: ``t0_s`` (Hopsan's sample restarted from) and per
    step ``dt`` the RMS differences ``position_m_<dt>`` [m] and ``p_a_pa_<dt>`` [Pa] over
    Hopsan's samples in the segment.
    """
    import dataclasses

    from twin.experiments.hopsan.runner import run_position_servo

    case = case or PositionServoCase()
    th = hopsan["time"]
    starts = np.arange(0.05, 2.95, 0.1) if t_starts_s is None else np.asarray(t_starts_s)
    rows = []
    for t0 in starts:
        st = hopsan_state_at(hopsan, float(t0))
        if min(st["p_a"], st["p_b"]) < min_pressure_pa:
            continue
        row = {"t0_s": st["time"]}
        for dt in timesteps_s:
            c = dataclasses.replace(case, timestep_s=dt, duration_s=st["time"] + length_s)
            r = run_position_servo(c, start=st)
            k = (th >= r["time"][0]) & (th <= r["time"][-1])
            for key, unit in (("position", "m"), ("p_a", "pa")):
                d = np.interp(th[k], r["time"], r[key]) - hopsan[key][k]
                row[f"{key}_{unit}_{dt:g}"] = float(np.sqrt(np.mean(d**2)))
        rows.append(row)
    return rows
