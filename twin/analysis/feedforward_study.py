r"""Studies of the feed-forward link ([AL] 6.1.3, Figures 20 and 21): tuning its gain and bias on
a slow sine, the force error of mismatched DUT models, and the SHA model's command delay.

Equation page
-------------
**Gain and bias tuning** ([AL] 6.1.3, Figure 20: "applying a rather slow sine wave command
signal at the DUT ... the feed-forward link's contribution is slightly tuned by varying the gain
so that the feedback control signal is minimised. The feed-forward signal is also slightly
biased to compensate for a small asymmetry in the servo valve"). The valve command of a run is
:math:`u = u_{fb} + u_{ff}` with :math:`u_{ff} = k\,p(t) + b`, :math:`p` the inverse flow
curve's output (:mod:`twin.controllers.feedforward`). Over the run after its start-up transient,
the gain and bias that make :math:`u_{ff}` closest to the command the valve actually needed are
the least-squares solution of

.. math:: \min_{k', b'} \sum_t \big(u(t) - k' p(t) - b'\big)^2,

the feedback command of the run repeated with :math:`(k', b')` if the loop needed the same
command. It does not quite (the force errors change with the link), so the run is repeated with
the new values until they settle (:func:`tune_feedforward`): a fixed-point iteration, each step a
full nonlinear run of the twin.

**Mismatch** ([AL] Figure 21). The DUT model of the link is made wrong on purpose: each
parameter scaled by :math:`1 + \epsilon`, :math:`\epsilon \in \{\pm 0.1, \pm 0.2, \pm 0.3\}`,
one at a time (inertia :math:`J_m`, friction :math:`B`, bandwidth: the EMA model's position-loop
gain :math:`K_x`; the SHA model's :math:`\omega`), and the force error of a DUT step tabulated
(:func:`mismatch_table`).

**Command delay** ([AL] 6.1.3: "slightly delaying the command signal to the speed estimator
model. This was applied for the SHA side by 5 ms"): the force error of the SHA-side DUT step
and sine against the delay (:func:`delay_table`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from twin.core.errors import TwinError

__all__ = [
    "DELAYS_S",
    "MISMATCH_ERRORS",
    "MISMATCH_PARAMETERS",
    "FeedForwardTuning",
    "delay_table",
    "feedback_command",
    "format_delay_table",
    "format_mismatch_table",
    "format_tuning",
    "mismatch_table",
    "tune_feedforward",
]


def _run(name: str, overrides: dict[str, Any], out: Path) -> tuple[Any, Any]:
    from twin.api import run as run_scenario

    run = run_scenario(name, overrides, out)
    if run.summary["status"] != "completed":
        raise TwinError(f"{name} with {overrides}: {run.summary['status']}: "
                        f"{run.summary.get('message', '')}")  # fmt: skip
    return run, run.results


def feedback_command(res: Any, station: str, t_from_s: float = 0.0) -> dict[str, np.ndarray]:
    """The valve command ``u``, its feed-forward part ``u_ff`` and feedback part ``u_fb`` [1] of a
    run's station from ``t_from_s`` [s] on."""
    sel = res.time >= t_from_s
    u = np.asarray(res[f"{station}.valve_cmd"])[sel]
    uff = np.asarray(res[f"{station}.valve_cmd_ff"])[sel]
    return {"u": u, "u_ff": uff, "u_fb": u - uff, "t": res.time[sel]}


@dataclasses.dataclass(frozen=True)
class FeedForwardTuning:
    """Result of :func:`tune_feedforward`: the tuned gain and bias and one row per run.

    ``rows``: dicts with ``gain``, ``bias`` [1] of the run, its RMS feedback command
    ``u_fb_rms`` and RMS valve command ``u_rms`` [1] over the evaluated window, and its RMS force
    error ``force_error_rms_n`` [N] (reference minus load cell over the window).
    """

    scenario: str
    gain: float
    bias: float
    rows: tuple[dict[str, float], ...]

    @property
    def first(self) -> dict[str, float]:
        return self.rows[0]

    @property
    def last(self) -> dict[str, float]:
        return self.rows[-1]


