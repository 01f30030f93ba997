r"""Four-way servo valve: spool dynamics, transport delay, hysteresis and land flows.

Equation page
-------------
**Command scaling.** The valve command :math:`u` and the spool position :math:`\hat x` are both
in units of the rated opening: :math:`u = \pm 1` asks for full rated opening, and at
:math:`\hat x = 1` the valve passes the rated flow (38 L/min at 70 bar total valve drop, [AL] 3.3).

**Spool dynamics** ([AL] eq. 2):

.. math:: \hat x = \frac{e^{-\tau_d s}}{(s^2/\omega^2 + 2\delta s/\omega + 1)(\tau s + 1)}\,u_h

with :math:`\omega = 2\pi\,500` rad/s, :math:`\delta = 1`, :math:`\tau = \tau_d = 0.4` ms, and
:math:`u_h` the command after the optional hysteresis (a play operator of width :math:`h`). States:
:math:`z = (\hat x, \dot{\hat x}, y)`, :math:`\tau \dot y = u_h(t - \tau_d) - y`,
:math:`\ddot{\hat x} = \omega^2 (y - \hat x) - 2\delta\omega\dot{\hat x}`. The spool saturates at
``spool_limit`` (its velocity is zeroed at the stop).

**Discretisation.** Exact for a command that varies linearly between control ticks (first-order
hold): :math:`z_{k+1} = \Phi z_k + \Gamma_0 u_a + \Gamma_1 (u_b - u_a)` from the matrix exponential
of the augmented system, unconditionally stable. The delayed command at the two ends of the step,
:math:`u_a = u(t_k - \tau_d)` and :math:`u_b = u(t_{k+1} - \tau_d)`, is interpolated linearly in the
command history, so the ramp is causal whenever :math:`\tau_d \ge \Delta t`. No extra zero-order
hold delay is added: [AL]'s :math:`\tau_d` was fitted to measured phase margins on the real digital
rig and so already lumps its digital delays.

**Land flows.** Each of the four lands (P-A, A-T, P-B, B-T) is an orifice (:mod:`.orifice`) with
relative opening :math:`a_{PA} = a_{BT} = \max(\hat x_h + u_l, 0) + a_0`,
:math:`a_{AT} = a_{PB} = \max(-\hat x_h + u_l, 0) + a_0`, where :math:`\hat x_h = \hat x + b`
is the spool's position from its hydraulic null (``null_bias`` :math:`b`: the command that gives
zero load flow is :math:`-b`), :math:`u_l` the null lap (``underlap``, negative for overlap) and
:math:`a_0` a leakage opening chosen so that the valve's null leakage (ports blocked,
:math:`P_A = P_B = P_s/2`) equals ``null_leakage_flow_m3_s`` at ``null_leakage_pressure_pa``.
The lands that open for a positive spool (P-A, B-T) have the flow coefficient :math:`K`, the
other two :math:`(1 - s) K` (``flow_gain_asymmetry`` :math:`s`, ISO 10770-1's gain symmetry).
:math:`K` makes the port flow at :math:`\hat x_h = 1` with ports A and B joined (35 bar per land,
70 bar total: the rating bench) exactly the rated flow; there the leakage of the opposite land
cancels (to first order in :math:`s`), so with :math:`Q_r = q_r/g(\Delta p_r/2)` and
:math:`Q_l = q_l/(2 g(p_l/2))`: :math:`K = Q_r/(1 + u_l)` and :math:`a_0 = Q_l/K - \max(u_l, 0)`.

Leaves out: flow forces on the spool, pressure feedback, temperature drift of the null.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from twin.core.errors import ParameterError
from twin.core.jit import njit
from twin.hydraulics.orifice import orifice_shape
from twin.hydraulics.params import ServoValveParams
from twin.hydraulics.slots import (
    HL_DQ_AT,
    HL_DQ_BT,
    HL_DQ_PA,
    HL_DQ_PB,
    HL_LOSS,
    HL_Q_AT,
    HL_Q_BT,
    HL_Q_PA,
    HL_Q_PB,
    HL_Q_RETURN,
    HL_Q_SUPPLY,
    HL_SPARE,
)

__all__ = [
    "ValveCoefficients",
    "delayed_command",
    "land_flows",
    "play_operator",
    "spool_discretisation",
    "spool_response",
    "spool_step",
    "spool_transfer_function",
    "valve_coefficients",
]


@dataclass(frozen=True)
class ValveCoefficients:
    """Derived valve coefficients (from :class:`ServoValveParams`)."""

    flow_coefficient_m3_s_pa05: float
    leakage_opening: float


def _g(dp: float, dpl: float) -> float:
    return dp / (dp * dp + dpl * dpl) ** 0.25


def valve_coefficients(p: ServoValveParams) -> ValveCoefficients:
    """Flow coefficient K and leakage opening a0 that reproduce rated flow and null leakage."""
    dpl = p.laminar_transition_pressure_pa
    q_r = p.rated_flow_m3_s / _g(0.5 * p.rated_pressure_drop_pa, dpl)
    q_l = p.null_leakage_flow_m3_s / (2.0 * _g(0.5 * p.null_leakage_pressure_pa, dpl))
    c = 1.0 + p.underlap
    k = q_r / c
    a0 = q_l / k - max(p.underlap, 0.0)
    if q_l >= 0.5 * q_r:
        raise ParameterError(
            f"ServoValveParams.null_leakage_flow_m3_s = {p.null_leakage_flow_m3_s!r} m^3/s: "
            "must be well below the rated flow"
        )
    if a0 < 0.0:
        leak = 2.0 * k * max(p.underlap, 0.0) * _g(0.5 * p.null_leakage_pressure_pa, dpl)
        raise ParameterError(
            f"ServoValveParams.underlap = {p.underlap!r}: its null leakage alone, "
            f"{leak:.3g} m^3/s, exceeds null_leakage_flow_m3_s = {p.null_leakage_flow_m3_s!r} m^3/s"
        )
    return ValveCoefficients(k, a0)


def _spool_ss(p: ServoValveParams) -> tuple[np.ndarray, np.ndarray]:
    w = 2.0 * math.pi * p.spool_natural_frequency_hz
    d = p.spool_damping_ratio
    tau = p.spool_time_constant_s
    a = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * d * w, w * w], [0.0, 0.0, -1.0 / tau]])
    b = np.array([0.0, 0.0, 1.0 / tau])
    return a, b


def spool_discretisation(p: ServoValveParams, dt_s: float) -> tuple[np.ndarray, ...]:
    """Exact first-order-hold discretisation of the spool dynamics.

    Returns
    -------
    phi : ndarray (3, 3)
    gamma0 : ndarray (3,)
        Response to the command at the start of the step.
    gamma1 : ndarray (3,)
        Response to the command's change over the step (linear ramp).
    """
    if not dt_s > 0.0:
        raise ParameterError(f"dt_s = {dt_s!r} s: must be > 0")
    a, b = _spool_ss(p)
    m = np.zeros((5, 5))
    m[:3, :3] = a * dt_s
    m[:3, 3] = b * dt_s
    m[3, 4] = 1.0
    e = scipy.linalg.expm(m)
    return e[:3, :3].copy(), e[:3, 3].copy(), e[:3, 4].copy()


def spool_transfer_function(p: ServoValveParams, f_hz) -> np.ndarray:
    """[AL] eq. 2 evaluated at frequencies ``f_hz`` (complex array), delay included."""
    s = 2j * np.pi * np.asarray(f_hz, dtype=float)
    w = 2.0 * math.pi * p.spool_natural_frequency_hz
    d = p.spool_damping_ratio
    return np.exp(-p.transport_delay_s * s) / (
        (s * s / w**2 + 2.0 * d * s / w + 1.0) * (p.spool_time_constant_s * s + 1.0)
    )


@njit
def play_operator(u: float, state: float, width: float) -> float:
    """Backlash (play) hysteresis of total width ``width``; returns the new output/state."""
    half = 0.5 * width
    if u > state + half:
        return u - half
    if u < state - half:
        return u + half
    return state


@njit
def spool_step(z, phi, g0, g1, ua: float, ub: float, limit: float) -> None:
    """Advance the spool state ``z`` = (x, xdot, y) in place over one step with stroke limit."""
    x0 = z[0]
    x1 = z[1]
    x2 = z[2]
    du = ub - ua
    for i in range(3):
        z[i] = phi[i, 0] * x0 + phi[i, 1] * x1 + phi[i, 2] * x2 + g0[i] * ua + g1[i] * du
    if z[0] > limit:
        z[0] = limit
        if z[1] > 0.0:
            z[1] = 0.0
    elif z[0] < -limit:
        z[0] = -limit
        if z[1] < 0.0:
            z[1] = 0.0


@njit
def land_flows(xs, ps, pa, pb, pt, k, asym, underlap, a0, dpl, out) -> None:
    """Flows through the four lands and their pressure derivatives.

    Parameters
    ----------
    xs : float
        Spool position from the hydraulic null [1, rated opening] (the spool state plus the
        valve's null bias).
    ps, pa, pb, pt : float
        Supply, chamber A, chamber B and return pressures [Pa].
    k : float
        Flow coefficient of the P-A and B-T lands [m^3/(s Pa^0.5)].
    asym : float
        Flow gain asymmetry [1]: the P-B and A-T lands have ``(1 - asym) k``.
    underlap, a0 : float
        Null lap and leakage opening [1].
    dpl : float
        Laminar transition pressure [Pa].
    out : ndarray (N_HL,)
        Written: q_pa, q_at, q_pb, q_bt [m^3/s] (positive in the direction named) and their
        derivatives with respect to the pressure drop d q / d dp [m^3/(s Pa)], then the
        throttling power loss sum(q dp) [W] and the supply and return flows [m^3/s].
    """
    o_pos = max(xs + underlap, 0.0) + a0
    o_neg = (max(-xs + underlap, 0.0) + a0) * (1.0 - asym)
    g, dg = orifice_shape(ps - pa, dpl)
    out[HL_Q_PA] = k * o_pos * g
    out[HL_DQ_PA] = k * o_pos * dg
    g, dg = orifice_shape(pa - pt, dpl)
    out[HL_Q_AT] = k * o_neg * g
    out[HL_DQ_AT] = k * o_neg * dg
    g, dg = orifice_shape(ps - pb, dpl)
    out[HL_Q_PB] = k * o_neg * g
    out[HL_DQ_PB] = k * o_neg * dg
    g, dg = orifice_shape(pb - pt, dpl)
    out[HL_Q_BT] = k * o_pos * g
    out[HL_DQ_BT] = k * o_pos * dg
    out[HL_LOSS] = (
        out[HL_Q_PA] * (ps - pa)
        + out[HL_Q_AT] * (pa - pt)
        + out[HL_Q_PB] * (ps - pb)
        + out[HL_Q_BT] * (pb - pt)
    )
    out[HL_Q_SUPPLY] = out[HL_Q_PA] + out[HL_Q_PB]
    out[HL_Q_RETURN] = out[HL_Q_AT] + out[HL_Q_BT]
    out[HL_SPARE] = 0.0


@njit
def delayed_command(buf, k, every, delay_ticks) -> tuple[float, float]:
    """Delayed command at the start and end of physics step ``k``.

    The command history ``buf`` holds the command of control tick ``i`` at ``buf[i % len]``;
    a control tick spans ``every`` physics steps. The command is taken as piecewise linear
    through the control samples and delayed by ``delay_ticks`` control ticks, so the valve input
    is the same signal whatever the physics step. The end value is clamped to the newest sample
    when the delay is shorter than one control tick (causality).
    """
    n = buf.shape[0]
    newest = k // every
    out0 = 0.0
    out1 = 0.0
    for j in range(2):
        pos = (k + j) / every - delay_ticks
        if pos > newest:
            pos = float(newest)
        i0 = math.floor(pos)
        fr = pos - i0
        a = buf[int(i0) % n]
        b = buf[int(i0 + 1) % n]
        if j == 0:
            out0 = a + fr * (b - a)
        else:
            out1 = a + fr * (b - a)
    return out0, out1


@njit
def _spool_response(u, phi, g0, g1, delay_steps, hyst, limit, nbuf):
    n = u.shape[0]
    out = np.zeros(n)
    buf = np.zeros(nbuf)
    z = np.zeros(3)
    uh = 0.0
    for k in range(n):
        if hyst > 0.0:
            uh = play_operator(u[k], uh, hyst)
            buf[k % nbuf] = uh
        else:
            buf[k % nbuf] = u[k]
        out[k] = z[0]
        ua, ub = delayed_command(buf, k, 1, delay_steps)
        spool_step(z, phi, g0, g1, ua, ub, limit)
    return out


def spool_response(p: ServoValveParams, u: np.ndarray, dt_s: float) -> np.ndarray:
    """Spool position [1] at the ticks of a command sequence ``u`` [1] (starting at rest).

    Uses exactly the discretisation, delay line and hysteresis of the coupled circuit.
    """
    phi, g0, g1 = spool_discretisation(p, dt_s)
    nbuf = int(p.transport_delay_s / dt_s) + 4
    return _spool_response(
        np.ascontiguousarray(u, dtype=float),
        phi,
        g0,
        g1,
        p.transport_delay_s / dt_s,
        p.hysteresis,
        p.spool_limit,
        nbuf,
    )
