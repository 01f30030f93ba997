r"""The control loader's phenomena measured on the twin ([CL], SPEC 3), against the
predictions of :mod:`twin.analysis.loader`: the twin's verdicts on the error dynamics' stability
([CL] Fig. 17) and its limit cycle at the current limit, the damping sweep of the model stick
after a short push, the transient before the sustained oscillation (spectrum, divergence of
nearby runs, Poincare section), the mismatched passive feel and the analytic checks of the
stick, with their Markdown tables. ``scripts/loader_phenomena.py`` prints them all;
``tests/physics/test_loader_phenomena.py`` pins them.

Every run is a twin run of a shipped ``kind = "stick"`` scenario with overrides (in a temporary
directory); the loader's supervisor is switched off where the phenomenon would trip it, and
each such place says so.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twin.analysis.loader import (
    FRICTIONLESS,
    PASSIVE,
    LoaderLoop,
    critical_ray_gain,
    decay_rate,
    discrete_damping_ratio,
    dominant_frequency,
    growth_rate,
    harmonic,
    limit_cycle_search,
    line_spectrum_fraction,
    loader_loop,
    log_decrement_damping,
    model_stick_prediction,
    observer_step,
    poincare_section,
    pulse_amplitude,
    saturated_cycle,
)
from twin.controllers.loader import MODEL_STICK_TRAVEL_RAD

__all__ = [
    "DAMPING_CASES",
    "MISMATCH_RATIOS",
    "SATURATION_GAINS",
    "SUSTAINED_1_S",
    "VERDICT_BAND_1_S",
    "VERDICT_SCENARIO",
    "StabilityMap",
    "StickRun",
    "analytic_checks",
    "check_log_decrement",
    "check_observer_step",
    "check_sine_tracking",
    "damping_case",
    "damping_sweep",
    "divergence",
    "format_checks",
    "format_damping",
    "format_limit_cycle",
    "format_mismatch",
    "format_saturation",
    "format_stability",
    "format_transient",
    "mismatch_case",
    "mismatch_table",
    "phenomena",
    "run_stick",
    "saturated_cycle_twin",
    "saturation_table",
    "sine_tracking",
    "stability_map",
    "transient",
    "twin_verdict",
]


# -- Fig. 17: the stability map and the twin's verdicts ----------------------------------------
#: the twin's verdict runs: a weak short push (10 N, 0.1 s from 0.02 s) on ``VERDICT_SCENARIO``
#: with the supervisor off, judged over ``VERDICT_WINDOW_S`` after the push
VERDICT_SCENARIO = "stick-weak-short"
VERDICT_PUSH = {"pilot.force_n": 10.0, "pilot.start_s": 0.02, "pilot.duration_s": 0.1}
VERDICT_WINDOW_S = 0.1
VERDICT_DURATION_S = 1.0
#: an unstable mode growing slower than this cannot rise from the push's transient (about
#: 1e-5 rad of tracking error) to the current limit (about 1e-3 rad) within the run's 0.88 s
#: after the push: ln(100) / 0.88 s. Between rho = 1 and this growth the twin's verdict may be
#: "stable" (too slow to show); elsewhere it must agree with the prediction.
VERDICT_BAND_1_S = math.log(100.0) / (VERDICT_DURATION_S - 0.12)


@dataclass(frozen=True)
class StickRun:
    """A finished twin run of the loader: its scenario, summary and the stick's channels
    (``time`` and the ``stick.*`` channels as arrays, without the prefix)."""

    scenario: Any
    summary: dict[str, Any]
    ch: dict[str, np.ndarray]

    @property
    def t(self) -> np.ndarray:
        return self.ch["time"]


def run_stick(scenario: str, overrides: dict[str, Any] | None = None,
              out_dir: str | Path | None = None) -> StickRun:  # fmt: skip
    """Run a loader scenario with overrides (in a temporary directory unless ``out_dir``)
    and keep its channels in memory."""
    from twin.api import run
    from twin.config import load_scenario

    sc = load_scenario(scenario, overrides or {})
    with tempfile.TemporaryDirectory(prefix="twin-loader-") as tmp:
        out = run(sc, out_dir=out_dir if out_dir is not None else tmp)
        res = out.results
        name = sc.stations[0].name
        ch = {"time": np.asarray(res.time)}
        for key in res.as_dict():
            if key.startswith(name + "."):
                ch[key[len(name) + 1 :]] = np.asarray(res[key])
    return StickRun(sc, out.summary, ch)


def twin_verdict(kp_1_s2: float, kd_1_s: float, scenario: str = VERDICT_SCENARIO,
                 overrides: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """Run the twin at gains (Kp, Kd) after a weak short push (its supervisor off: unstable
    gains would trip it) and judge its error dynamics:
    unstable when the run diverges or the current sits at its limit for more than 5 % of the
    last ``VERDICT_WINDOW_S`` (the push itself asks for about 2 A of the 12 A: only a growing
    error saturates the amplifier; the limit then holds it in a limit cycle).

    Returns a dict: ``kp_1_s2``, ``kd_1_s``, ``stable`` (bool), ``error_early_rad`` and
    ``error_late_rad`` (RMS of theta - theta_d after the push and at the end),
    ``saturated_late`` (fraction), ``status`` (of the run).
    """
    over = {"loader.kp_1_s2": float(kp_1_s2), "loader.kd_1_s": float(kd_1_s),
            "run.duration_s": VERDICT_DURATION_S, "run.log_rate_hz": 10000.0,
            "loader_safety.enabled": False, **VERDICT_PUSH, **(overrides or {})}  # fmt: skip
    r = run_stick(scenario, over)
    t, e, i = r.t, r.ch["theta"] - r.ch["theta_model"], r.ch["current"]
    push_end = over["pilot.start_s"] + over["pilot.duration_s"]
    early = (t >= push_end) & (t < push_end + VERDICT_WINDOW_S)
    late = t >= t[-1] - VERDICT_WINDOW_S
    lim = r.scenario.stations[0].stick.current_limit_a
    sat = float(np.mean(np.abs(i[late]) >= lim * (1.0 - 1e-9)))
    e_early = float(np.sqrt(np.mean(e[early] ** 2)))
    e_late = float(np.sqrt(np.mean(e[late] ** 2)))
    finished = r.summary["status"] == "completed"
    return {
        "kp_1_s2": float(kp_1_s2),
        "kd_1_s": float(kd_1_s),
        "stable": bool(finished and sat <= 0.05),
        "error_early_rad": e_early,
        "error_late_rad": e_late,
        "saturated_late": sat,
        "status": r.summary["status"],
    }


@dataclass(frozen=True)
class Divergence:
    """Two runs from pushes differing by ``epsilon`` (relative): ``t`` [s] and the separation
    ``d`` [rad] of a state (angle and rate / (2 pi f0)) after the push; ``t_env``/``d_env``
    its envelope (maximum over windows of two periods); ``exponent_1_s`` the least-squares
    slope of the envelope's logarithm (the largest-Lyapunov-exponent estimate: chaos shows a
    positive one of the order of the oscillation's rate) and ``power`` its slope against
    ln t (a phase drift, as on a periodic or quasi-periodic orbit, grows as a power)."""

    t: np.ndarray
    d: np.ndarray
    t_env: np.ndarray
    d_env: np.ndarray
    exponent_1_s: float
    power: float
    epsilon: float


def divergence(scenario: str, overrides: dict[str, Any], epsilon: float = 1e-9,
               channel: str = "theta") -> Divergence:  # fmt: skip
    """Run a loader scenario twice, the second with the pilot's force times (1 + epsilon), and
    measure how the two trajectories of ``channel`` separate after the push."""
    from twin.config import load_scenario

    sc = load_scenario(scenario, overrides)
    p = sc.stations[0].pilot
    a = run_stick(scenario, overrides)
    b = run_stick(scenario, {**overrides, "pilot.force_n": p.force_n * (1.0 + epsilon)})
    t = a.t
    after = t > p.start_s + p.duration_s + 0.2
    f0 = dominant_frequency(t[after], a.ch["theta_model"][after])
    rate = channel + "_rate"
    da = a.ch[channel] - b.ch[channel]
    dr = (a.ch[rate] - b.ch[rate]) / (2 * math.pi * f0)
    d = np.hypot(da, dr)[after]
    ta = t[after]
    w = 2.0 / f0
    edges = np.arange(ta[0], ta[-1] - w + 1e-12, w)
    t_env = edges + 0.5 * w
    d_env = np.array([np.max(d[(ta >= e) & (ta < e + w)]) for e in edges])
    good = d_env > 0
    expo = float(np.polyfit(t_env[good], np.log(d_env[good]), 1)[0])
    power = float(np.polyfit(np.log(t_env[good]), np.log(d_env[good]), 1)[0])
    return Divergence(ta, d, t_env, d_env, expo, power, epsilon)


# -- tables ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StabilityMap:
    """The predicted stability of the error dynamics on a (Kp, Kd) grid and the twin's
    verdicts on another: ``kp``/``kd`` [1/s^2, 1/s] and ``rho`` (spectral radius) of the
    prediction; ``verdicts`` the :func:`twin_verdict` dicts, each with its predicted
    ``growth_1_s``, ``predicted_stable`` and ``in_band``."""

    kp: np.ndarray
    kd: np.ndarray
    rho: np.ndarray
    verdicts: list[dict[str, Any]]
    band_1_s: float

    def agreement(self) -> tuple[int, int, int]:
        """(agreeing, judged outside the band, in the band) verdicts."""
        out = [v for v in self.verdicts if not v["in_band"]]
        agree = sum(v["stable"] == v["predicted_stable"] for v in out)
        return agree, len(out), len(self.verdicts) - len(out)


def stability_map(scenario: str = VERDICT_SCENARIO, kp_1_s2: Any = None, kd_1_s: Any = None,
                  verdict_kp: Any = (), verdict_kd: Any = ()) -> StabilityMap:  # fmt: skip
    """[CL] Fig. 17: the spectral radius on a fine grid (default Kp 10..1e8 1/s^2, Kd 0.1..1e5
    1/s, log-spaced) and the twin's verdict at every (Kp, Kd) of ``verdict_kp`` x
    ``verdict_kd``."""
    from twin.config import load_scenario

    loop = loader_loop(load_scenario(scenario))
    kp = np.logspace(1, 8, 141) if kp_1_s2 is None else np.asarray(kp_1_s2, float)
    kd = np.logspace(-1, 5, 121) if kd_1_s is None else np.asarray(kd_1_s, float)
    rho = loop.spectral_radius(kp[None, :], kd[:, None])
    verdicts = []
    for d in np.atleast_1d(verdict_kd):
        for p in np.atleast_1d(verdict_kp):
            v = twin_verdict(p, d, scenario)
            g = float(growth_rate(loop, p, d))
            v.update(growth_1_s=g, predicted_stable=g < 0.0,
                     in_band=0.0 <= g < VERDICT_BAND_1_S)  # fmt: skip
            verdicts.append(v)
    return StabilityMap(kp, kd, rho, verdicts, VERDICT_BAND_1_S)


#: the damping sweep: (hinge-moment damping derivative Kh_delta_dot [s], model stick C
#: [N m s/rad], pilot force [N]) of a 0.1 s push; nominal (0.02 s, 4 N m s/rad) last
DAMPING_CASES = (
    (0.0, 0.0, 10.0), (0.0, 0.0, 30.0), (0.0, 0.0, 60.0),
    (2.0e-5, 0.0, 10.0), (1.0e-4, 0.0, 10.0), (5.0e-4, 0.0, 10.0),
    (0.0, 0.005, 10.0), (0.0, 0.02, 10.0), (0.0, 0.1, 10.0), (0.0, 0.5, 10.0),
    (0.02, 4.0, 10.0),
)  # fmt: skip
#: a decay rate below this [1/s] counts as sustained (the amplitude falls by less than 1/e
#: in 20 s, many times any of the runs)
SUSTAINED_1_S = 0.05


def damping_case(kh_delta_dot_s: float, damping_n_m_s_rad: float, force_n: float,
                 scenario: str = "stick-weak-short", duration_s: float = 4.0,
                 overrides: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """One short push on the model stick with the given elevator and stick damping: the
    prediction (describing function, module page) against the twin (its supervisor off: a
    strong push on an undamped stick trips it on stick rate)."""
    from twin.config import load_scenario

    over = {"model_stick.kh_delta_dot_s": kh_delta_dot_s,
            "model_stick.damping_n_m_s_rad": damping_n_m_s_rad, "pilot.force_n": force_n,
            "run.duration_s": duration_s, "loader_safety.enabled": False,
            **(overrides or {})}  # fmt: skip
    sc = load_scenario(scenario, over)
    st = sc.stations[0]
    r = run_stick(scenario, over)
    t, td, th = r.t, r.ch["theta_model"], r.ch["theta"]
    t0 = st.pilot.start_s + st.pilot.duration_s + 0.1
    after = t >= t0
    qbar = float(np.mean(r.ch["qbar"][after]))
    pred = model_stick_prediction(sc, 0.1, qbar)
    amp_pred = pulse_amplitude(sc, pred)
    pred = model_stick_prediction(sc, amp_pred, qbar)
    f_twin = dominant_frequency(t[after], td[after])
    first = (t >= t0) & (t < t0 + 4.0 / pred.frequency_hz)
    late = t >= t[-1] - 4.0 / pred.frequency_hz
    a_first = 0.5 * float(np.ptp(td[first]))
    a_late = 0.5 * float(np.ptp(td[late]))
    sigma_twin = decay_rate(t, td, t0, pred.frequency_hz)
    # two-point rate over the whole observation: robust where the fit has too few windows
    sigma_span = math.log(max(a_first, 1e-300) / max(a_late, 1e-300)) / (t[-1] - t0)
    loop = loader_loop(sc)
    plant = loop.under_limit(pred.frequency_hz, a_late)
    lim = st.stick.current_limit_a
    return {
        "kh_delta_dot_s": kh_delta_dot_s,
        "damping_n_m_s_rad": damping_n_m_s_rad,
        "force_n": force_n,
        "c_n_m_s_rad": pred.damping_n_m_s_rad,
        "c_aircraft_n_m_s_rad": pred.aircraft_damping_n_m_s_rad,
        "zeta": (pred.damping_n_m_s_rad + pred.aircraft_damping_n_m_s_rad)
        / (2.0 * math.sqrt(pred.stiffness_n_m_rad * st.model_stick.inertia_kg_m2)),
        "decay_pred_1_s": pred.decay_rate_1_s,
        "decay_twin_1_s": sigma_twin,
        "decay_span_1_s": sigma_span,
        "sustained_pred": pred.decay_rate_1_s < SUSTAINED_1_S,
        "sustained_twin": (sigma_twin if math.isfinite(sigma_twin) else sigma_span) < SUSTAINED_1_S,
        "frequency_pred_hz": pred.frequency_hz,
        "frequency_twin_hz": f_twin,
        "amplitude_pred_rad": amp_pred,
        "amplitude_first_rad": a_first,
        "amplitude_late_rad": a_late,
        "plant_late_rad": 0.5 * float(np.ptp(th[late])),
        "plant_pred_rad": plant["theta_rad"],
        "saturated_pred": plant["gain"] < 1.0,
        "saturated_late": float(np.mean(np.abs(r.ch["current"][late]) >= lim * (1 - 1e-9))),
        "qbar_pa": qbar,
    }


def damping_sweep(cases: Any = DAMPING_CASES, duration_s: float = 4.0) -> list[dict[str, Any]]:
    """:func:`damping_case` for every (Kh_delta_dot, C_d, force) of ``cases``."""
    return [damping_case(kh, cd, f, duration_s=duration_s) for kh, cd, f in cases]


#: plant feel / aircraft stick feel (K1, K2 and C together) of the mismatch table
MISMATCH_RATIOS = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)


def mismatch_case(ratio: float, compensation: str = "observer",
                  scenario: str = "stick-strong-long",
                  overrides: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """[CL]'s mismatched passive feel: the loader's stick with ``ratio`` times the aircraft
    stick's K1, K2 and C, the inversion knowing its stick; the twin's tracking error and
    current against the current the inversion would need if the plant tracked the model
    exactly (:math:`i = (J\\ddot\\theta_d + K_1\\theta_d + K_2\\theta_d^3 + C\\dot\\theta_d -
    T_{pm} + \\hat T)/(K_tN)` on the model's own trajectory, which does not depend on the
    plant), saturated where it exceeds the amplifier's limit."""
    from twin.config import load_scenario

    base = load_scenario(scenario, overrides or {}).stations[0].model_stick
    over = {"stick.k1_n_m_rad": ratio * base.k1_n_m_rad,
            "stick.k2_n_m_rad3": ratio * base.k2_n_m_rad3,
            "stick.damping_n_m_s_rad": ratio * base.damping_n_m_s_rad,
            "loader.friction_compensation": compensation, "loader_safety.enabled": False,
            **(overrides or {})}  # fmt: skip
    r = run_stick(scenario, over)
    st = r.scenario.stations[0]
    dt = r.t[1] - r.t[0]
    td, tdd = r.ch["theta_model"], r.ch["theta_model_rate"]
    acc = np.gradient(tdd, dt)
    k, f = st.stick, st.friction
    fric = (f.coulomb_n_m * np.sign(tdd) + f.viscous_n_m_s_rad * tdd
            if compensation != "none" else 0.0)  # fmt: skip
    j = loader_loop(r.scenario).j_kg_m2
    ktn = k.torque_constant_n_m_a * k.gear_ratio
    i_need = (j * acc + k.k1_n_m_rad * td + k.k2_n_m_rad3 * td**3 + k.damping_n_m_s_rad * tdd
              - r.ch["pilot_force_meas"] * k.grip_arm_m + fric) / ktn  # fmt: skip
    lim = k.current_limit_a
    e = r.ch["theta"] - td
    i = r.ch["current"]
    return {
        "ratio": ratio,
        "compensation": compensation,
        "error_rms_rad": float(np.sqrt(np.mean(e**2))),
        "error_peak_rad": float(np.max(np.abs(e))),
        "current_rms_a": float(np.sqrt(np.mean(i**2))),
        "saturated": float(np.mean(np.abs(i) >= lim * (1 - 1e-9))),
        "current_need_rms_a": float(np.sqrt(np.mean(np.clip(i_need, -lim, lim) ** 2))),
        "current_need_peak_a": float(np.max(np.abs(i_need))),
        "saturated_need": float(np.mean(np.abs(i_need) >= lim)),
    }


