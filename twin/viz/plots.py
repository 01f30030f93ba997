"""Standard figures of a run, written by ``twin run`` and ``twin plot DIR``."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from twin.core.errors import TwinError
from twin.io.results import Results, load_results
from twin.io.summary import read_run_summary

__all__ = ["plot_run"]


def _mark_trips(axes, summ: dict, station: str, scale: float = 1.0) -> None:
    """Vertical lines at the supervisor's trips (red) and resets (green) of ``station``."""
    for e in summ.get("trips", []):
        if e.get("station") != station or e["event"] not in ("trip", "reset"):
            continue
        trip = e["event"] == "trip"
        for n, a in enumerate(axes):
            a.axvline(
                e["time_s"] * scale,
                color="r" if trip else "g",
                lw=1,
                ls=":",
                label=(f"trip: {e['cause']}" if trip else "reset") if n == 0 else None,
            )


def plot_mission(run_dir: Path) -> list[Path]:
    """Mission figures: one per station (force reference against measured force, position
    command against measured position) and one of the flight."""
    from twin.config.parts import RIGS

    res = load_results(run_dir)
    summ = read_run_summary(run_dir)
    t = res.time
    paths = []
    station = summ.get("scenario_parameters", {}).get("station", "iron_bird")
    if station not in RIGS:
        raise TwinError(f"{run_dir}: station {station!r} of its summary is not a rig")
    rig = RIGS[station]
    for rs in rig.stations:
        prefix, part, surf = rs.name, rs.part, rs.surface
        fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
        ax[0].plot(t, res[f"{prefix}.force_ref"] / 1e3, "k--", lw=1, label="reference")
        ax[0].plot(t, res[f"{prefix}.force_meas"] / 1e3, label="load cell")
        ax[0].set_ylabel("load-cylinder force [kN]")
        ax[0].legend(loc="best")
        ax[1].plot(t, res[f"{prefix}.dut_cmd"] * 1e3, "k--", lw=1, label="command")
        ax[1].plot(t, res[f"{prefix}.dut_x"] * 1e3, label="measured")
        ax[1].set_ylabel("DUT position [mm]")
        ax[1].set_xlabel("time [s]")
        ax[1].legend(loc="best")
        _mark_trips(ax, summ, prefix)
        kind = "EMA" if part == "ema_station" else "SHA"
        ax[0].set_title(f"{summ.get('scenario', '')}: station {prefix} ({kind}, {surf})")
        for a in ax:
            a.grid(True, alpha=0.3)
        path = run_dir / f"station_{prefix}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True, constrained_layout=True)
    ax[0].plot(t, np.degrees(res["flight.phi"]), label="roll angle")
    ax[0].plot(t, np.degrees(res["flight.theta"]), label="pitch angle")
    ax[0].set_ylabel("[deg]")
    ax[1].plot(t, np.degrees(res["flight.cmd_elevator"]), label="elevator command")
    ax[1].plot(t, np.degrees(res["flight.meas_elevator"]), "--", label="elevator (rig)")
    ax[1].plot(t, np.degrees(res["flight.cmd_aileron"]), label="aileron command")
    ax[1].plot(t, np.degrees(res["flight.meas_aileron"]), "--", label="aileron (rig)")
    ax[1].set_ylabel("surface [deg]")
    ax[2].plot(t, res["flight.pilot_aileron"], label="roll stick")
    ax[2].plot(t, res["flight.pilot_elevator"], label="pitch stick")
    ax[2].set_ylabel("pilot [1]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.legend(loc="best", fontsize=8)
        a.grid(True, alpha=0.3)
    ax[0].set_title(f"{summ.get('scenario', '')}: JSBSim F-16 flown on the rig's positions")
    path = run_dir / "flight.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [*paths, path]


def plot_stick(run_dir: Path) -> Path:
    """Control loader: stick against model, pilot force, current, and the phase portrait
    (stick rate against angle, [CL] Figures 4 to 11)."""
    res = load_results(run_dir)
    summ = read_run_summary(run_dir)
    t = res.time
    fig = plt.figure(figsize=(12, 8), constrained_layout=True)
    gs = fig.add_gridspec(3, 2)
    a0 = fig.add_subplot(gs[0, 0])
    a0.plot(t, res["stick.theta_model"], "k--", lw=1, label="model theta_d")
    a0.plot(t, res["stick.theta"], label="stick theta")
    a0.set_ylabel("[rad]")
    a1 = fig.add_subplot(gs[1, 0], sharex=a0)
    a1.plot(t, res["stick.pilot_force"], label="pilot force [N]")
    a1.plot(t, res["stick.friction_estimate"], label="friction estimate [N m]")
    a2 = fig.add_subplot(gs[2, 0], sharex=a0)
    a2.plot(t, res["stick.current"], label="motor current [A]")
    a2.set_xlabel("time [s]")
    ap = fig.add_subplot(gs[:, 1])
    ap.plot(res["stick.theta_model"], res["stick.theta_model_rate"], "k--", lw=0.8,
            label="model")  # fmt: skip
    ap.plot(res["stick.theta"], res["stick.theta_rate"], lw=0.8, label="stick")
    ap.set_xlabel("stick angle [rad]")
    ap.set_ylabel("stick rate [rad/s]")
    ap.set_title("phase portrait")
    for a in (a0, a1, a2, ap):
        a.legend(loc="best", fontsize=8)
        a.grid(True, alpha=0.3)
    a0.set_title(f"{summ.get('scenario', '')}: {summ.get('status', '')}")
    path = run_dir / f"{summ.get('scenario', 'stick')}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


#: kinds whose runs have figures of their own (the others: the air-load station figure)
_PLOTS = {"mission": lambda d: plot_mission(d)[-1], "stick": lambda d: plot_stick(d)}


def plot_run(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Key channels of a run: force reference and measured force, valve command and spool,
    chamber pressures, rod motion. Returns the PNG path (default ``run_dir/<scenario>.png``)."""
    run_dir = Path(run_dir)
    summ = read_run_summary(run_dir)
    own = _PLOTS.get(summ.get("scenario_parameters", {}).get("kind", ""))
    if own is not None:
        return own(run_dir)
    res: Results = load_results(run_dir)
    st = res.attrs.get("stations", "ema").split(",")[0]
    cfg = summ.get("scenario_parameters", {}).get("stations", {}).get(st, {})
    t_ms = res.time * 1e3
    moving = summ.get("scenario_parameters", {}).get("kind", "") in ("dut_step", "dut_sine")
    n = 5 if moving else 4
    fig, ax = plt.subplots(n, 1, figsize=(9, 2.5 * n), sharex=True, constrained_layout=True)
    open_loop = cfg.get("controller", {}).get("mode") == "open_loop"
    if open_loop:
        ax[0].plot(t_ms, res[f"{st}.force_hyd"] / 1e3, label="pressure force")
    else:
        ax[0].plot(t_ms, res[f"{st}.force_ref"] / 1e3, "k--", lw=1, label="reference")
        ax[0].plot(t_ms, res[f"{st}.force_meas"] / 1e3, label="load cell")
        ax[0].plot(t_ms, res[f"{st}.force_hyd"] / 1e3, lw=0.8, alpha=0.7, label="pressure force")
        if summ.get("scenario_parameters", {}).get("events"):
            # injected faults: what the controller saw can differ from the force
            ax[0].plot(t_ms, res[f"{st}.force_lc_meas"] / 1e3, lw=0.8, ls="-.",
                       label="load-cell sensor output")  # fmt: skip
    ax[0].set_ylabel("force [kN]")
    ax[0].legend(loc="best")
    ax[1].plot(t_ms, res[f"{st}.valve_cmd"] * 100, label="command")
    ax[1].plot(t_ms, res[f"{st}.spool"] * 100, label="spool")
    ax[1].set_ylabel("valve [% rated]")
    ax[1].legend(loc="best")
    ax[2].plot(t_ms, res[f"{st}.p_a"] / 1e5, label="p_A")
    ax[2].plot(t_ms, res[f"{st}.p_b"] / 1e5, label="p_B")
    ax[2].plot(t_ms, res[f"{st}.p_s"] / 1e5, lw=0.8, label="p_s")
    ax[2].set_ylabel("pressure [bar]")
    ax[2].legend(loc="best")
    ax[3].plot(t_ms, res[f"{st}.x_rod"] * 1e3, label="load rod x [mm]")
    ax[3].plot(t_ms, res[f"{st}.v_rod"] * 1e3, lw=0.8, label="load rod v [mm/s]")
    ax[3].set_ylabel("rod")
    ax[3].legend(loc="best")
    if moving:
        ax[4].plot(t_ms, res[f"{st}.dut_cmd"] * 1e3, "k--", lw=1, label="DUT command [mm]")
        ax[4].plot(t_ms, res[f"{st}.dut_x"] * 1e3, label="DUT position [mm]")
        ax[4].plot(t_ms, res[f"{st}.v_est"] * 1e3, lw=0.8, label="DUT speed estimate [mm/s]")
        ax[4].plot(t_ms, res[f"{st}.dut_v"] * 1e3, lw=0.8, label="DUT speed [mm/s]")
        ax[4].set_ylabel("DUT")
        ax[4].legend(loc="best", fontsize=8)
    _mark_trips(ax, summ, st, scale=1e3)
    if any(e.get("station") == st for e in summ.get("trips", [])):
        ax[0].legend(loc="best", fontsize=8)
    ax[-1].set_xlabel("time [ms]")
    ax[0].set_title(f"{summ.get('scenario', '')}: {summ.get('status', '')}")
    for a in ax:
        a.grid(True, alpha=0.3)
    path = Path(out) if out else run_dir / f"{summ.get('scenario', 'run')}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    fb = cfg.get("controller", {}).get("feedback", "load_cell")
    if fb != "load_cell" and f"{st}.force_feedback" in res.channels:
        plot_feedback(res, st, run_dir / "feedback.png", fb)
    return path


def plot_feedback(res: Results, st: str, path: Path, feedback: str) -> Path:
    """The fed-back force against its sources: load cell, load pressure x area, mix filter and
    (mix + EKF) the EKF's output, i.e. the signal before and after the filter."""
    t_ms = res.time * 1e3
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
    ax[0].plot(t_ms, res[f"{st}.force_lc_meas"] / 1e3, lw=0.8, label="load cell (sensor)")
    ax[0].plot(t_ms, res[f"{st}.force_pressure"] / 1e3, lw=0.8, label="load pressure x area")
    ax[0].plot(t_ms, res[f"{st}.force_mix"] / 1e3, lw=0.8, label="mix filter")
    ax[0].plot(t_ms, res[f"{st}.force_feedback"] / 1e3, lw=1.2, label=f"fed back ({feedback})")
    ax[0].set_ylabel("force [kN]")
    ax[0].legend(fontsize=8)
    ax[1].plot(t_ms, (res[f"{st}.force_mix"] - res[f"{st}.force_feedback"]), lw=0.8,
               label="mix - fed back [N] (what the EKF removed)")  # fmt: skip
    ax[1].set_xlabel("time [ms]")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
