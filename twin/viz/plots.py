"""Standard figures of a run, written by ``twin run`` and ``twin plot DIR``.

Every axis names its quantity and SI-derived unit (one unit per axis: a position and its speed
get their own panels), pressures say they are absolute, and every figure carries a footer with
the scenario, the date of the run and the twin's version (and git commit) it ran on.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from twin.core.errors import TwinError
from twin.io.results import Results, load_results
from twin.io.summary import read_run_summary

__all__ = ["footer", "plot_run"]


def footer(fig, summ: dict, run_dir: Path | None = None) -> None:
    """Run metadata along the bottom of ``fig``: scenario, status, date of the run (UTC), twin
    version and commit."""
    v = summ.get("versions", {})
    when = summ.get("started_utc")
    if not when and run_dir is not None and (Path(run_dir) / "results.h5").exists():
        mtime = (Path(run_dir) / "results.h5").stat().st_mtime
        when = _dt.datetime.fromtimestamp(mtime, _dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    commit = v.get("git_commit", "")
    short = commit[:12] + ("-dirty" if commit.endswith("-dirty") else "")
    twin_v = f"twin {v.get('twin', '?')}" + (f" (commit {short})" if commit else "")
    text = "   |   ".join(
        x
        for x in (
            f"scenario {summ.get('scenario', '?')}",
            summ.get("status", ""),
            when or "",
            twin_v,
        )
        if x
    )
    fig.text(0.005, 0.003, text, fontsize=7, color="0.35", ha="left", va="bottom")


def _save(fig, path: Path, summ: dict, run_dir: Path, dpi: int = 100) -> Path:
    """Footer, room for it, save, close."""
    footer(fig, summ, run_dir)
    fig.get_layout_engine().set(rect=(0, 0.025, 1, 0.975))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _beside(out: Path | None, default: Path, name: str) -> Path:
    """Where a run's secondary figure goes: beside ``out`` as ``<out stem>-<name><out suffix>``
    when an output was given, else ``default``."""
    return out.with_name(f"{out.stem}-{name}{out.suffix}") if out is not None else default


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


def plot_mission(run_dir: Path, out: Path | None = None) -> list[Path]:
    """Mission figures: one per station (force reference against measured force, position
    command against measured position) and one of the flight (last; at ``out`` when given, the
    stations' beside it)."""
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
        path = _beside(out, run_dir / f"station_{prefix}.png", f"station_{prefix}")
        paths.append(_save(fig, path, summ, run_dir))
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True, constrained_layout=True)
    ax[0].plot(t, np.degrees(res["flight.phi"]), label="roll angle")
    ax[0].plot(t, np.degrees(res["flight.theta"]), label="pitch angle")
    ax[0].set_ylabel("attitude angle [deg]")
    ax[1].plot(t, np.degrees(res["flight.cmd_elevator"]), label="elevator command")
    ax[1].plot(t, np.degrees(res["flight.meas_elevator"]), "--", label="elevator (rig)")
    ax[1].plot(t, np.degrees(res["flight.cmd_aileron"]), label="aileron command")
    ax[1].plot(t, np.degrees(res["flight.meas_aileron"]), "--", label="aileron (rig)")
    ax[1].set_ylabel("surface deflection [deg]")
    ax[2].plot(t, res["flight.pilot_aileron"], label="roll stick")
    ax[2].plot(t, res["flight.pilot_elevator"], label="pitch stick")
    ax[2].set_ylabel("pilot stick, normalised [1]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.legend(loc="best", fontsize=8)
        a.grid(True, alpha=0.3)
    ax[0].set_title(f"{summ.get('scenario', '')}: JSBSim F-16 flown on the rig's positions")
    path = out if out is not None else run_dir / "flight.png"
    return [*paths, _save(fig, path, summ, run_dir)]


def plot_stick(run_dir: Path, out: Path | None = None) -> Path:
    """Control loader: stick against model, pilot force, friction estimate, current, and the
    phase portrait (stick rate against angle, [CL] Figures 4 to 11)."""
    res = load_results(run_dir)
    summ = read_run_summary(run_dir)
    t = res.time
    fig = plt.figure(figsize=(12, 9), constrained_layout=True)
    gs = fig.add_gridspec(4, 2)
    a0 = fig.add_subplot(gs[0, 0])
    a0.plot(t, res["stick.theta_model"], "k--", lw=1, label="model stick theta_d")
    a0.plot(t, res["stick.theta"], label="stick theta")
    a0.set_ylabel("stick angle [rad]")
    a1 = fig.add_subplot(gs[1, 0], sharex=a0)
    a1.plot(t, res["stick.pilot_force"], label="pilot force")
    a1.set_ylabel("pilot force [N]")
    a3 = fig.add_subplot(gs[2, 0], sharex=a0)
    a3.plot(t, res["stick.friction_estimate"], "C1", label="friction estimate")
    a3.set_ylabel("friction torque [N m]")
    a2 = fig.add_subplot(gs[3, 0], sharex=a0)
    a2.plot(t, res["stick.current"], "C2", label="motor current")
    a2.set_ylabel("motor current [A]")
    a2.set_xlabel("time [s]")
    ap = fig.add_subplot(gs[:, 1])
    ap.plot(res["stick.theta_model"], res["stick.theta_model_rate"], "k--", lw=0.8,
            label="model")  # fmt: skip
    ap.plot(res["stick.theta"], res["stick.theta_rate"], lw=0.8, label="stick")
    ap.set_xlabel("stick angle [rad]")
    ap.set_ylabel("stick rate [rad/s]")
    ap.set_title("phase portrait")
    for a in (a0, a1, a3, a2, ap):
        a.legend(loc="best", fontsize=8)
        a.grid(True, alpha=0.3)
    a0.set_title(f"{summ.get('scenario', '')}: {summ.get('status', '')}")
    path = out if out is not None else run_dir / f"{summ.get('scenario', 'stick')}.png"
    return _save(fig, path, summ, run_dir)


#: kinds whose runs have figures of their own (the others: the air-load station figure)
_PLOTS = {"mission": lambda d, o: plot_mission(d, o)[-1], "stick": plot_stick}


def _check_run_dir(run_dir: Path, out: Path | None) -> None:
    if not run_dir.is_dir():
        raise TwinError(f"no run directory {str(run_dir)!r}")
    for name in ("summary.json", "results.h5"):
        if not (run_dir / name).is_file():
            raise TwinError(f"{run_dir}: no {name} (not a run directory of twin run)")
    if out is not None:
        kinds = plt.figure().canvas.get_supported_filetypes()
        plt.close("all")
        if out.suffix.lower().lstrip(".") not in kinds:
            raise TwinError(f"--out {str(out)!r}: name a figure file ending in one of "
                            f"{', '.join('.' + k for k in sorted(kinds))}")  # fmt: skip
        if not out.parent.is_dir():
            raise TwinError(f"--out {str(out)!r}: no folder {str(out.parent)!r}")


def plot_run(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Key channels of a run: force reference and measured force, valve command and spool,
    chamber pressures, rod motion. Returns the PNG path (default ``run_dir/<scenario>.png``)."""
    run_dir = Path(run_dir)
    out = Path(out) if out is not None else None
    _check_run_dir(run_dir, out)
    summ = read_run_summary(run_dir)
    own = _PLOTS.get(summ.get("scenario_parameters", {}).get("kind", ""))
    if own is not None:
        return own(run_dir, out)
    res: Results = load_results(run_dir)
    st = res.attrs.get("stations", "ema").split(",")[0]
    cfg = summ.get("scenario_parameters", {}).get("stations", {}).get(st, {})
    t_ms = res.time * 1e3
    moving = summ.get("scenario_parameters", {}).get("kind", "") in ("dut_step", "dut_sine")
    n = 7 if moving else 5
    fig, ax = plt.subplots(n, 1, figsize=(9, 2.2 * n), sharex=True, constrained_layout=True)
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
    ax[0].set_ylabel("load force [kN]")
    ax[0].legend(loc="best")
    ax[1].plot(t_ms, res[f"{st}.valve_cmd"] * 100, label="command")
    ax[1].plot(t_ms, res[f"{st}.spool"] * 100, label="spool")
    ax[1].set_ylabel("servo valve [% rated]")
    ax[1].legend(loc="best")
    ax[2].plot(t_ms, res[f"{st}.p_a"] / 1e5, label="p_A")
    ax[2].plot(t_ms, res[f"{st}.p_b"] / 1e5, label="p_B")
    ax[2].plot(t_ms, res[f"{st}.p_s"] / 1e5, lw=0.8, label="p_s")
    ax[2].set_ylabel("pressure, absolute [bar]")
    ax[2].legend(loc="best")
    ax[3].plot(t_ms, res[f"{st}.x_rod"] * 1e3, label="load rod")
    ax[3].set_ylabel("rod position [mm]")
    ax[4].plot(t_ms, res[f"{st}.v_rod"] * 1e3, "C1", lw=0.8, label="load rod")
    ax[4].set_ylabel("rod speed [mm/s]")
    if moving:
        ax[5].plot(t_ms, res[f"{st}.dut_cmd"] * 1e3, "k--", lw=1, label="command")
        ax[5].plot(t_ms, res[f"{st}.dut_x"] * 1e3, label="measured")
        ax[5].set_ylabel("DUT position [mm]")
        ax[5].legend(loc="best", fontsize=8)
        ax[6].plot(t_ms, res[f"{st}.v_est"] * 1e3, lw=0.8, label="estimate (controller)")
        ax[6].plot(t_ms, res[f"{st}.dut_v"] * 1e3, lw=0.8, label="true")
        ax[6].set_ylabel("DUT speed [mm/s]")
        ax[6].legend(loc="best", fontsize=8)
    _mark_trips(ax, summ, st, scale=1e3)
    if any(e.get("station") == st for e in summ.get("trips", [])):
        ax[0].legend(loc="best", fontsize=8)
    ax[-1].set_xlabel("time [ms]")
    ax[0].set_title(f"{summ.get('scenario', '')}: {summ.get('status', '')}")
    for a in ax:
        a.grid(True, alpha=0.3)
    path = out if out is not None else run_dir / f"{summ.get('scenario', 'run')}.png"
    _save(fig, path, summ, run_dir, dpi=110)
    fb = cfg.get("controller", {}).get("feedback", "load_cell")
    if fb != "load_cell" and f"{st}.force_feedback" in res.channels:
        plot_feedback(res, st, _beside(out, run_dir / "feedback.png", "feedback"), fb, summ,
                      run_dir)  # fmt: skip
    return path


def plot_feedback(res: Results, st: str, path: Path, feedback: str, summ: dict | None = None,
                  run_dir: Path | None = None) -> Path:  # fmt: skip
    """The fed-back force against its sources: load cell, load pressure x area, mix filter and
    (mix + EKF) the EKF's output, i.e. the signal before and after the filter."""
    t_ms = res.time * 1e3
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
    ax[0].plot(t_ms, res[f"{st}.force_lc_meas"] / 1e3, lw=0.8, label="load cell (sensor)")
    ax[0].plot(t_ms, res[f"{st}.force_pressure"] / 1e3, lw=0.8, label="load pressure x area")
    ax[0].plot(t_ms, res[f"{st}.force_mix"] / 1e3, lw=0.8, label="mix filter")
    ax[0].plot(t_ms, res[f"{st}.force_feedback"] / 1e3, lw=1.2, label=f"fed back ({feedback})")
    ax[0].set_ylabel("load force [kN]")
    ax[0].legend(fontsize=8)
    ax[1].plot(t_ms, (res[f"{st}.force_mix"] - res[f"{st}.force_feedback"]), lw=0.8,
               label="mix - fed back (what the EKF removed)")  # fmt: skip
    ax[1].set_ylabel("force difference [N]")
    ax[1].set_xlabel("time [ms]")
    ax[1].legend(fontsize=8)
    for a in ax:
        a.grid(True, alpha=0.3)
    return _save(fig, path, summ or {}, run_dir or path.parent)