def mismatch_table(ratios: Any = MISMATCH_RATIOS, scenario: str = "stick-strong-long",
                   compensations: Any = ("observer", "none")) -> list[dict[str, Any]]:  # fmt: skip
    """:func:`mismatch_case` for every ratio, with and without the friction observer."""
    return [mismatch_case(x, c, scenario) for c in compensations for x in ratios]


# -- Markdown tables ---------------------------------------------------------------------------
def _g(x: float, fmt: str = ".3g") -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def format_stability(smap: StabilityMap, loop: LoaderLoop) -> str:
    """The verdict grid as a Markdown table (one row per Kd, one column per Kp): 'S'/'U' the
    twin's verdict, lower case inside the band, '!' where it disagrees with the prediction."""
    kps = sorted({v["kp_1_s2"] for v in smap.verdicts})
    kds = sorted({v["kd_1_s"] for v in smap.verdicts})
    cell = {(v["kp_1_s2"], v["kd_1_s"]): v for v in smap.verdicts}
    lines = ["| Kd [1/s] \\ Kp [1/s^2] | " + " | ".join(f"{p:.3g}" for p in kps) + " |",
             "|---|" + "---|" * len(kps)]  # fmt: skip
    for d in kds:
        row = []
        for p in kps:
            v = cell[(p, d)]
            c = "S" if v["stable"] else "U"
            if v["in_band"]:
                c = c.lower()
            elif v["stable"] != v["predicted_stable"]:
                c = "!" + c
            row.append(c)
        lines.append(f"| {d:.3g} | " + " | ".join(row) + " |")
    agree, judged, band = smap.agreement()
    k = critical_ray_gain(loop)
    lines += [
        "",
        f"agreement: {agree} of {judged} verdicts outside the band ({100.0 * agree / judged:.1f} %)"
        f"; {band} inside the band (predicted growth 0 to {smap.band_1_s:.3g} 1/s)",
        f"[CL]'s gains (Kp {loop.kp_1_s2:.4g}, Kd {loop.kd_1_s:.4g}): rho = "
        f"{float(loop.spectral_radius(loop.kp_1_s2, loop.kd_1_s)):.6f}; scaled along "
        f"Kp = 400 k^2, Kd = 12 k the error dynamics turns unstable at k = {k:.4g} "
        f"(Kp {400 * k * k:.4g}, Kd {12 * k:.4g})",
    ]
    return "\n".join(lines)