def tune_feedforward(
    name: str,
    out_dir: str | Path,
    *,
    overrides: dict[str, Any] | None = None,
    gain: float | None = None,
    bias: float | None = None,
    settle_s: float = 0.5,
    iterations: int = 4,
    tol_gain: float = 2e-3,
    tol_bias: float = 1e-5,
) -> FeedForwardTuning:
    """Tune the feed-forward's gain and bias on a slow-sine scenario ([AL] Figure 20).

    Parameters
    ----------
    name : str
        A one-station scenario with the feed-forward on (e.g. ``ema-sine-0.2hz``).
    out_dir : str or Path
        Where each run's results go (``run-<i>``).
    overrides : dict, optional
        Scenario overrides of every run (a shorter run, another station setting).
    gain, bias : float, optional
        Start values (default: the scenario's).
    settle_s : float
        Start-up transient left out of the regression and of the RMS values [s] (after the
        sine's start).
    iterations : int
        Regression steps at most; the last row is a run at the values of the last step, so
        ``iterations + 1`` runs at most.
    tol_gain, tol_bias : float
        Stop when a step changes the gain and the bias by less than these [1].
    """
    from twin.config import load_scenario

    overrides = dict(overrides or {})
    sc = load_scenario(name, overrides)
    st = sc.stations[0]
    if not st.feedforward.enabled:
        raise TwinError(f"{name}: feedforward.enabled = false; the link to tune is off")
    k = st.feedforward.gain if gain is None else float(gain)
    b = st.feedforward.bias if bias is None else float(bias)
    ulim = st.controller.command_limit
    t0 = (st.dut_command.start_s if st.dut_command.type == "sine" else 0.0) + settle_s
    rows = []
    out = Path(out_dir)
    for i in range(iterations + 1):
        _, res = _run(name, {**overrides, "feedforward.gain": k, "feedforward.bias": b},
                      out / f"run-{i}")  # fmt: skip
        sig = feedback_command(res, st.name, t0)
        sel = res.time >= t0
        err = (res[f"{st.name}.force_ref"] - res[f"{st.name}.force_meas"])[sel]
        rows.append({"gain": k, "bias": b,
                     "u_fb_rms": float(np.sqrt(np.mean(sig["u_fb"] ** 2))),
                     "u_rms": float(np.sqrt(np.mean(sig["u"] ** 2))),
                     "force_error_rms_n": float(np.sqrt(np.mean(err**2)))})  # fmt: skip
        if i == iterations:
            break
        keep = np.abs(sig["u"]) < 0.999 * ulim
        shape = (sig["u_ff"] - b) / k
        a = np.column_stack([shape[keep], np.ones(int(keep.sum()))])
        (k_new, b_new), *_ = np.linalg.lstsq(a, sig["u"][keep], rcond=None)
        done = abs(k_new - k) < tol_gain and abs(b_new - b) < tol_bias
        k, b = float(k_new), float(b_new)
        if done and i > 0:
            _, res = _run(name, {**overrides, "feedforward.gain": k, "feedforward.bias": b},
                          out / f"run-{i + 1}")  # fmt: skip
            sig = feedback_command(res, st.name, t0)
            err = (res[f"{st.name}.force_ref"] - res[f"{st.name}.force_meas"])[res.time >= t0]
            rows.append({"gain": k, "bias": b,
                         "u_fb_rms": float(np.sqrt(np.mean(sig["u_fb"] ** 2))),
                         "u_rms": float(np.sqrt(np.mean(sig["u"] ** 2))),
                         "force_error_rms_n": float(np.sqrt(np.mean(err**2)))})  # fmt: skip
            break
    return FeedForwardTuning(name, k, b, tuple(rows))


def format_tuning(t: FeedForwardTuning) -> str:
    """Markdown table of the tuning runs."""
    lines = [
        f"Feed-forward gain and bias tuned on {t.scenario} ([AL] Figure 20)",
        "| run | gain | bias | RMS feedback command | RMS valve command | fb / valve | "
        "force error RMS [N] |",
        "|---|---|---|---|---|---|---|",
    ]
    for i, r in enumerate(t.rows):
        lines.append(
            f"| {i} | {r['gain']:.4f} | {r['bias']:+.5f} | {r['u_fb_rms']:.5f} | "
            f"{r['u_rms']:.5f} | {r['u_fb_rms'] / r['u_rms']:.3f} | {r['force_error_rms_n']:.1f} |"
        )
    return "\n".join(lines)


#: [AL] Figure 21: the DUT model's parameters made wrong by these relative errors.
MISMATCH_ERRORS = (-0.3, -0.2, -0.1, 0.1, 0.2, 0.3)
#: model -> (label, parameter) of the mismatch study: inertia, friction, bandwidth.
MISMATCH_PARAMETERS = {
    "ema": (
        ("inertia", "rotor_inertia_kg_m2"),
        ("friction", "viscous_friction_n_m_s"),
        ("bandwidth", "position_gain_1_s"),
    ),
    "sha": (("bandwidth", "natural_frequency_rad_s"), ("loop gain", "position_gain_1_m")),
}


def _step_error(res: Any, station: str) -> dict[str, float]:
    t = res.time
    cmd = res[f"{station}.dut_cmd"]
    changes = np.flatnonzero(np.abs(np.diff(cmd)) > 0)
    sel = t >= (t[changes[0] + 1] if changes.size else t[0])
    e = (res[f"{station}.force_ref"] - res[f"{station}.force_meas"])[sel]
    return {"force_error_peak_n": float(np.max(np.abs(e))),
            "force_error_rms_n": float(np.sqrt(np.mean(e**2))),
            "force_ref_peak_n": float(np.max(np.abs(res[f"{station}.force_ref"])))}  # fmt: skip


