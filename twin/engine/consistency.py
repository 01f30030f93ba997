r"""Physics-consistency residuals accumulated by the compiled loops, and their bounds.

Every air-load station books, after each physics step, the balances that need no extra
channel (the rows are declared in :mod:`twin.engine.layouts`):

**Oil mass per control volume** (chambers A and B, and the containers behind the hoses when
there are some). The oil in a volume :math:`V` at pressure :math:`p` is
:math:`m = \rho(p) (V - V_{void}) / (1 + r(p))` with :math:`\rho = \rho_0 e^{(p - p_{atm})/\beta}`
(:func:`twin.hydraulics.oil.oil_density`) and :math:`r` the entrained-air volume ratio; the
booked inflow is the step's port flows (servo valve, internal and cross-port leakage, relief,
by-pass, external leak, hose) times the density, at the end of the step (the flows the circuit
reports, :data:`~twin.hydraulics.layouts.CIRCUIT_DIAG`). The residual is the stored change minus
the booked inflow, accumulated over the run.

**Power**: hydraulic power in (:math:`p_s q_s` minus what goes to return and atmosphere) =
mechanical power on the piston + stored-energy rate :math:`\sum p V/B\,\dot p` + losses, the
losses never negative. The residual is the accumulated difference [J].

**Bound of both, and why.** The step is first order in time (linearly implicit Euler, the
rod's velocity explicit, MuJoCo's semi-implicit Euler), and it books each step's flows once, at
the step's end (the right-endpoint rule). Over one step the exact integral of a flow that is
monotone in the step lies between its values at the step's two ends, so the booked value
errs by at most :math:`\Delta t\,|q_{k+1} - q_k|`. The bound is that sum over the run (computed
alongside, so it shrinks with the step as the residual does) plus the round-off of the stored
quantity (4 ulp per step). A residual beyond it is not discretisation: a flow the balance does
not know (an unbooked leak), a state changed outside the step, or a step too large for the
circuit's stiffness.

**Force path**: the largest violation of each equality constraint between load cylinder and
DUT (load pin, DUT pin, DUT lock, the EMA's ball screw). Bound: the force path's requirement
that the load cell carry at least :data:`MIN_LOAD_CELL_SHARE` of the path's compliance
(tests/physics/test_mjcf_force_path.py, common/defaults.xml): an element carrying the force
:math:`g F` (:math:`g = 1` at the load pin, :math:`1/R` on the DUT side) may deflect at most
:math:`(1/s - 1) F / (g K_{lc})`, :math:`F` the run's peak load-cell force plus the weight of
the station's moving bodies (the pins carry the arm and surface besides the load). Measured: the
load pin's largest opening is not its static compliance (about 1e-12 m/N) but a transient at a
force step, from the load cell's damping that MuJoCo's implicitfast integrates after the
constraint solve (tests/physics/test_consistency.py): 0.7 of the bound on ema-locked-step;
beyond it in a limit cycle (ema-option-a-loadcell), a spool hard-over, or a step too large.

**Control loader** (:func:`stick_balance_step`): the kinetic energy
:math:`\tfrac12 J \omega^2` against the work of every torque on the axis (motor, pilot,
springs, Stribeck, damping, friction and stops, gravity) with the step's mean rate, and the
energy taken by the passive feel's dissipative elements, which must not be negative (the feel
is passive). Bounds: the same first-order quadrature bound on each.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from twin.core.jit import njit
from twin.engine.slots import (
    CB_BOUND,
    CB_E_BOUND,
    CB_E_IN,
    CB_E_RES,
    CB_EXCH,
    CB_LOSS_MIN,
    CB_M_PREV,
    CB_NET_PREV,
    CB_P_PREV,
    CB_Q_PREV,
    CB_QH_PREV,
    CB_RES,
    CB_RES_MAX,
    CB_STARTED,
    CB_VOID_PREV,
    CV_A,
    CV_B,
    CV_CONTAINER_A,
    CV_CONTAINER_B,
    FI_DP_S1,
    FI_DP_S2,
    FI_LOCK_EQ,
    FI_LOCK_Q,
    FI_LP_S1,
    FI_LP_S2,
    FI_SCREW_EQ,
    FI_SCREW_X,
    FI_SCREW_Y,
    FV_DUT_PIN,
    FV_F_LC,
    FV_LOAD_PIN,
    FV_LOCK,
    FV_SCREW,
    FV_WEIGHT,
    N_CB,
    SB_BOUND,
    SB_D_BOUND,
    SB_DISSIPATED,
    SB_KE_PREV,
    SB_P_PREV,
    SB_PD_PREV,
    SB_RES,
    SB_RES_MAX,
    SB_STARTED,
    SB_W_PREV,
    SB_WORK_IN,
)
from twin.hydraulics.oil import effective_bulk_modulus
from twin.hydraulics.slots import (
    HD_FHYD,
    HD_LOSS_OTHER,
    HD_LOSS_VALVE,
    HD_QA,
    HD_QB,
    HD_QBPA,
    HD_QBPB,
    HD_QCP,
    HD_QEXTA,
    HD_QEXTB,
    HD_QHA,
    HD_QHB,
    HD_QINT,
    HD_QRELA,
    HD_QRELB,
    HD_QS,
    HD_QT,
    HD_VA,
    HD_VB,
    HP_AIR,
    HP_BETA,
    HP_LH,
    HP_NPOLY,
    HP_PATM,
    HP_PT,
    HP_RHO,
    HP_VCA,
    HP_VCB,
    HP_XMODEL,
    HS_PA,
    HS_PB,
    HS_PCA,
    HS_PCB,
    HS_PS,
    HS_VCAV_A,
    HS_VCAV_B,
)

__all__ = [
    "MIN_LOAD_CELL_SHARE",
    "ROUND_OFF_ULP",
    "balance_init",
    "balance_step",
    "circuit_report",
    "consistency_summary",
    "failures",
    "force_path_report",
    "force_path_step",
    "stick_balance_step",
    "stick_report",
    "violations",
]

#: The load cell must carry at least this share of the force path's compliance (the design
#: requirement of common/defaults.xml, checked by tests/physics/test_mjcf_force_path.py).
MIN_LOAD_CELL_SHARE = 0.99
#: Round-off allowed per step on a stored quantity, in units of its last place.
ROUND_OFF_ULP = 4.0
_EPS = float(np.finfo(float).eps)


@njit
def _density_factor(h, p):
    """Oil mass per unit volume of the mixture [kg/m^3] at absolute pressure ``p`` [Pa]."""
    rho = h[HP_RHO] * math.exp((p - h[HP_PATM]) / h[HP_BETA])
    air = h[HP_AIR]
    if air > 0.0:
        pp = max(p, 1.0)
        rho = rho / (1.0 + air * (h[HP_PATM] / pp) ** (1.0 / h[HP_NPOLY]))
    return rho


@njit
def _volumes(h, s, d, out_p, out_m, out_q):
    """Pressure, oil mass and booked mass inflow of each control volume (CV_*) now."""
    pa, pb = s[HS_PA], s[HS_PB]
    ra, rb = _density_factor(h, pa), _density_factor(h, pb)
    leak = d[HD_QINT] + d[HD_QCP]
    out_p[CV_A], out_p[CV_B] = pa, pb
    out_m[CV_A] = ra * (d[HD_VA] - s[HS_VCAV_A])
    out_m[CV_B] = rb * (d[HD_VB] - s[HS_VCAV_B])
    out_q[CV_A] = ra * (d[HD_QA] - leak - d[HD_QRELA] - d[HD_QBPA] - d[HD_QEXTA] - d[HD_QHA])
    out_q[CV_B] = rb * (d[HD_QB] + leak - d[HD_QRELB] - d[HD_QBPB] - d[HD_QEXTB] - d[HD_QHB])
    if h[HP_XMODEL] > 0.5:
        pca, pcb = s[HS_PCA], s[HS_PCB]
        rca, rcb = _density_factor(h, pca), _density_factor(h, pcb)
        out_p[CV_CONTAINER_A], out_p[CV_CONTAINER_B] = pca, pcb
        out_m[CV_CONTAINER_A] = rca * h[HP_VCA]
        out_m[CV_CONTAINER_B] = rcb * h[HP_VCB]
        out_q[CV_CONTAINER_A] = rca * d[HD_QHA]
        out_q[CV_CONTAINER_B] = rcb * d[HD_QHB]
    else:
        for c in (CV_CONTAINER_A, CV_CONTAINER_B):
            out_p[c] = out_m[c] = out_q[c] = 0.0


@njit
def _powers(h, s, d, v):
    """(power in, mechanical power, losses) [W] booked at the current state."""
    p_in = (
        s[HS_PS] * d[HD_QS]
        - h[HP_PT] * (d[HD_QT] + d[HD_QRELA] + d[HD_QRELB] + d[HD_QBPA] + d[HD_QBPB])
        - h[HP_PATM] * (d[HD_QEXTA] + d[HD_QEXTB])
    )
    return p_in, d[HD_FHYD] * v, d[HD_LOSS_VALVE] + d[HD_LOSS_OTHER]


@njit
def balance_init(h, s, d, acc, v) -> None:
    """Start the accumulators ``acc`` (N_CB) of a circuit at its state ``s`` with bookkeeping
    ``d`` (rod velocity ``v`` [m/s])."""
    for i in range(N_CB):
        acc[i] = 0.0
    _volumes(h, s, d, acc[CB_P_PREV : CB_P_PREV + 4], acc[CB_M_PREV : CB_M_PREV + 4],
             acc[CB_Q_PREV : CB_Q_PREV + 4])  # fmt: skip
    p_in, p_mech, loss = _powers(h, s, d, v)
    acc[CB_NET_PREV] = p_in - p_mech - loss
    acc[CB_VOID_PREV] = s[HS_VCAV_A]
    acc[CB_VOID_PREV + 1] = s[HS_VCAV_B]
    acc[CB_QH_PREV] = d[HD_QHA]
    acc[CB_QH_PREV + 1] = d[HD_QHB]
    acc[CB_LOSS_MIN] = np.inf
    acc[CB_STARTED] = 1.0


@njit
def balance_step(h, s, d, acc, v, dt, tmp) -> None:
    """Book one step of a circuit: state ``s`` and bookkeeping ``d`` at the step's end, rod
    velocity ``v`` [m/s], step ``dt`` [s]; ``tmp`` scratch of 12."""
    if acc[CB_STARTED] < 0.5:
        balance_init(h, s, d, acc, v)
        return
    p = tmp[0:4]
    m = tmp[4:8]
    q = tmp[8:12]
    _volumes(h, s, d, p, m, q)
    ncv = 4 if h[HP_XMODEL] > 0.5 else 2
    e_store = 0.0
    e_scale = 0.0
    for c in range(ncv):
        r = acc[CB_RES + c] + (m[c] - acc[CB_M_PREV + c]) - q[c] * dt
        acc[CB_RES + c] = r
        if abs(r) > acc[CB_RES_MAX + c]:
            acc[CB_RES_MAX + c] = abs(r)
        acc[CB_EXCH + c] += abs(q[c]) * dt
        acc[CB_BOUND + c] += abs(q[c] - acc[CB_Q_PREV + c]) * dt + ROUND_OFF_ULP * _EPS * (
            m[c] + abs(r)
        )
        if c == CV_A or c == CV_B:
            void = s[HS_VCAV_A] if c == CV_A else s[HS_VCAV_B]
            vol = (d[HD_VA] if c == CV_A else d[HD_VB]) - void
            # a growing void takes the volume the oil leaves at the cavitation floor
            dvoid = void - acc[CB_VOID_PREV + c]
            acc[CB_VOID_PREV + c] = void
        else:
            vol = h[HP_VCA] if c == CV_CONTAINER_A else h[HP_VCB]
            dvoid = 0.0
        b = effective_bulk_modulus(p[c], h[HP_BETA], h[HP_AIR], h[HP_NPOLY], h[HP_PATM])
        de = p[c] * vol / b * (p[c] - acc[CB_P_PREV + c]) - p[c] * dvoid
        e_store += de
        e_scale += abs(de)
        if c == CV_CONTAINER_A or c == CV_CONTAINER_B:
            # the hose's inertance stores the kinetic energy L q^2 / 2 of its oil
            qh = d[HD_QHA] if c == CV_CONTAINER_A else d[HD_QHB]
            j = c - CV_CONTAINER_A
            dk = h[HP_LH] * qh * (qh - acc[CB_QH_PREV + j])
            acc[CB_QH_PREV + j] = qh
            e_store += dk
            e_scale += abs(dk)
        acc[CB_M_PREV + c] = m[c]
        acc[CB_P_PREV + c] = p[c]
        acc[CB_Q_PREV + c] = q[c]
    p_in, p_mech, loss = _powers(h, s, d, v)
    net = p_in - p_mech - loss
    acc[CB_E_RES] += e_store - net * dt
    acc[CB_E_IN] += abs(p_in) * dt
    acc[CB_E_BOUND] += abs(net - acc[CB_NET_PREV]) * dt + ROUND_OFF_ULP * _EPS * (
        e_scale + (abs(p_in) + abs(p_mech) + abs(loss)) * dt + abs(acc[CB_E_RES])
    )
    acc[CB_NET_PREV] = net
    if loss < acc[CB_LOSS_MIN]:
        acc[CB_LOSS_MIN] = loss


@njit
def violations(fi, site_xpos, eq_active, eq_data, qpos, qpos0, out) -> None:
    """Constraint violations [m] of one station's force path now, into ``out`` (FV_* order of
    the first four slots; 0 where the element is absent or inactive)."""
    for k in range(4):
        out[k] = 0.0
    for s1, s2, slot_ in ((fi[FI_LP_S1], fi[FI_LP_S2], FV_LOAD_PIN),
                          (fi[FI_DP_S1], fi[FI_DP_S2], FV_DUT_PIN)):  # fmt: skip
        if s1 >= 0:
            dx = site_xpos[s1, 0] - site_xpos[s2, 0]
            dy = site_xpos[s1, 1] - site_xpos[s2, 1]
            dz = site_xpos[s1, 2] - site_xpos[s2, 2]
            out[slot_] = math.sqrt(dx * dx + dy * dy + dz * dz)
    e = fi[FI_LOCK_EQ]
    if e >= 0 and eq_active[e] != 0:
        q = fi[FI_LOCK_Q]
        out[FV_LOCK] = abs(qpos[q] - qpos0[q] - eq_data[e, 0])
    e = fi[FI_SCREW_EQ]
    if e >= 0 and eq_active[e] != 0:
        y, x = fi[FI_SCREW_Y], fi[FI_SCREW_X]
        out[FV_SCREW] = abs(qpos[y] - qpos0[y] - eq_data[e, 0]
                            - eq_data[e, 1] * (qpos[x] - qpos0[x]))  # fmt: skip


@njit
def force_path_step(fi, fv, site_xpos, eq_active, eq_data, qpos, qpos0, f_lc, tmp) -> None:
    """Keep the largest violations of one station's force path in ``fv`` (N_FV)."""
    violations(fi, site_xpos, eq_active, eq_data, qpos, qpos0, tmp)
    for k in range(4):
        if tmp[k] > fv[k]:
            fv[k] = tmp[k]
    if abs(f_lc) > fv[FV_F_LC]:
        fv[FV_F_LC] = abs(f_lc)