def format_damping(rows: list[dict[str, Any]]) -> str:
    """The damping sweep as a Markdown table."""
    head = ("| Kh_ddot [s] | C_d [N m s/rad] | push [N] | c + c_H [N m s/rad] | zeta | "
            "decay pred / twin [1/s] | verdict pred / twin | f DF / twin [Hz] | "
            "amplitude pred / twin [rad] | late: model / plant [rad] | plant DF [rad] | "
            "late saturated |")  # fmt: skip
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        osc = r["zeta"] < 0.5
        v = (
            ("sustained" if r["sustained_pred"] else "decays")
            + " / "
            + ("sustained" if r["sustained_twin"] else "decays")
        )
        dec = (f"{_g(r['decay_pred_1_s'], '.4g')} / {_g(r['decay_twin_1_s'], '.4g')}"
               if osc else "overdamped")  # fmt: skip
        freq = (f"{r['frequency_pred_hz']:.4f} / {r['frequency_twin_hz']:.4f}"
                if osc else "-")  # fmt: skip
        amp = f"{r['amplitude_pred_rad']:.4f} / {r['amplitude_first_rad']:.4f}" if osc else "-"
        lines.append(
            f"| {r['kh_delta_dot_s']:.3g} | {r['damping_n_m_s_rad']:.3g} | {r['force_n']:.0f} | "
            f"{r['c_n_m_s_rad'] + r['c_aircraft_n_m_s_rad']:.4g} | {r['zeta']:.3g} | {dec} | "
            f"{v} | {freq} | {amp} | {r['amplitude_late_rad']:.3g} / "
            f"{r['plant_late_rad']:.3g} | {r['plant_pred_rad']:.3g} | "
            f"{100 * r['saturated_late']:.0f} % |"
        )
    return "\n".join(lines)


