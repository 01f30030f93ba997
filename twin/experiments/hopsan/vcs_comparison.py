"""Hopsan's runs of the *valve + cylinder + mass + spring* case against the twin's: loading
Hopsan's signals, the ringing of the oil-spring / mass resonance and the comparison metrics."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from twin.core.errors import ParameterError
from twin.core.resources import shipped_path

__all__ = [
    "COMPARED",
    "VCS_CSV",
    "VCS_CSV_FINE",
    "compare_vcs",
    "load_vcs_run",
    "ringing",
    "steady_force",
]

_DIR = shipped_path("data", "peers", "hopsan-valve-cylinder-spring")
#: Hopsan's reference run at 1e-4 s and its 1e-5 s run (HopsanCLI 2.24), copied with provenance.
VCS_CSV: Path = _DIR / "hopsan_2.24_valve_cylinder_spring_ts1e-4.csv"
VCS_CSV_FINE: Path = _DIR / "hopsan_2.24_valve_cylinder_spring_ts1e-5.csv"

#: twin channel -> Hopsan CSV column (without its unit) of every compared signal
COMPARED = {
    "spool_position": "spool_position",
    "p_a": "p_A",
    "p_b": "p_B",
    "q_a": "q_A",
    "q_b": "q_B",
    "q_supply": "q_supply",
    "q_tank": "q_tank",
    "piston_position": "piston_position",
    "piston_velocity": "piston_velocity",
    "spring_force": "spring_force",
    "rod_force": "rod_force",
}


def load_vcs_run(path: str | Path | None = None) -> dict[str, np.ndarray]:
    """Hopsan's run as arrays named like the twin's channels (``time``, ``spool_command`` and the
    keys of :data:`COMPARED`)."""
    path = Path(path) if path is not None else VCS_CSV
    with path.open() as f:
        header = [c.split(" [")[0] for c in f.readline().strip().split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    by_col = {col: data[:, i] for i, col in enumerate(header)}
    out = {"time": by_col["time"], "spool_command": by_col["spool_command"]}
    out.update({tw: by_col[col] for tw, col in COMPARED.items()})
    return out


def _peaks(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """Local maxima of ``y`` on [t0, t1], refined by a parabola through each and its
    neighbours."""
    i = np.flatnonzero((t[1:-1] >= t0) & (t[1:-1] <= t1) & (y[1:-1] > y[:-2])
                       & (y[1:-1] >= y[2:])) + 1  # fmt: skip
    ya, yb, yc = y[i - 1], y[i], y[i + 1]
    den = ya - 2.0 * yb + yc
    off = np.where(den != 0.0, 0.5 * (ya - yc) / np.where(den != 0.0, den, 1.0), 0.0)
    dt = t[i] - t[i - 1]
    return t[i] + off * dt, yb - 0.25 * (ya - yc) * off


def ringing(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """Frequency [Hz] and damping ratio [1] of the ringing of ``y`` on [t0, t1], from its local
    maxima (the mean period) and the logarithmic decrement of their heights above the signal's
    trend (the mean of consecutive extremes: here the ringing of the velocity around its slow
    decay)."""
    tp, yp = _peaks(t, y, t0, t1)
    tv, yv = _peaks(t, -y, t0, t1)
    if len(tp) < 3 or len(tv) < 2:
        raise ParameterError(f"no ringing between {t0!r} s and {t1!r} s")
    freq = (len(tp) - 1) / (tp[-1] - tp[0])
    # heights of the maxima above the mean of the neighbouring minima
    trough = np.interp(tp, tv, -yv)
    amp = yp - trough
    keep = amp > 0.0
    delta = np.mean(np.diff(np.log(amp[keep]))) if keep.sum() > 1 else float("nan")
    zeta = -delta / np.sqrt(4.0 * np.pi**2 + delta * delta)
    return float(freq), float(zeta)


def steady_force(run: dict[str, np.ndarray], t0: float = 0.1, t1: float = 0.2) -> float:
    """Mean spring force [N] on [t0, t1) (the valve open and the piston at rest)."""
    sel = (run["time"] >= t0) & (run["time"] < t1)
    return float(np.mean(run["spring_force"][sel]))


def _signal_stats(a: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> dict[str, dict]:
    out = {}
    for key in COMPARED:
        d = a[key] - ref[key]
        span = float(np.ptp(ref[key]))
        out[key] = {
            "range": span,
            "rms": float(np.sqrt(np.mean(d**2))),
            "max": float(np.max(np.abs(d))),
            "rms_pct_of_range": 100.0 * float(np.sqrt(np.mean(d**2))) / span,
            "max_pct_of_range": 100.0 * float(np.max(np.abs(d))) / span,
        }
    return out


#: The ringing window of Hopsan's README: the velocity peaks from 0.0128 to 0.0355 s.
RINGING_WINDOW_S = (0.0125, 0.036)


def compare_vcs(
    twin: dict[str, np.ndarray],
    hopsan: dict[str, np.ndarray],
    hopsan_fine: dict[str, np.ndarray] | None = None,
) -> dict:
    """Every compared signal of a twin run against Hopsan's on the same instants (``signals``:
    range, RMS and largest difference, also in % of Hopsan's range), the ringing frequency and
    damping of the piston velocity (``ringing``), the steady spring force (``steady_force``);
    with ``hopsan_fine`` the same for Hopsan's 1e-5 s run against its 1e-4 s one
    (``hopsan_self``): Hopsan's own step sensitivity."""
    if len(twin["time"]) != len(hopsan["time"]) or not np.allclose(twin["time"], hopsan["time"]):
        raise ParameterError("the twin's run and Hopsan's are not on the same instants")
    w0, w1 = RINGING_WINDOW_S
    f_t, z_t = ringing(twin["time"], twin["piston_velocity"], w0, w1)
    f_h, z_h = ringing(hopsan["time"], hopsan["piston_velocity"], w0, w1)
    out: dict = {
        "signals": _signal_stats(twin, hopsan),
        "ringing": {
            "twin_hz": f_t,
            "hopsan_hz": f_h,
            "error_pct": 100.0 * (f_t / f_h - 1.0),
            "twin_zeta": z_t,
            "hopsan_zeta": z_h,
        },
        "steady_force": {"twin_n": steady_force(twin), "hopsan_n": steady_force(hopsan)},
    }
    sf = out["steady_force"]
    sf["error_pct"] = 100.0 * (sf["twin_n"] / sf["hopsan_n"] - 1.0)
    if hopsan_fine is not None:
        f_f, z_f = ringing(hopsan_fine["time"], hopsan_fine["piston_velocity"], w0, w1)
        out["hopsan_self"] = {
            "signals": _signal_stats(hopsan_fine, hopsan),
            "ringing_fine_hz": f_f,
            "ringing_fine_zeta": z_f,
            "steady_force_fine_n": steady_force(hopsan_fine),
        }
    return out