@njit
def stick_balance_step(sb, w, inertia, tau_total, tau_drive, tau_diss, dt) -> None:
    """Book one step of the control loader: ``w`` [rad/s] the stick rate after the step,
    ``inertia`` [kg m^2] of the axis, the torques of the step [N m]: all of them, the motor's
    and pilot's, and the dissipative ones (Stribeck, damping, friction and stops)."""
    ke = 0.5 * inertia * w * w
    if sb[SB_STARTED] < 0.5:
        sb[SB_STARTED] = 1.0
        sb[SB_KE_PREV] = ke
        sb[SB_W_PREV] = w
        return
    wm = 0.5 * (w + sb[SB_W_PREV])
    p = tau_total * wm
    pd = -tau_diss * wm
    r = sb[SB_RES] + (ke - sb[SB_KE_PREV]) - p * dt
    sb[SB_RES] = r
    if abs(r) > sb[SB_RES_MAX]:
        sb[SB_RES_MAX] = abs(r)
    sb[SB_WORK_IN] += abs(tau_drive * wm) * dt
    sb[SB_BOUND] += abs(p - sb[SB_P_PREV]) * dt + ROUND_OFF_ULP * _EPS * (
        ke + sb[SB_KE_PREV] + abs(p) * dt + abs(r)
    )
    sb[SB_DISSIPATED] += pd * dt
    sb[SB_D_BOUND] += abs(pd - sb[SB_PD_PREV]) * dt + ROUND_OFF_ULP * _EPS * (
        abs(pd) * dt + abs(sb[SB_DISSIPATED])
    )
    sb[SB_P_PREV] = p
    sb[SB_PD_PREV] = pd
    sb[SB_KE_PREV] = ke
    sb[SB_W_PREV] = w


