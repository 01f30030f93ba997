"""Figures of the control loader's phenomena ([CL]; :mod:`twin.analysis.loader`): the error
dynamics' stability map with the twin's verdicts and error phase portraits (Fig. 17), the
damping sweep, the transient after a short push, and the mismatched feel."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

__all__ = [
    "damping_figure",
    "mismatch_figure",
    "phenomena_figures",
    "stability_figure",
    "transient_figure",
]


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def stability_figure(smap: Any, portraits: list[tuple[str, Any]], path: str | Path,
                     paper_gains: tuple[float, float] = (400.0, 12.0),
                     ray_k: float | None = None) -> Path:  # fmt: skip
    """[CL] Fig. 17: left, the predicted region of stable error dynamics (rho < 1, shaded)
    on (Kp, Kd) with the twin's verdicts (o stable, x unstable; grey inside the band) and
    [CL]'s gains; right, the error phase portraits (theta - theta_d against its rate) of the
    runs in ``portraits`` ((label, :class:`~twin.analysis.loader.StickRun`) pairs)."""
    fig = plt.figure(figsize=(15, 5.8), constrained_layout=True)
    gs = fig.add_gridspec(2, 2, width_ratios=(1.3, 1.0))
    a0 = fig.add_subplot(gs[:, 0])
    kp, kd = smap.kp, smap.kd
    a0.contourf(kp, kd, smap.rho < 1.0, levels=[-0.5, 0.5, 1.5], colors=["#f4d6d6", "#d8ecd8"])
    a0.contour(kp, kd, smap.rho, levels=[1.0], colors="k", linewidths=1.2)
    for v in smap.verdicts:
        color = "0.55" if v["in_band"] else ("tab:green" if v["stable"] else "tab:red")
        mark = "o" if v["stable"] else "x"
        bad = not v["in_band"] and v["stable"] != v["predicted_stable"]
        a0.plot(v["kp_1_s2"], v["kd_1_s"], mark, color=color, ms=6,
                mfc="none" if v["stable"] else color, mew=1.4)  # fmt: skip
        if bad:
            a0.plot(v["kp_1_s2"], v["kd_1_s"], "s", ms=12, mfc="none", mec="k")
    a0.plot(*paper_gains, "*", ms=14, color="tab:blue", label="[CL] Kp 400, Kd 12")
    if ray_k is not None:
        k = np.logspace(0, np.log10(ray_k) + 0.6, 50)
        a0.plot(paper_gains[0] * k**2, paper_gains[1] * k, "--", color="tab:blue", lw=1,
                label=f"[CL]'s gains scaled: unstable beyond k = {ray_k:.3g}")  # fmt: skip
    agree, judged, band = smap.agreement()
    a0.set_xscale("log")
    a0.set_yscale("log")
    a0.set_xlabel("Kp [1/s^2]")
    a0.set_ylabel("Kd [1/s]")
    a0.set_title(f"error dynamics at 10 kHz: stable (green) where rho < 1 (black line);\n"
                 f"twin o stable, x unstable: {agree}/{judged} agree, {band} in the band (grey)",
                 fontsize=10)  # fmt: skip
    a0.legend(loc="lower right", fontsize=8)
    a0.grid(True, alpha=0.3)
    for n, (label, run) in enumerate(portraits[:2]):
        a = fig.add_subplot(gs[n, 1])
        e = run.ch["theta"] - run.ch["theta_model"]
        de = run.ch["theta_rate"] - run.ch["theta_model_rate"]
        sc = a.scatter(e * 1e3, de, c=run.t, s=0.3, cmap="viridis")
        a.plot(e[-1] * 1e3, de[-1], "r+", ms=10)
        fig.colorbar(sc, ax=a, label="time [s]")
        a.set_xlabel("error theta - theta_d [mrad]")
        a.set_ylabel("error rate [rad/s]")
        a.set_title(f"error phase portrait ([CL] Fig. 17): {label}", fontsize=9)
        a.grid(True, alpha=0.3)
    return _save(fig, path)


def damping_figure(rows: list[dict[str, Any]], path: str | Path,
                   plant_curve: tuple[np.ndarray, np.ndarray] | None = None) -> Path:  # fmt: skip
    """The damping sweep: decay rate of the model stick's oscillation, predicted (describing
    function, aircraft loop measured on JSBSim) against the twin; the plant's amplitude
    following the model's, against the current limit's describing function
    (``plant_curve``: model amplitudes and the predicted plant amplitudes)."""
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    osc = [r for r in rows if r["zeta"] < 0.5]
    pred = np.array([r["decay_pred_1_s"] for r in osc])
    twin = np.array([r["decay_twin_1_s"] for r in osc])
    a0.loglog(pred, twin, "o")
    undamped = [r for r in osc if r["kh_delta_dot_s"] == 0.0 and r["damping_n_m_s_rad"] == 0.0]
    for r, x, y in zip(osc, pred, twin, strict=True):
        if r in undamped:
            continue
        a0.annotate(f"Kh {r['kh_delta_dot_s']:.2g} s, C {r['damping_n_m_s_rad']:.2g}",
                    (x, y), fontsize=7, xytext=(5, -9), textcoords="offset points")  # fmt: skip
    if undamped:
        forces = "/".join(f"{r['force_n']:.0f}" for r in undamped)
        a0.annotate(f"undamped: aircraft loop only\n({forces} N)",
                    (undamped[0]["decay_pred_1_s"], undamped[0]["decay_twin_1_s"]), fontsize=7,
                    xytext=(6, 6), textcoords="offset points")  # fmt: skip
    lo, hi = 0.5 * pred.min(), 2.0 * pred.max()
    a0.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="twin = prediction")
    a0.axvspan(lo, 0.05, color="0.9", label="sustained (decay < 0.05 1/s)")
    a0.set_xlabel("predicted decay rate (c + c_H) / (2 J_d) [1/s]")
    a0.set_ylabel("twin's decay rate [1/s]")
    a0.set_title("model stick after a 0.1 s push (10 N unless noted)", fontsize=10)
    a0.legend(loc="lower right", fontsize=8)
    amp = np.array([r["amplitude_late_rad"] for r in osc])
    a1.plot(amp, [r["plant_late_rad"] for r in osc], "o", label="twin: plant")
    if plant_curve is not None:
        a1.plot(*plant_curve, "k--", lw=0.9, label="describing function (12 A limit)")
    top = max(amp.max(), plant_curve[0].max() if plant_curve is not None else 0.0)
    a1.plot([0, top], [0, top], ":", color="0.5", lw=0.8, label="plant = model")
    a1.set_xlabel("model stick amplitude, late [rad]")
    a1.set_ylabel("plant amplitude, late [rad]")
    a1.set_title("the plant following the model stick's oscillation", fontsize=10)
    a1.legend(loc="upper left", fontsize=8)
    for a in (a0, a1):
        a.grid(True, alpha=0.3, which="both")
    return _save(fig, path)


def transient_figure(run: Any, div_plant: Any, div_model: Any, section: tuple,
                     f0_hz: float, path: str | Path) -> Path:  # fmt: skip
    """The transient after a short push on the undamped model stick: time histories, the
    spectra, the separation of two runs whose pushes differ by 1e-9 (largest Lyapunov
    exponent estimate) and the Poincare section of the plant at the model's upward zero
    crossings."""
    t = run.t
    fig, ax = plt.subplots(2, 2, figsize=(13, 8), constrained_layout=True)
    a = ax[0, 0]
    a.plot(t, run.ch["theta_model"], "k", lw=0.6, label="model theta_d")
    a.plot(t, run.ch["theta"], lw=0.6, label="plant theta")
    a2 = a.twinx()
    a2.plot(t, run.ch["current"], color="tab:red", lw=0.3, alpha=0.5)
    a2.set_ylabel("current [A]", color="tab:red")
    a.set_xlabel("time [s]")
    a.set_ylabel("[rad]")
    a.set_title(f"{run.scenario.name}: short push, no elevator or stick damping", fontsize=10)
    a.legend(loc="upper right", fontsize=8)
    a = ax[0, 1]
    sel = t > run.scenario.stations[0].pilot.start_s + 0.3
    for name, lab in (("theta_model", "model"), ("theta", "plant")):
        x = run.ch[name][sel] - np.mean(run.ch[name][sel])
        p = np.abs(np.fft.rfft(x * np.hanning(len(x)))) ** 2
        f = np.fft.rfftfreq(len(x), t[1] - t[0])
        a.semilogy(f, p / p.max(), lw=0.7, label=lab)
    a.set_xlim(0, 12 * f0_hz)
    a.set_ylim(1e-14, 2)
    a.set_xlabel("frequency [Hz]")
    a.set_ylabel("power (normalised)")
    a.set_title(f"spectra: lines at f0 = {f0_hz:.3f} Hz and its harmonics", fontsize=10)
    a.legend(fontsize=8)
    a = ax[1, 0]
    for dv, lab in ((div_plant, "plant"), (div_model, "model")):
        line = a.semilogy(dv.t, dv.d, lw=0.5, alpha=0.6)[0]
        a.semilogy(dv.t_env, dv.d_env, "o-", ms=2, lw=1, color=line.get_color(),
                   label=f"{lab}: envelope slope {dv.exponent_1_s:.2g} 1/s")  # fmt: skip
    a.set_xlabel("time [s]")
    a.set_ylabel("separation [rad]")
    a.set_title("two runs, pushes differing by 1e-9: no exponential divergence", fontsize=10)
    a.legend(fontsize=8)
    a = ax[1, 1]
    ts, xs, vs = section
    sc = a.scatter(xs, vs, c=ts, s=12, cmap="viridis")
    fig.colorbar(sc, ax=a, label="time [s]")
    a.set_xlabel("plant theta [rad]")
    a.set_ylabel("plant rate [rad/s]")
    a.set_title("Poincare section at the model's upward zero crossings", fontsize=10)
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    return _save(fig, path)


def mismatch_figure(rows: list[dict[str, Any]], path: str | Path,
                    limit_a: float = 12.0) -> Path:  # fmt: skip
    """Tracking error and current against the ratio of the plant's passive feel to the
    aircraft stick's, with and without the friction observer; the current the inversion
    would need to track exactly."""
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    for comp, mk in (("observer", "o-"), ("none", "s--")):
        rs = [r for r in rows if r["compensation"] == comp]
        x = [max(r["ratio"], 0.1) for r in rs]
        a0.semilogx(x, [1e3 * r["error_rms_rad"] for r in rs], mk, label=f"friction: {comp}")
        a1.semilogx(x, [r["current_rms_a"] for r in rs], mk, label=f"twin, friction: {comp}")
    rs = [r for r in rows if r["compensation"] == "observer"]
    a1.semilogx([max(r["ratio"], 0.1) for r in rs], [r["current_need_rms_a"] for r in rs], "k:",
                label="needed to track (clipped at the limit)")  # fmt: skip
    a1.axhline(limit_a, color="tab:red", lw=0.8, ls=":", label="amplifier limit")
    a0.set_yscale("log")
    a0.set_ylabel("tracking error RMS [mrad]")
    a1.set_ylabel("current RMS [A]")
    for a in (a0, a1):
        a.set_xlabel("plant feel / aircraft stick feel (K1, K2, C; 0 plotted at 0.1)")
        a.grid(True, alpha=0.3, which="both")
        a.legend(fontsize=8)
    a0.set_title("[CL]: mismatched passive feel, 60 N for 2 s", fontsize=10)
    return _save(fig, path)


def phenomena_figures(ph: dict[str, Any], out: str | Path) -> list[Path]:
    """The four figures of :func:`twin.analysis.loader_study.phenomena` into ``out``."""
    out = Path(out)
    tr = ph["transient"]
    return [
        stability_figure(ph["stability"], ph["portraits"], out / "stability_map.png",
                         ray_k=ph["ray_k"]),
        damping_figure(ph["sweep"], out / "damping_sweep.png", ph["plant_curve"]),
        transient_figure(tr["run"], tr["div_plant"], tr["div_model"], tr["section"],
                         tr["f0_hz"], out / "transient.png"),
        mismatch_figure(ph["mismatch"], out / "mismatch.png",
                        ph["loop"].current_limit_a),
    ]  # fmt: skip
