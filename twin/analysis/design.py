"""Control-design studies on the linearised station ([AL] 5.1, 5.2 and Figure 13): gain design
at a chosen operating point, the operating-point grid, the volume study, Bode figures."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from twin.analysis.linear import (
    LoopMargins,
    feedback_response,
    loop_margins,
    operating_point,
    plant_response,
    station_mechanics,
    tune_gain,
)
from twin.core.params import replace_checked
from twin.hydraulics.circuit import CircuitParams

__all__ = [
    "BASIC_VOLUME_M3",
    "F_HZ",
    "bode_figure",
    "design_gain",
    "loop_gain_grid",
    "volume_study",
    "with_total_volume",
]

F_HZ = np.logspace(-1, 3.5, 6000)
BASIC_VOLUME_M3 = 2.9e-4  # [AL] 5.2: the load cylinder's basic volume
STUDY_VOLUMES_M3 = (2.9e-4, 5e-3, 10e-3, 20e-3)  # [AL] 5.2, Figure 13


def design_gain(scenario, *, load_pressure_pa: float = 0.0, piston_speed_m_s: float = 0.0,
                phase_margin_deg: float = 60.0, gain_margin_db: float | None = None,
                model: str = "twin") -> LoopMargins:  # fmt: skip
    """The force-loop gain meeting the target margin at an operating point (default: zero load
    and speed, the worst case of [AL] 5.1) on the scenario's station."""
    p = scenario.hydraulics
    plant = plant_response(p, F_HZ, model=model, load_pressure_pa=load_pressure_pa,
                           piston_speed_m_s=piston_speed_m_s,
                           mech=station_mechanics(scenario))  # fmt: skip
    plant = plant * feedback_response(scenario, F_HZ)
    if gain_margin_db is not None:
        return tune_gain(F_HZ, plant, phase_margin_deg=None, gain_margin_db=gain_margin_db)
    return tune_gain(F_HZ, plant, phase_margin_deg=phase_margin_deg)


def loop_gain_grid(scenario, gain_1_n: float, load_pressures_pa, speeds_m_s,
                   f_hz: float = 60.0) -> np.ndarray:  # fmt: skip
    """|L(j 2 pi f)| over a grid of operating points (rows: load pressures, columns: speeds);
    nan where the valve cannot hold the point."""
    p = scenario.hydraulics
    mech = station_mechanics(scenario)
    out = np.full((len(load_pressures_pa), len(speeds_m_s)), np.nan)
    for i, pl in enumerate(load_pressures_pa):
        for j, v in enumerate(speeds_m_s):
            try:
                r = plant_response(p, np.array([f_hz]), load_pressure_pa=pl, piston_speed_m_s=v,
                                   mech=mech) * feedback_response(scenario, [f_hz])  # fmt: skip
            except ValueError:
                continue
            out[i, j] = abs(gain_1_n * r[0])
    return out


def with_total_volume(p: CircuitParams, total_m3: float) -> CircuitParams:
    """The circuit with equal extra volumes per chamber bringing the mid-stroke total to
    ``total_m3``."""
    c = p.cylinder
    base = (
        c.dead_volume_a_m3
        + c.dead_volume_b_m3
        + 0.5 * c.stroke_m * (c.piston_area_a_m2 + c.piston_area_b_m2)
    )
    extra = 0.5 * (total_m3 - base)
    if extra < -1e-15:
        raise ValueError(f"total_m3 = {total_m3!r} m^3: below the cylinder's own {base:.3g} m^3")
    cyl = replace_checked(c, extra_volume_a_m3=max(extra, 0.0), extra_volume_b_m3=max(extra, 0.0))
    return dataclasses.replace(p, cylinder=cyl)