def _check(value: float, bound: float, what: str, scale: float) -> dict[str, Any]:
    """A check ``value <= bound``; ``scale`` is the quantity it is relative to (the oil
    exchanged, the energy delivered, the load-cell deflection at the peak force)."""
    ok = bool(np.isfinite(value) and value <= bound)
    return {"value": float(value), "bound": float(bound), "ok": ok, "relation": "<=",
            "scale": float(scale), "what": what}  # fmt: skip


_CV_NAMES = ("a", "b", "container_a", "container_b")


def circuit_report(acc: np.ndarray, containers: bool) -> dict[str, dict[str, Any]]:
    """The residuals of one circuit's accumulators against their bounds (JSON-ready)."""
    out: dict[str, dict[str, Any]] = {}
    for c in range(4 if containers else 2):
        name = _CV_NAMES[c]
        out[f"oil_mass_{name}_kg"] = _check(
            acc[CB_RES_MAX + c], acc[CB_BOUND + c],
            f"oil mass of {name.replace('_', ' ')}: largest |stored change - booked inflow| "
            f"[kg] (oil exchanged {acc[CB_EXCH + c]:.4g} kg)", acc[CB_EXCH + c],
        )  # fmt: skip
    out["power_balance_j"] = _check(
        abs(acc[CB_E_RES]), acc[CB_E_BOUND],
        f"power balance: |integrated in - mechanical - stored - losses| [J] (delivered "
        f"{acc[CB_E_IN]:.4g} J)", acc[CB_E_IN],
    )  # fmt: skip
    lmin = float(acc[CB_LOSS_MIN]) if np.isfinite(acc[CB_LOSS_MIN]) else 0.0
    out["loss_min_w"] = {"value": lmin, "bound": 0.0, "ok": bool(lmin >= 0.0),
                         "relation": ">=", "scale": 0.0,
                         "what": "smallest loss rate [W] (must be >= 0)"}  # fmt: skip
    return out


