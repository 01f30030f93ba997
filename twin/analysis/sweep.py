"""Frequency response of the nonlinear twin by stepped-sine identification ([AL] Figure 3: the
nonlinear simulation verifies the linear design).

Each frequency is one run of the scenario with a sine input; after a settling time the
responses are projected on the input frequency over a whole number of periods (a single-bin
DFT), so the result is the first-harmonic (describing-function) response of the nonlinear twin.

Paths
-----
``command``: force reference sine through the closed force loop; the plant F/u is identified
indirectly as (F/F_ref) / (u/F_ref) from the measured force and valve command (valid in closed
loop for the linear part, no drift of the integrating plant), and the closed loop F/F_ref too.
``disturbance``: the DUT moves sinusoidally (force reference held), F/v with v the load rod
end's speed (rod displacement plus load-cell deflection, differentiated in the frequency domain).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SweepResult", "stepped_sine"]


@dataclass(frozen=True)
class SweepResult:
    """First-harmonic responses at each frequency."""

    frequency_hz: np.ndarray
    response: np.ndarray  # plant F/u [N per unit command] or disturbance F/v [N s/m]
    closed_loop: np.ndarray  # F/F_ref (command path) or closed-loop F/v (disturbance path)
    path: str


def _bin(t: np.ndarray, y: np.ndarray, f: float) -> complex:
    return complex(np.sum(y * np.exp(-2j * np.pi * f * t)) * 2.0 / len(t))


def stepped_sine(
    scenario: str,
    frequencies_hz,
    *,
    path: str = "command",
    amplitude: float | None = None,
    overrides: dict[str, Any] | None = None,
    settle_periods: int = 6,
    measure_periods: int = 10,
    min_settle_s: float = 0.05,
) -> SweepResult:
    """Identify the twin's response at each frequency (see the module docstring).

    ``amplitude``: force amplitude [N] (command path, default 1 kN) or DUT position amplitude
    [m] (disturbance path, default 0.2 mm).
    """
    from twin.config import load_scenario
    from twin.experiments import create_experiment

    base = dict(overrides or {})
    resp, clo = [], []
    freqs = np.asarray(frequencies_hz, dtype=float)
    with tempfile.TemporaryDirectory() as tmp:
        for i, f in enumerate(freqs):
            t_settle = max(min_settle_s, settle_periods / f)
            t_meas = measure_periods / f
            over = dict(base)
            over["run.log_rate_hz"] = 10000.0
            if path == "command":
                a = 1000.0 if amplitude is None else amplitude
                over.update({"reference.type": "sine", "reference.amplitude_n": a,
                             "reference.frequency_hz": float(f),
                             "reference.start_s": 0.0})  # fmt: skip
            elif path == "disturbance":
                a = 0.2e-3 if amplitude is None else amplitude
                over.update({"mechanics.dut_locked": False, "dut.command.type": "sine",
                             "dut.command.amplitude_m": a, "dut.command.frequency_hz": float(f),
                             "dut.command.start_s": 0.0})  # fmt: skip
            else:
                raise ValueError(f"path = {path!r}: must be 'command' or 'disturbance'")
            over["run.duration_s"] = t_settle + t_meas + 1e-3
            sc = load_scenario(scenario, over)
            out = create_experiment(sc).run(Path(tmp) / f"f{i}")
            if out.summary["status"] != "completed":
                raise RuntimeError(f"sweep at {f} Hz: {out.summary['message']}")
            res = out.results
            st = res.attrs.get("stations", "ema").split(",")[0]
            t = res.time
            n = round(t_meas / (t[1] - t[0]))
            sel = slice(len(t) - n - 1, len(t) - 1)
            tt = t[sel]
            force = _bin(tt, res[f"{st}.force_meas"][sel], f)
            if path == "command":
                u = _bin(tt, res[f"{st}.valve_cmd"][sel], f)
                ref = _bin(tt, res[f"{st}.force_ref"][sel], f)
                resp.append(force / u)
                clo.append(force / ref)
            else:
                k_lc = sc.mechanics.load_cell_stiffness_n_m
                x_end = res[f"{st}.x_rod"][sel] + res[f"{st}.force_meas"][sel] / (-k_lc)
                v = 2j * np.pi * f * _bin(tt, x_end, f)
                resp.append(force / v)
                clo.append(force / v)
    return SweepResult(freqs, np.array(resp), np.array(clo), path)