def format_limit_cycle(lc: dict[str, float]) -> str:
    """The describing function's verdict on a limit cycle of the undamped model stick."""
    return (
        f"describing function: the aircraft loop's damping c_H is positive below "
        f"{lc['frequency_hz']:.3f} Hz and changes sign there; the cubic spring would bring the "
        f"undamped stick mode ({lc['stick_frequency_hz']:.3f} Hz) to it only at an amplitude of "
        f"{lc['amplitude_rad']:.3g} rad, {lc['amplitude_rad'] / MODEL_STICK_TRAVEL_RAD:.0f} "
        f"times the model stick's {MODEL_STICK_TRAVEL_RAD} rad stops. Within the stops c + c_H "
        "> 0 at every amplitude: no limit cycle (isolated periodic orbit); without structural "
        "damping the oscillation decays at c_H / (2 J_d), its amplitude set by the push."
    )


def format_mismatch(rows: list[dict[str, Any]]) -> str:
    """The mismatch table as Markdown."""
    lines = ["| plant / aircraft feel | friction compensation | error RMS [mrad] | "
             "error peak [mrad] | current RMS [A] | saturated | needed current RMS / peak "
             "[A] | needed beyond the limit |", "|" + "---|" * 8]  # fmt: skip
    for r in rows:
        lines.append(
            f"| {r['ratio']:.3g} | {r['compensation']} | {1e3 * r['error_rms_rad']:.3g} | "
            f"{1e3 * r['error_peak_rad']:.3g} | {r['current_rms_a']:.3g} | "
            f"{100 * r['saturated']:.0f} % | {r['current_need_rms_a']:.3g} / "
            f"{r['current_need_peak_a']:.3g} | {100 * r['saturated_need']:.0f} % |"
        )
    return "\n".join(lines)