def force_path_report(fv: np.ndarray, fi: np.ndarray, k_lc: float, ratio: float
                      ) -> dict[str, dict[str, Any]]:  # fmt: skip
    """The force path's largest constraint violations against the compliance bound."""
    force = float(fv[FV_F_LC] + fv[FV_WEIGHT])
    compliance = (1.0 / MIN_LOAD_CELL_SHARE - 1.0) * force / k_lc
    out: dict[str, dict[str, Any]] = {}
    for name, slot_, present, g in (
        ("load_pin", FV_LOAD_PIN, fi[FI_LP_S1] >= 0, 1.0),
        ("dut_pin", FV_DUT_PIN, fi[FI_DP_S1] >= 0, 1.0 / ratio),
        ("dut_lock", FV_LOCK, fi[FI_LOCK_EQ] >= 0, 1.0 / ratio),
        ("ball_screw", FV_SCREW, fi[FI_SCREW_EQ] >= 0, 1.0 / ratio),
    ):
        if present:
            out[f"{name}_violation_m"] = _check(
                fv[slot_], compliance / g,
                f"{name.replace('_', ' ')}: largest constraint violation [m] (peak load-cell "
                f"force {fv[FV_F_LC]:.4g} N, weight of the moving bodies {fv[FV_WEIGHT]:.4g} N)",
                force / k_lc,
            )  # fmt: skip
    return out