def volume_study(scenario, volumes_m3=STUDY_VOLUMES_M3, *, run_dir: str | Path | None = None,
                 dut_step_scenario: str = "ema-dut-step") -> list[dict[str, Any]]:  # fmt: skip
    """[AL] Figure 13: per total volume, w_s, the gain re-tuned to 60 deg phase margin, margins,
    bandwidth, static loop gain and (with ``run_dir``) the DUT-step force error of the twin."""
    from twin.api import run as run_scenario

    rows = []
    mech = station_mechanics(scenario)
    for vol in volumes_m3:
        p = with_total_volume(scenario.hydraulics, vol)
        op = operating_point(p)
        plant = plant_response(p, F_HZ, mech=mech) * feedback_response(scenario, F_HZ)
        m = tune_gain(F_HZ, plant, phase_margin_deg=60.0)
        row: dict[str, Any] = {
            "volume_m3": vol,
            "ws_rad_s": op.ws_rad_s,
            "gain_1_n": m.gain_1_n,
            "gain_margin_db": m.gain_margin_db,
            "phase_margin_deg": m.phase_margin_deg,
            "crossover_hz": m.gain_crossover_hz,
            "bandwidth_hz": m.bandwidth_hz,
            "static_loop_gain": m.gain_1_n * op.kv_n,
            "plant": plant,
        }
        if run_dir is not None:
            extra = p.cylinder.extra_volume_a_m3
            out = run_scenario(dut_step_scenario, {
                "hydraulics.cylinder.extra_volume_a_m3": extra,
                "hydraulics.cylinder.extra_volume_b_m3": extra,
                "controller.proportional_gain_1_n": m.gain_1_n,
            }, Path(run_dir) / f"volume-{vol:g}")  # fmt: skip
            met = out.summary["metrics"]
            row["dut_step_force_error_peak_n"] = met["force_error_peak_n"]
            row["dut_step_force_error_rms_n"] = met["force_error_rms_n"]
        rows.append(row)
    return rows


def bode_figure(curves: list[tuple[str, np.ndarray, np.ndarray]], path: str | Path,
                title: str = "", points: list[tuple[str, np.ndarray, np.ndarray]] | None = None,
                margins: bool = False, footer: str = "") -> Path:  # fmt: skip
    """Bode plot of (label, f_hz, response) curves, with optional measured points.

    With ``margins`` the curves are open loops: each one's gain margin (at its first phase
    crossover, -180 deg) and phase margin (at its first gain crossover, 0 dB) are drawn as
    arrows and written in the legend (:func:`twin.analysis.linear.loop_margins`). ``footer``:
    run metadata along the bottom."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
    for n, (label, f, r) in enumerate(curves):
        mag, ph = 20 * np.log10(np.abs(r)), np.degrees(np.unwrap(np.angle(r)))
        if margins:
            m = loop_margins(1.0, f, r)
            label += f": GM {m.gain_margin_db:.1f} dB, PM {m.phase_margin_deg:.1f} deg"
        (line,) = ax[0].semilogx(f, mag, label=label)
        ax[1].semilogx(f, ph, label=label)
        if margins:
            c = line.get_color()
            arrow = {"arrowstyle": "<->", "color": c, "lw": 1.2}
            if np.isfinite(m.gain_margin_db):
                ax[0].annotate(
                    "",
                    (m.phase_crossover_hz, 0.0),
                    (m.phase_crossover_hz, -m.gain_margin_db),
                    arrowprops=arrow,
                )
                ax[0].annotate(
                    f"GM {m.gain_margin_db:.1f} dB\nat {m.phase_crossover_hz:.0f} Hz",
                    (m.phase_crossover_hz, -0.5 * m.gain_margin_db),
                    color=c,
                    fontsize=7,
                    xytext=(4, -6 - 18 * n),
                    textcoords="offset points",
                )
            if np.isfinite(m.phase_margin_deg):
                ax[1].annotate(
                    "",
                    (m.gain_crossover_hz, -180.0),
                    (m.gain_crossover_hz, m.phase_margin_deg - 180.0),
                    arrowprops=arrow,
                )
                ax[1].annotate(
                    f"PM {m.phase_margin_deg:.1f} deg\nat {m.gain_crossover_hz:.0f} Hz",
                    (m.gain_crossover_hz, m.phase_margin_deg / 2 - 180.0),
                    color=c,
                    fontsize=7,
                    xytext=(-60, -6 - 18 * n),
                    textcoords="offset points",
                )
    for label, f, r in points or []:
        ax[0].semilogx(f, 20 * np.log10(np.abs(r)), "o", label=label)
        ax[1].semilogx(f, np.degrees(np.unwrap(np.angle(r))), "o", label=label)
    ax[0].axhline(0.0, color="k", lw=0.6)
    ax[1].axhline(-180.0, color="k", lw=0.6)
    lo = min(float(np.min(np.degrees(np.unwrap(np.angle(r))))) for _, _, r in curves)
    ax[1].set_ylim(max(lo, -450.0) - 10.0, 10.0)  # the crossovers, not the far roll-off
    ax[0].set_ylabel("magnitude [dB]")
    ax[1].set_ylabel("phase [deg]")
    ax[1].set_xlabel("frequency [Hz]")
    ax[0].set_title(title)
    ax[0].legend(fontsize=8)
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
    if footer:
        fig.text(0.005, 0.003, footer, fontsize=7, color="0.35", ha="left", va="bottom")
        fig.get_layout_engine().set(rect=(0, 0.025, 1, 0.975))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