def sine_tracking(scenario: str = "stick-weak-short", force_n: float = 2.0,
                  duration_s: float = 2.0) -> dict[str, Any]:  # fmt: skip
    """The inversion's tracking error for a small sine of the model stick, twin against the
    linear prediction (:meth:`LoaderLoop.error_response`): the model stick without damping
    rings after a short push of ``force_n`` [N] as a nearly pure sine; the stick without
    friction (the loop is then linear); the error's first harmonic per the model's."""
    over = {**FRICTIONLESS, "model_stick.kh_delta_dot_s": 0.0,
            "model_stick.damping_n_m_s_rad": 0.0, "pilot.force_n": force_n,
            "run.duration_s": duration_s, "run.log_rate_hz": 10000.0}  # fmt: skip
    r = run_stick(scenario, over)
    t = r.t
    sel = t > t[-1] - 1.0
    f = dominant_frequency(t[sel], r.ch["theta_model"][sel])
    # whole periods, for a clean harmonic
    n = int((t[sel][-1] - t[sel][0]) * f)
    sel = sel & (t >= t[-1] - n / f)
    model = harmonic(t[sel], r.ch["theta_model"][sel], f)
    err = harmonic(t[sel], (r.ch["theta"] - r.ch["theta_model"])[sel], f)
    pred = complex(loader_loop(r.scenario).error_response(f)[0])
    return {"frequency_hz": f, "amplitude_rad": abs(model), "twin": err / model,
            "predicted": pred}  # fmt: skip