def stick_report(sb: np.ndarray) -> dict[str, dict[str, Any]]:
    """The control loader's energy balance and passivity against their bounds."""
    return {
        "kinetic_energy_balance_j": _check(
            sb[SB_RES_MAX], sb[SB_BOUND],
            f"stick axis: largest |kinetic-energy change - work of all torques| [J] (motor and "
            f"pilot work {sb[SB_WORK_IN]:.4g} J)", sb[SB_WORK_IN],
        ),
        "passive_dissipation_j": {
            "value": float(sb[SB_DISSIPATED]), "bound": -float(sb[SB_D_BOUND]),
            "ok": bool(sb[SB_DISSIPATED] >= -sb[SB_D_BOUND]), "relation": ">=",
            "scale": float(sb[SB_WORK_IN]),
            "what": "energy taken by the passive feel's dissipative elements [J] (must be >= "
                    "minus its bound: the feel creates no energy)",
        },
    }  # fmt: skip


def failures(report: dict[str, dict[str, dict[str, Any]]]) -> list[str]:
    """One line per check of ``report`` (:meth:`Experiment.consistency`) beyond its bound,
    naming the station, the part, the quantity, the value and the bound."""
    out = []
    for st, parts in report.items():
        for part, checks in parts.items():
            for name, c in checks.items():
                if not c["ok"]:
                    where = f"station {st!r} {part.replace('_', ' ')}"
                    out.append(f"{where}: {name} = {c['value']:.3g}, bound {c['relation']} "
                               f"{c['bound']:.3g}")  # fmt: skip
    return out


def consistency_summary(report: dict[str, dict[str, dict[str, Any]]], strict: bool
                        ) -> dict[str, Any]:  # fmt: skip
    """The ``consistency`` entry of ``summary.json``: the checks, whether all hold, the lines
    of those that do not, and whether the run was strict about them."""
    bad = failures(report)
    return {"ok": not bad, "strict": bool(strict), "failed": bad, "stations": report,
            "bounds": "twin.engine.consistency (first-order quadrature bound of each balance; "
                      "force-path compliance share of the load cell)"}  # fmt: skip