def mismatch_table(
    name: str,
    out_dir: str | Path,
    *,
    model: str = "ema",
    errors: tuple[float, ...] = MISMATCH_ERRORS,
    parameters: tuple[tuple[str, str], ...] | None = None,
    overrides: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """Force error of a DUT-step scenario with the link's DUT model made wrong ([AL] Fig. 21).

    One row for the calibrated model (``error`` 0) and one per parameter and relative error:
    ``parameter`` (label), ``key``, ``error`` [1], ``value``, and the step's
    ``force_error_peak_n``, ``force_error_rms_n`` and ``force_ref_peak_n`` [N].
    """
    from twin.config import load_scenario

    overrides = dict(overrides or {})
    sc = load_scenario(name, overrides)
    st = sc.stations[0]
    section = f"feedforward.{model}_model"
    base = st.ema_model if model == "ema" else st.sha_model
    out = Path(out_dir)
    _, res = _run(name, overrides, out / "calibrated")
    rows = [{"parameter": "calibrated", "key": "", "error": 0.0, "value": float("nan"),
             **_step_error(res, st.name)}]  # fmt: skip
    for label, key in parameters or MISMATCH_PARAMETERS[model]:
        v0 = getattr(base, key)
        for e in errors:
            over = {**overrides, f"{section}.{key}": v0 * (1.0 + e)}
            _, res = _run(name, over, out / f"{key}-{e:+.2f}")
            rows.append({"parameter": label, "key": key, "error": e, "value": v0 * (1.0 + e),
                         **_step_error(res, st.name)})  # fmt: skip
    return rows


def format_mismatch_table(rows: list[dict[str, Any]], title: str) -> str:
    """Markdown table: one row per parameter, one column per error (peak force error, kN)."""
    base = rows[0]
    errors = sorted({r["error"] for r in rows[1:]})
    params = list(dict.fromkeys(r["parameter"] for r in rows[1:]))
    head = "| parameter | " + " | ".join(f"{e:+.0%}" for e in errors) + " |"
    lines = [
        f"{title}: peak / RMS force error [N] after the step (calibrated model: "
        f"{base['force_error_peak_n']:.0f} / {base['force_error_rms_n']:.0f} N, reference peak "
        f"{base['force_ref_peak_n']:.0f} N)",
        head,
        "|---|" + "---|" * len(errors),
    ]
    for p in params:
        cells = []
        for e in errors:
            r = next(r for r in rows[1:] if r["parameter"] == p and r["error"] == e)
            cells.append(f"{r['force_error_peak_n']:.0f} / {r['force_error_rms_n']:.0f}")
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: The SHA model's command delays of the delay study [s] ([AL] 6.1.3: 5 ms).
DELAYS_S = (0.0, 0.0025, 0.005, 0.0075, 0.01)


def delay_table(
    out_dir: str | Path,
    *,
    cases: tuple[tuple[str, dict[str, Any]], ...] = (("sha-dut-step-ff", {}), ("sha-sine-1hz", {})),
    delays_s: tuple[float, ...] = DELAYS_S,
) -> list[dict[str, Any]]:
    """Force error of SHA-side scenarios against the DUT model's command delay.

    Rows: ``scenario``, ``delay_s`` and the force errors (after the first command change of a
    step, over the whole run of a sine): ``force_error_peak_n``, ``force_error_rms_n``,
    ``force_ref_peak_n`` [N].
    """
    rows = []
    out = Path(out_dir)
    for name, over in cases:
        for d in delays_s:
            _, res = _run(name, {**over, "feedforward.command_delay_s": d},
                          out / f"{name}-{d * 1e3:.1f}ms")  # fmt: skip
            st = res.attrs.get("stations", "sha").split(",")[0]
            rows.append({"scenario": name, "delay_s": d, **_step_error(res, st)})
    return rows


def format_delay_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table of :func:`delay_table` rows."""
    names = list(dict.fromkeys(r["scenario"] for r in rows))
    delays = sorted({r["delay_s"] for r in rows})
    lines = [
        "SHA model command delay ([AL] 6.1.3: 5 ms): peak / RMS force error [N]",
        "| scenario | " + " | ".join(f"{d * 1e3:g} ms" for d in delays) + " |",
        "|---|" + "---|" * len(delays),
    ]
    for n in names:
        cells = []
        for d in delays:
            r = next(r for r in rows if r["scenario"] == n and r["delay_s"] == d)
            cells.append(f"{r['force_error_peak_n']:.0f} / {r['force_error_rms_n']:.0f}")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