def saturated_cycle_twin(kp_1_s2: float, kd_1_s: float, scenario: str = VERDICT_SCENARIO,
                         duration_s: float = 1.0) -> dict[str, float]:  # fmt: skip
    """The twin's limit cycle at unstable gains: frequency [Hz] and first-harmonic amplitude
    [rad] of the tracking error over the last 0.5 s, and the fraction of it the current is at
    its limit."""
    over = {"loader.kp_1_s2": float(kp_1_s2), "loader.kd_1_s": float(kd_1_s),
            "run.duration_s": duration_s, "run.log_rate_hz": 10000.0,
            "loader_safety.enabled": False, **VERDICT_PUSH}  # fmt: skip
    r = run_stick(scenario, over)
    t = r.t
    sel = t >= t[-1] - 0.5
    e = (r.ch["theta"] - r.ch["theta_model"])[sel]
    f = dominant_frequency(t[sel], e)
    lim = r.scenario.stations[0].stick.current_limit_a
    sat = float(np.mean(np.abs(r.ch["current"][sel]) >= lim * (1 - 1e-9)))
    return {"frequency_hz": f, "error_amplitude_rad": abs(harmonic(t[sel], e, f)),
            "saturated": sat}  # fmt: skip


def transient(scenario: str = "stick-low-damping",
              overrides: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """The oscillation after a short push on the undamped model stick, characterised: the
    run, its frequency ``f0_hz``, the fraction of the variance in the lines of f0 and its
    harmonics (model, plant, current), the divergence of two runs whose pushes differ by
    1e-9 (plant and model), the Poincare section of the plant at the model's upward zero
    crossings and the spread of its last 10 points against the plant's amplitude."""
    over = {"loader_safety.enabled": False, **(overrides or {})}
    run = run_stick(scenario, over)
    t = run.t
    p = run.scenario.stations[0].pilot
    after = t >= p.start_s + p.duration_s + 0.2
    f0 = dominant_frequency(t[after], run.ch["theta_model"][after])
    lines = {name: line_spectrum_fraction(t[after], run.ch[name][after], f0)
             for name in ("theta_model", "theta", "current")}  # fmt: skip
    section = poincare_section(t, run.ch["theta_model"], run.ch["theta"], run.ch["theta_rate"])
    _, xs, vs = section
    late = slice(-10, None)
    amp = 0.5 * float(np.ptp(run.ch["theta"][after]))
    spread = float(np.hypot(np.std(xs[late]), np.std(vs[late]) / (2 * math.pi * f0)))
    return {
        "run": run,
        "f0_hz": f0,
        "line_fraction": lines,
        "div_plant": divergence(scenario, over, channel="theta"),
        "div_model": divergence(scenario, over, channel="theta_model"),
        "section": section,
        "section_spread_rad": spread,
        "plant_amplitude_rad": amp,
    }


def format_transient(tr: dict[str, Any]) -> str:
    """The transient's characterisation as Markdown."""
    lf = tr["line_fraction"]
    dp, dm = tr["div_plant"], tr["div_model"]
    ts = tr["section"][0]
    return "\n".join([
        f"oscillation at f0 = {tr['f0_hz']:.4f} Hz; variance in the lines of f0 and its "
        f"harmonics: model {100 * lf['theta_model']:.4f} %, plant {100 * lf['theta']:.4f} %, "
        f"current {100 * lf['current']:.4f} %",
        f"two runs, pushes differing by {dp.epsilon:g} (relative): the envelope of the plant's "
        f"separation goes {dp.d_env[0]:.3g} -> {dp.d_env[-1]:.3g} rad over "
        f"{dp.t_env[-1] - dp.t_env[0]:.3g} s (largest-Lyapunov-exponent estimate, the slope of "
        f"its logarithm: {dp.exponent_1_s:.3g} 1/s, "
        f"{100 * dp.exponent_1_s / (2 * math.pi * tr['f0_hz']):.2g} % of the oscillation's "
        f"2 pi f0); the model's {dm.d_env[0]:.3g} -> {dm.d_env[-1]:.3g} rad "
        f"({dm.exponent_1_s:.3g} 1/s)",
        f"Poincare section (plant at the model's upward zero crossings): {len(ts)} points, the "
        f"last 10 within {1e3 * tr['section_spread_rad']:.3g} mrad of each other, against the "
        f"plant's {1e3 * tr['plant_amplitude_rad']:.3g} mrad amplitude: a period-1 cycle",
        "",
        "not chaotic: a line spectrum, no exponential divergence of nearby runs, a single "
        "point on the section. The oscillation is the undamped model stick's free "
        "oscillation (decaying only through the aircraft loop), which the current-limited "
        "plant follows in a periodic cycle at its 12 A limit.",
    ])  # fmt: skip


def check_log_decrement(damping_n_m_s_rad: float = 0.4) -> dict[str, Any]:
    """The passive stick's damping ratio from the log decrement (motor off, frictionless,
    its damper ``damping_n_m_s_rad``) against C / (2 sqrt(K1 J)) and against the exact value
    of MuJoCo's discrete step (:func:`discrete_damping_ratio`)."""
    over = {**FRICTIONLESS, **PASSIVE, "stick.damping_n_m_s_rad": damping_n_m_s_rad,
            "pilot.force_n": 2.0, "pilot.start_s": 0.0, "pilot.duration_s": 0.01,
            "run.duration_s": 1.5, "run.log_rate_hz": 10000.0}  # fmt: skip
    r = run_stick("stick-weak-long", over)
    loop = loader_loop(r.scenario)
    sel = r.t > 0.05
    zeta = log_decrement_damping(r.t[sel], r.ch["theta"][sel])
    ana = damping_n_m_s_rad / (2.0 * math.sqrt(loop.k1_plant_n_m_rad * loop.j_kg_m2))
    return {"check": "passive damping ratio: log decrement vs C/(2 sqrt(K1 J))", "twin": zeta,
            "analytic": ana, "discrete": discrete_damping_ratio(loop),
            "deviation": zeta / ana - 1.0, "tolerance": 1e-3}  # fmt: skip


def check_observer_step(torque_n_m: float = 0.6) -> dict[str, Any]:
    """The observer's response to a friction step (:func:`observer_step`) against
    T_c (1 - e^(-L t)): the largest deviation [N m] and its bound T_c L h / (2 e)(1 + L h)."""
    from twin.config import load_scenario

    sc = load_scenario("stick-weak-long")
    lo = sc.stations[0].loader.observer_bandwidth_rad_s
    h = sc.run.physics_dt_s
    t, y = observer_step(sc, torque_n_m, 5.0 / lo)
    dev = float(np.max(np.abs(y - torque_n_m * (1.0 - np.exp(-lo * t)))))
    return {"check": f"friction observer: step of {torque_n_m} N m vs T_c(1 - e^(-L t)), "
            "largest deviation [N m]", "twin": dev, "analytic": 0.0, "deviation": dev,
            "tolerance": torque_n_m * lo * h / (2 * math.e) * (1 + lo * h)}  # fmt: skip


def check_sine_tracking() -> dict[str, Any]:
    """The tracking error for a small sine (:func:`sine_tracking`) against the linear
    prediction: |E/theta_d| of both and their complex relative deviation."""
    st = sine_tracking()
    return {"check": f"tracking error per model sine at {st['frequency_hz']:.3f} Hz "
            f"(|E/theta_d|, {1e3 * st['amplitude_rad']:.3g} mrad)", "twin": abs(st["twin"]),
            "analytic": abs(st["predicted"]),
            "deviation": abs(st["twin"] - st["predicted"]) / abs(st["predicted"]),
            "tolerance": 0.01}  # fmt: skip


def analytic_checks() -> list[dict[str, Any]]:
    """The analytic checks of the stick, each with the twin's value, the analytic one, the
    deviation and the tolerance (tests/physics/test_loader_phenomena.py asserts the same)."""
    return [check_log_decrement(), check_observer_step(), check_sine_tracking()]


def format_checks(rows: list[dict[str, Any]]) -> str:
    """The analytic checks as Markdown."""
    lines = ["| check | twin | analytic | deviation | tolerance |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['check']} | {r['twin']:.6g} | {r['analytic']:.6g} | "
                     f"{r['deviation']:.3g} | {r['tolerance']:.3g} |")  # fmt: skip
    return "\n".join(lines)


#: unstable gains of the describing-function table: the large-gains scenario's, the gains
#: that scenario had before (not [CL]'s), a low-Kd and a high-Kd case
SATURATION_GAINS = ((1.0e6, 600.0), (4.0e6, 4.0e3), (1.0e5, 3.0), (1.0e3, 1.0e4))


def saturation_table(gains: Any = SATURATION_GAINS) -> list[dict[str, Any]]:
    """For unstable gains: the predicted growth, the describing function's limit cycle and
    the twin's (:func:`twin.analysis.loader.saturated_cycle`, :func:`saturated_cycle_twin`)."""
    from twin.config import load_scenario

    loop = loader_loop(load_scenario(VERDICT_SCENARIO))
    rows = []
    for kp, kd in gains:
        cyc = saturated_cycle(loop.with_gains(kp, kd))
        rows.append({"kp_1_s2": kp, "kd_1_s": kd, "growth_1_s": float(growth_rate(loop, kp, kd)),
                     "predicted": cyc, "twin": saturated_cycle_twin(kp, kd)})  # fmt: skip
    return rows


def format_saturation(rows: list[dict[str, Any]]) -> str:
    """The describing-function table as Markdown."""
    lines = ["| Kp [1/s^2] | Kd [1/s] | growth [1/s] | DF: f [Hz], error [mrad] | "
             "twin: f [Hz], error [mrad], saturated |", "|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        c, tw = r["predicted"], r["twin"]
        lines.append(f"| {r['kp_1_s2']:.3g} | {r['kd_1_s']:.3g} | {r['growth_1_s']:.4g} | "
                     f"{c.frequency_hz:.4g}, {1e3 * c.error_amplitude_rad:.3g} | "
                     f"{tw['frequency_hz']:.4g}, {1e3 * tw['error_amplitude_rad']:.3g}, "
                     f"{100 * tw['saturated']:.0f} % |")  # fmt: skip
    return "\n".join(lines)


def phenomena(quick: bool = False) -> dict[str, Any]:
    """Everything ``scripts/loader_phenomena.py`` shows: the stability map with the twin's
    verdicts (22 x 18 gains; ``quick``: 6 x 5), the Fig. 17 portraits, the describing-function
    table of unstable gains, the damping sweep, the transient, the mismatch table and the
    analytic checks; ``tables`` the Markdown (title, text) pairs."""
    from twin.config import load_scenario

    loop = loader_loop(load_scenario(VERDICT_SCENARIO))
    n_p, n_d = (6, 5) if quick else (22, 18)
    smap = stability_map(verdict_kp=np.logspace(2, 7, n_p), verdict_kd=np.logspace(0, 4.6, n_d))
    inside = run_stick(VERDICT_SCENARIO, {"run.log_rate_hz": 10000.0, "run.duration_s": 1.0})
    outside = run_stick("stick-large-gains", {"run.log_rate_hz": 10000.0})
    big = outside.scenario.stations[0].loader
    portraits = [
        (f"Kp 400, Kd 12, rho {float(loop.spectral_radius(400.0, 12.0)):.5f}", inside),
        (f"Kp {big.kp_1_s2:.3g}, Kd {big.kd_1_s:.3g}, rho "
         f"{float(loop.spectral_radius(big.kp_1_s2, big.kd_1_s)):.5f}", outside),
    ]  # fmt: skip
    sat = saturation_table(SATURATION_GAINS[:1] if quick else SATURATION_GAINS)
    sweep = damping_sweep(DAMPING_CASES[:2] + DAMPING_CASES[-1:] if quick else DAMPING_CASES)
    f0 = sweep[0]["frequency_pred_hz"]
    amps = np.linspace(0.0, MODEL_STICK_TRAVEL_RAD, 36)
    curve = (amps, np.array([loop.under_limit(f0, a)["theta_rad"] for a in amps]))
    lc = limit_cycle_search(load_scenario("stick-low-damping"))
    tr = transient("stick-low-damping", {"run.duration_s": 3.0 if quick else 6.0})
    mm = mismatch_table((0.5, 1.0, 8.0) if quick else MISMATCH_RATIOS)
    checks = analytic_checks()
    tables = [
        ("Error dynamics: predicted stability and the twin's verdicts ([CL] Fig. 17)",
         format_stability(smap, loop)),
        ("Unstable gains: the limit cycle the current limit holds (describing function vs twin)",
         format_saturation(sat)),
        ("Model stick after a 0.1 s push: damping sweep (describing function vs twin)",
         format_damping(sweep) + "\n\n" + format_limit_cycle(lc)),
        ("The transient before the sustained oscillation (stick-low-damping)",
         format_transient(tr)),
        ("Mismatched passive feel (stick-strong-long: 60 N for 2 s)", format_mismatch(mm)),
        ("Analytic checks of the stick", format_checks(checks)),
    ]  # fmt: skip
    return {"loop": loop, "stability": smap, "ray_k": critical_ray_gain(loop),
            "portraits": portraits, "limit_cycle": lc, "saturation": sat, "sweep": sweep,
            "plant_curve": curve, "transient": tr, "mismatch": mm, "checks": checks,
            "tables": tables}  # fmt: skip
