r"""Valve-controlled cylinder circuit: supply, servo valve, by-pass valve and two chambers.

Equation page
-------------
Couples :mod:`.servo_valve`, :mod:`.cylinder`, :mod:`.supply`, :mod:`.bypass` and :mod:`.oil`
for one station. States per station: chamber pressures :math:`p_A, p_B`, supply pressure
:math:`p_s`, spool states :math:`(\hat x, \dot{\hat x}, y)`, hysteresis state, pump regulator
integral and speed, released-gas volumes per chamber, the by-pass flag, plus the command history
(delay line).

**Integration scheme and why.** One call advances the circuit from :math:`t_k` to
:math:`t_{k+1}` *after* MuJoCo has stepped, with the rod position and velocity at :math:`t_{k+1}`
(a symplectic hand-off: MuJoCo moved the rod with the force of :math:`p_k`, the pressures then
see the new velocity). That coupling is stable for oil-spring frequencies up to about
:math:`2/\Delta t` (SPEC 5). The pressure equations themselves are stiff in the valve and leakage
conductances (small volumes, high modulus, laminar leakage: :math:`\beta G/V` can exceed
:math:`1/\Delta t` by orders of magnitude), so the pressures are advanced with the
**linearly implicit (Rosenbrock-) Euler** step

.. math:: (I - \Delta t\,J)\,\Delta p = \Delta t\,f(p_k), \qquad J = \partial f/\partial p

with the analytic Jacobian of all pressure-dependent flows (finite at zero pressure drop thanks to
the laminar region of the orifices). It is L-stable for the linear part, needs no iteration and no
sub-steps, and is first-order accurate. The rod velocity enters explicitly.

**Cavitation.** A chamber pressure never falls below the cavitation pressure; the volume the
floor adds is kept as the chamber's void (released gas and vapour, state ``S_VCAV_*``), which
later compression must close before the pressure can rise again (the oil itself stays
conserved). A memoryless floor would re-pressurise a cavitated chamber at once and stiffen any
cycle that cavitates (seen against Hopsan's position servo, ``twin/experiments/hopsan``).

Bookkeeping (``DIAG_*``) reports the port flows and losses evaluated at the new pressures so that
mass and power balances can be checked against the recorded states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from twin.core.errors import ParameterError
from twin.core.jit import njit
from twin.hydraulics.bypass import bypass_coefficient
from twin.hydraulics.cylinder import chamber_volumes, stribeck_excess_force
from twin.hydraulics.oil import effective_bulk_modulus
from twin.hydraulics.orifice import orifice_shape
from twin.hydraulics.params import (
    BypassValveParams,
    CylinderParams,
    OilParams,
    ServoValveParams,
    SupplyParams,
)
from twin.hydraulics.servo_valve import (
    delayed_command,
    land_flows,
    play_operator,
    spool_discretisation,
    spool_step,
    valve_coefficients,
)
from twin.hydraulics.supply import accumulator_capacitance, pump_speed

__all__ = [
    "CircuitParams",
    "circuit_bookkeeping",
    "circuit_force",
    "circuit_step",
    "command_push",
    "initial_state",
    "pack_circuit",
    "run_circuit",
]

# ---- packed parameter layout (one row per station) -------------------------------------------
H_BETA, H_AIR, H_NPOLY, H_PATM, H_PCAV, H_RHO = 0, 1, 2, 3, 4, 5
H_K, H_UL, H_A0, H_DPL, H_SLIM, H_HYST, H_DELAY = 6, 7, 8, 9, 10, 11, 12
H_AA, H_AB, H_STROKE, H_VA0, H_VB0, H_CINT, H_PREL, H_GREL = 13, 14, 15, 16, 17, 18, 19, 20
H_FC, H_FS, H_VST, H_BV, H_VSM = 21, 22, 23, 24, 25
H_SMODEL, H_PS, H_PT, H_PD, H_NMAX, H_KP, H_KI = 26, 27, 28, 29, 30, 31, 32
H_ACCV, H_ACCP, H_LINEV, H_SPREL, H_SGREL = 33, 34, 35, 36, 37
H_KBP, H_DT, H_EVERY = 38, 39, 55
H_XMODEL, H_VCA, H_VCB, H_RH, H_LH, H_RIP, H_NPIST = 56, 57, 58, 59, 60, 61, 62
H_PHI, H_G0, H_G1 = 40, 49, 52
H_BPT, H_PCP, H_GCP = 63, 64, 65
N_H = 66

# ---- packed state layout ---------------------------------------------------------------------
S_PA, S_PB, S_PS, S_X, S_XD, S_Y, S_UH = 0, 1, 2, 3, 4, 5, 6
S_PUMP_I, S_PUMP_N, S_VCAV_A, S_VCAV_B, S_BYPASS = 7, 8, 9, 10, 11
S_PCA, S_PCB, S_QHA, S_QHB, S_PUMP_ANG = 12, 13, 14, 15, 16
# by-pass opening (0 = closed: servo valve connected; 1 = open: chambers to return) and the
# injected faults (:mod:`twin.safety.supervisor`): spool mode and hard-over command, external leak
# coefficients of the chambers, supply lost and its decay time
S_BPO, S_SPOOL_FAULT, S_SPOOL_HO, S_LEAK_A, S_LEAK_B, S_SUPPLY_LOST, S_SUPPLY_TAU = (
    17,
    18,
    19,
    20,
    21,
    22,
    23,
)
N_S = 24
SPOOL_OK, SPOOL_STUCK, SPOOL_HARDOVER = 0, 1, 2

# ---- diagnostics written by every step -------------------------------------------------------
D_QA, D_QB, D_QS, D_QT, D_LOSS_VALVE, D_QINT = 0, 1, 2, 3, 4, 5
D_QRELA, D_QRELB, D_QBPA, D_QBPB, D_LOSS_OTHER, D_QPUMP, D_QSREL = 6, 7, 8, 9, 10, 11, 12
D_VA, D_VB, D_FHYD, D_FSTRIB, D_UDEL = 13, 14, 15, 16, 17
D_QHA, D_QHB, D_LOSS_HOSE = 18, 19, 20
D_QEXTA, D_QEXTB, D_QCP = 21, 22, 23
N_D = 24

# unknowns of the implicit pressure step: chambers, supply, containers, hose flows
Y_PA, Y_PB, Y_PS, Y_PCA, Y_PCB, Y_QHA, Y_QHB = 0, 1, 2, 3, 4, 5, 6
N_Y = 7
_Y_STATE = (S_PA, S_PB, S_PS, S_PCA, S_PCB, S_QHA, S_QHB)

DELAY_BUFFER_LEN = 64


@dataclass(frozen=True)
class CircuitParams:
    """All parameter sets of one valve-controlled cylinder circuit."""

    oil: OilParams = field(default_factory=OilParams)
    valve: ServoValveParams = field(default_factory=ServoValveParams)
    cylinder: CylinderParams = field(default_factory=CylinderParams)
    supply: SupplyParams = field(default_factory=SupplyParams)
    bypass: BypassValveParams = field(default_factory=BypassValveParams)

    def __post_init__(self) -> None:
        c, s = self.cylinder, self.supply
        if c.relief_pressure_pa <= s.supply_pressure_pa:
            raise ParameterError(
                f"CylinderParams.relief_pressure_pa = {c.relief_pressure_pa!r} Pa: must be above "
                f"SupplyParams.supply_pressure_pa = {s.supply_pressure_pa!r} Pa"
            )
        if self.oil.cavitation_pressure_pa >= s.return_pressure_pa:
            raise ParameterError(
                f"OilParams.cavitation_pressure_pa = {self.oil.cavitation_pressure_pa!r} Pa: "
                f"must be below SupplyParams.return_pressure_pa = {s.return_pressure_pa!r} Pa"
            )


def pack_circuit(p: CircuitParams, dt_s: float, control_dt_s: float | None = None) -> np.ndarray:
    """Pack a :class:`CircuitParams` into the flat row the compiled kernels read.

    ``dt_s`` is the physics step; ``control_dt_s`` (default: the same) the step at which valve
    commands arrive, a whole multiple of ``dt_s``.
    """
    control_dt_s = dt_s if control_dt_s is None else control_dt_s
    every = round(control_dt_s / dt_s)
    if every < 1 or abs(every * dt_s - control_dt_s) > 1e-9 * control_dt_s:
        raise ParameterError(
            f"control_dt_s = {control_dt_s!r} s: must be a whole multiple of dt_s = {dt_s!r} s"
        )
    h = np.zeros(N_H)
    o, v, c, s = p.oil, p.valve, p.cylinder, p.supply
    coef = valve_coefficients(v)
    h[H_BETA], h[H_AIR], h[H_NPOLY] = (
        o.bulk_modulus_pa,
        o.entrained_air_fraction,
        (o.air_polytropic_index),
    )
    h[H_PATM], h[H_PCAV], h[H_RHO] = (
        o.atmospheric_pressure_pa,
        o.cavitation_pressure_pa,
        (o.density_kg_m3),
    )
    h[H_K], h[H_UL], h[H_A0] = coef.flow_coefficient_m3_s_pa05, v.underlap, coef.leakage_opening
    h[H_DPL], h[H_SLIM], h[H_HYST] = v.laminar_transition_pressure_pa, v.spool_limit, v.hysteresis
    delay_ticks = v.transport_delay_s / control_dt_s
    if delay_ticks > DELAY_BUFFER_LEN - 3:
        raise ParameterError(
            f"ServoValveParams.transport_delay_s = {v.transport_delay_s!r} s: longer than "
            f"{DELAY_BUFFER_LEN - 3} control ticks of {control_dt_s!r} s"
        )
    h[H_DELAY] = delay_ticks
    h[H_EVERY] = every
    h[H_AA], h[H_AB], h[H_STROKE] = c.piston_area_a_m2, c.piston_area_b_m2, c.stroke_m
    if c.extra_volume_model == "lumped":
        h[H_VA0] = c.dead_volume_a_m3 + c.extra_volume_a_m3
        h[H_VB0] = c.dead_volume_b_m3 + c.extra_volume_b_m3
    else:
        h[H_VA0], h[H_VB0] = c.dead_volume_a_m3, c.dead_volume_b_m3
        h[H_XMODEL] = 1.0
        h[H_VCA], h[H_VCB] = c.extra_volume_a_m3, c.extra_volume_b_m3
        h[H_RH], h[H_LH] = c.extra_volume_resistance_pa_s_m3, c.extra_volume_inertance_kg_m4
    h[H_RIP], h[H_NPIST] = s.pump_flow_ripple, float(s.pump_pistons)
    h[H_CINT], h[H_PREL], h[H_GREL] = (
        c.internal_leakage_m3_s_pa,
        c.relief_pressure_pa,
        c.relief_conductance_m3_s_pa,
    )
    h[H_FC], h[H_FS], h[H_VST] = (
        c.seal_coulomb_force_n,
        c.seal_static_force_n,
        (c.seal_stribeck_velocity_m_s),
    )
    h[H_BV], h[H_VSM] = c.seal_viscous_n_s_m, c.seal_smoothing_velocity_m_s
    h[H_SMODEL] = {"constant": 0.0, "pump_accumulator": 1.0, "fixed_pump": 2.0}[s.model]
    h[H_PS], h[H_PT], h[H_PD] = (
        s.supply_pressure_pa,
        s.return_pressure_pa,
        (s.pump_displacement_m3_rev),
    )
    h[H_NMAX], h[H_KP], h[H_KI] = (
        s.pump_max_speed_rev_s,
        s.pump_pressure_gain_rev_s_pa,
        (s.pump_pressure_integral_rev_s2_pa),
    )
    h[H_ACCV], h[H_ACCP], h[H_LINEV] = (
        s.accumulator_gas_volume_m3,
        s.accumulator_precharge_pa,
        (s.line_volume_m3),
    )
    h[H_SPREL], h[H_SGREL] = s.relief_pressure_pa, s.relief_conductance_m3_s_pa
    h[H_KBP] = bypass_coefficient(p.bypass, v.laminar_transition_pressure_pa)
    h[H_BPT] = p.bypass.switching_time_s
    h[H_PCP], h[H_GCP] = c.cross_port_relief_pa, c.cross_port_relief_conductance_m3_s_pa
    h[H_DT] = dt_s
    phi, g0, g1 = spool_discretisation(v, dt_s)
    h[H_PHI : H_PHI + 9] = phi.ravel()
    h[H_G0 : H_G0 + 3] = g0
    h[H_G1 : H_G1 + 3] = g1
    return h


def initial_state(p: CircuitParams, load_pressure_pa: float = 0.0) -> np.ndarray:
    """Initial state row: chambers at the mean of supply and return plus/minus half the load
    pressure, spool at null, supply at its set pressure, by-pass as configured."""
    s = np.zeros(N_S)
    mid = 0.5 * (p.supply.supply_pressure_pa + p.supply.return_pressure_pa)
    s[S_PA] = mid + 0.5 * load_pressure_pa
    s[S_PB] = mid - 0.5 * load_pressure_pa
    s[S_PS] = p.supply.supply_pressure_pa
    s[S_PCA] = s[S_PA]
    s[S_PCB] = s[S_PB]
    s[S_BYPASS] = 1.0 if p.bypass.energised else 0.0
    s[S_BPO] = 1.0 - s[S_BYPASS]
    return s


@njit
def command_push(h, s, buf, k, u) -> None:
    """Store the valve command ``u`` [1] issued at control tick ``k`` (after the hysteresis)."""
    if h[H_HYST] > 0.0:
        s[S_UH] = play_operator(u, s[S_UH], h[H_HYST])
        buf[k % buf.shape[0]] = s[S_UH]
    else:
        buf[k % buf.shape[0]] = u


@njit
def circuit_force(h, s, v) -> float:
    """Rod force [N] from the current pressures (Stribeck excess of the seals included)."""
    f = s[S_PA] * h[H_AA] - s[S_PB] * h[H_AB] - h[H_PATM] * (h[H_AA] - h[H_AB])
    return f - stribeck_excess_force(v, h[H_FC], h[H_FS], h[H_VST], h[H_VSM])


@njit
def _flows(h, s, xs, y, x, v, lf, f, jac, d) -> None:
    """Rates f(y) and Jacobian df/dy of the implicit unknowns y (see ``Y_*``), and the
    bookkeeping ``d`` (``D_*``), at rod position ``x`` and velocity ``v``."""
    pa, pb, ps = y[Y_PA], y[Y_PB], y[Y_PS]
    pt = h[H_PT]
    for i in range(N_Y):
        f[i] = 0.0
        for j in range(N_Y):
            jac[i, j] = 0.0
    va, vb = chamber_volumes(x, h[H_AA], h[H_AB], h[H_STROKE], h[H_VA0], h[H_VB0])
    ba = effective_bulk_modulus(pa, h[H_BETA], h[H_AIR], h[H_NPOLY], h[H_PATM])
    bb = effective_bulk_modulus(pb, h[H_BETA], h[H_AIR], h[H_NPOLY], h[H_PATM])
    # by-pass opening b: the servo valve's ports are connected through 1 - b, the chambers to
    # return through b (b = 0 energised, 1 de-energised; in between while it switches)
    bpo = s[S_BPO]
    if bpo < 1.0:
        land_flows(xs, ps, pa, pb, pt, h[H_K], h[H_UL], h[H_A0], h[H_DPL], lf)
        if bpo > 0.0:
            for i in range(12):
                lf[i] *= 1.0 - bpo
    else:
        for i in range(12):
            lf[i] = 0.0
    qa = lf[0] - lf[1]
    qb = lf[2] - lf[3]
    cint = h[H_CINT]
    qint = cint * (pa - pb)
    # cross-port relief (force limiter): A -> B above +p_cp, B -> A below -p_cp
    qcp = 0.0
    if h[H_PCP] > 0.0:
        if pa - pb > h[H_PCP]:
            qcp = h[H_GCP] * (pa - pb - h[H_PCP])
            cint = cint + h[H_GCP]
        elif pb - pa > h[H_PCP]:
            qcp = h[H_GCP] * (pa - pb + h[H_PCP])
            cint = cint + h[H_GCP]
    qint += qcp
    qra = h[H_GREL] * (pa - h[H_PREL]) if pa > h[H_PREL] else 0.0
    dra = h[H_GREL] if pa > h[H_PREL] else 0.0
    qrb = h[H_GREL] * (pb - h[H_PREL]) if pb > h[H_PREL] else 0.0
    drb = h[H_GREL] if pb > h[H_PREL] else 0.0
    qbpa = 0.0
    dbpa = 0.0
    qbpb = 0.0
    dbpb = 0.0
    if bpo > 0.0:
        kb = h[H_KBP] * bpo
        g, dg = orifice_shape(pa - pt, h[H_DPL])
        qbpa, dbpa = kb * g, kb * dg
        g, dg = orifice_shape(pb - pt, h[H_DPL])
        qbpb, dbpb = kb * g, kb * dg
    # external leak (hose burst, leaking fitting) of each chamber to atmosphere
    qxa = 0.0
    dxa = 0.0
    qxb = 0.0
    dxb = 0.0
    patm = h[H_PATM]
    if s[S_LEAK_A] > 0.0:
        g, dg = orifice_shape(pa - patm, h[H_DPL])
        qxa, dxa = s[S_LEAK_A] * g, s[S_LEAK_A] * dg
    if s[S_LEAK_B] > 0.0:
        g, dg = orifice_shape(pb - patm, h[H_DPL])
        qxb, dxb = s[S_LEAK_B] * g, s[S_LEAK_B] * dg
    ca = ba / va
    cb = bb / vb
    f[Y_PA] = ca * (qa - h[H_AA] * v - qint - qra - qbpa - qxa)
    f[Y_PB] = cb * (qb + h[H_AB] * v + qint - qrb - qbpb - qxb)
    jac[Y_PA, Y_PA] = ca * (-lf[4] - lf[5] - cint - dra - dbpa - dxa)
    jac[Y_PA, Y_PB] = ca * cint
    jac[Y_PA, Y_PS] = ca * lf[4]
    jac[Y_PB, Y_PA] = cb * cint
    jac[Y_PB, Y_PB] = cb * (-lf[6] - lf[7] - cint - drb - dbpb - dxb)
    jac[Y_PB, Y_PS] = cb * lf[6]
    # extra volumes in containers joined to the chambers through a resistance (and inertance)
    qha = 0.0
    qhb = 0.0
    loss_hose = 0.0
    if h[H_XMODEL] > 0.5:
        pca, pcb = y[Y_PCA], y[Y_PCB]
        r = h[H_RH]
        cca = effective_bulk_modulus(pca, h[H_BETA], h[H_AIR], h[H_NPOLY], h[H_PATM]) / h[H_VCA]
        ccb = effective_bulk_modulus(pcb, h[H_BETA], h[H_AIR], h[H_NPOLY], h[H_PATM]) / h[H_VCB]
        if h[H_LH] > 0.0:
            ind = h[H_LH]
            qha, qhb = y[Y_QHA], y[Y_QHB]
            f[Y_QHA] = (pa - pca - r * qha) / ind
            f[Y_QHB] = (pb - pcb - r * qhb) / ind
            jac[Y_QHA, Y_PA] = 1.0 / ind
            jac[Y_QHA, Y_PCA] = -1.0 / ind
            jac[Y_QHA, Y_QHA] = -r / ind
            jac[Y_QHB, Y_PB] = 1.0 / ind
            jac[Y_QHB, Y_PCB] = -1.0 / ind
            jac[Y_QHB, Y_QHB] = -r / ind
            jac[Y_PA, Y_QHA] = -ca
            jac[Y_PB, Y_QHB] = -cb
            jac[Y_PCA, Y_QHA] = cca
            jac[Y_PCB, Y_QHB] = ccb
        else:
            qha = (pa - pca) / r
            qhb = (pb - pcb) / r
            jac[Y_PA, Y_PA] -= ca / r
            jac[Y_PA, Y_PCA] += ca / r
            jac[Y_PB, Y_PB] -= cb / r
            jac[Y_PB, Y_PCB] += cb / r
            jac[Y_PCA, Y_PA] = cca / r
            jac[Y_PCA, Y_PCA] = -cca / r
            jac[Y_PCB, Y_PB] = ccb / r
            jac[Y_PCB, Y_PCB] = -ccb / r
        f[Y_PA] -= ca * qha
        f[Y_PB] -= cb * qhb
        f[Y_PCA] = cca * qha
        f[Y_PCB] = ccb * qhb
        loss_hose = r * (qha * qha + qhb * qhb)
    # supply node
    qsrel = 0.0
    qpump = 0.0
    if h[H_SMODEL] > 0.5:
        dsrel = 0.0
        if ps > h[H_SPREL]:
            qsrel = h[H_SGREL] * (ps - h[H_SPREL])
            dsrel = h[H_SGREL]
        ripple = 1.0 + h[H_RIP] * math.sin(2.0 * math.pi * h[H_NPIST] * s[S_PUMP_ANG])
        qpump = h[H_PD] * s[S_PUMP_N] * ripple
        cs = h[H_LINEV] / h[H_BETA] + accumulator_capacitance(ps, h[H_ACCV], h[H_ACCP], h[H_NPOLY])
        f[Y_PS] = (qpump - lf[9] - qsrel) / cs
        jac[Y_PS, Y_PA] = lf[4] / cs
        jac[Y_PS, Y_PB] = lf[6] / cs
        jac[Y_PS, Y_PS] = (-lf[4] - lf[6] - dsrel) / cs
    # bookkeeping
    d[D_QA] = qa
    d[D_QB] = qb
    d[D_QS] = lf[9]
    d[D_QT] = lf[10]
    d[D_LOSS_VALVE] = lf[8]
    d[D_QINT] = qint - qcp
    d[D_QCP] = qcp
    d[D_QRELA] = qra
    d[D_QRELB] = qrb
    d[D_QBPA] = qbpa
    d[D_QBPB] = qbpb
    d[D_LOSS_OTHER] = (
        qint * (pa - pb)
        + (qra + qbpa) * (pa - pt)
        + (qrb + qbpb) * (pb - pt)
        + loss_hose
        + qxa * (pa - patm)
        + qxb * (pb - patm)
    )
    d[D_QPUMP] = qpump
    d[D_QSREL] = qsrel
    d[D_VA] = va
    d[D_VB] = vb
    d[D_QHA] = qha
    d[D_QHB] = qhb
    d[D_LOSS_HOSE] = loss_hose
    d[D_QEXTA] = qxa
    d[D_QEXTB] = qxb


@njit
def _solve(m, r, n) -> None:
    """Solve m x = r in place (x into r) by Gaussian elimination with partial pivoting."""
    for c in range(n):
        piv = c
        big = abs(m[c, c])
        for i in range(c + 1, n):
            if abs(m[i, c]) > big:
                big = abs(m[i, c])
                piv = i
        if piv != c:
            for j in range(n):
                tmp = m[c, j]
                m[c, j] = m[piv, j]
                m[piv, j] = tmp
            tmp = r[c]
            r[c] = r[piv]
            r[piv] = tmp
        inv = 1.0 / m[c, c]
        for i in range(c + 1, n):
            fac = m[i, c] * inv
            if fac != 0.0:
                for j in range(c, n):
                    m[i, j] -= fac * m[c, j]
                r[i] -= fac * r[c]
    for c in range(n - 1, -1, -1):
        acc = r[c]
        for j in range(c + 1, n):
            acc -= m[c, j] * r[j]
        r[c] = acc / m[c, c]


@njit
def _void_update(s, iv, p_new, pcav, vol, h) -> float:
    """Cavitation with memory: the chamber's void (released gas/vapour) grows by the volume the
    floor adds and must be closed by compression before the pressure rises again."""
    beta = effective_bulk_modulus(pcav, h[H_BETA], h[H_AIR], h[H_NPOLY], h[H_PATM])
    void = s[iv] - (p_new - pcav) * vol / beta
    if void > 0.0:
        s[iv] = void
        return pcav
    s[iv] = 0.0
    return pcav - void * beta / vol


@njit
def circuit_step(h, s, buf, k, x, v, diag, work) -> int:
    """Advance one station's circuit from tick ``k`` to ``k + 1``.

    Parameters
    ----------
    h : ndarray (N_H,)
        Packed parameters (:func:`pack_circuit`).
    s : ndarray (N_S,)
        State, updated in place.
    buf : ndarray (DELAY_BUFFER_LEN,)
        Command history per control tick; the command of the control tick containing
        physics step ``k`` must already be pushed.
    k : int
        Physics-step index of the step's start.
    x, v : float
        Rod displacement [m] and velocity [m/s] at the end of the step (after MuJoCo).
    diag : ndarray (N_D,)
        Bookkeeping of the step, written.
    work : ndarray (>= 3 + N_D + 12 + 9,)
        Scratch space.

    Returns
    -------
    int
        0 on success; 1 if a chamber volume is not positive (rod beyond its end stops);
        2 if a pressure became non-finite.
    """
    dt = h[H_DT]
    # spool: command ramp between the delayed samples at the ends of the step
    ua, ub = delayed_command(buf, k, int(h[H_EVERY]), h[H_DELAY])
    spool_fault = int(s[S_SPOOL_FAULT])
    if spool_fault == SPOOL_HARDOVER:
        # torque-motor failure: the spool is driven to its hard-over opening at its own dynamics
        ua = s[S_SPOOL_HO]
        ub = s[S_SPOOL_HO]
    if spool_fault != SPOOL_STUCK:
        z = s[S_X : S_Y + 1]
        spool_step(
            z,
            h[H_PHI : H_PHI + 9].reshape((3, 3)),
            h[H_G0 : H_G0 + 3],
            h[H_G1 : H_G1 + 3],
            ua,
            ub,
            h[H_SLIM],
        )
    xs = s[S_X]
    # by-pass valve: opens (de-energised) or closes at a constant rate over its switching time
    target = 1.0 - s[S_BYPASS]
    if s[S_BPO] != target:
        if h[H_BPT] <= 0.0:
            s[S_BPO] = target
        elif target > s[S_BPO]:
            s[S_BPO] = min(target, s[S_BPO] + dt / h[H_BPT])
        else:
            s[S_BPO] = max(target, s[S_BPO] - dt / h[H_BPT])
    # supply lost: the pump stops; an ideal source decays to return over its decay time
    if s[S_SUPPLY_LOST] > 0.5 and h[H_SMODEL] < 0.5:
        s[S_PS] = h[H_PT] + (s[S_PS] - h[H_PT]) * math.exp(-dt / s[S_SUPPLY_TAU])
    # pump: constant speed, or the servomotor's pressure regulator (explicit, conditional
    # integration)
    if h[H_SMODEL] > 0.5 and s[S_SUPPLY_LOST] > 0.5:
        s[S_PUMP_N] = 0.0
    elif h[H_SMODEL] > 1.5:
        s[S_PUMP_N] = h[H_NMAX]
    elif h[H_SMODEL] > 0.5:
        err = h[H_PS] - s[S_PS]
        n, sat = pump_speed(err, s[S_PUMP_I], h[H_KP], h[H_NMAX])
        if not sat:
            s[S_PUMP_I] += h[H_KI] * err * dt
        s[S_PUMP_N] = n
    va, vb = chamber_volumes(x, h[H_AA], h[H_AB], h[H_STROKE], h[H_VA0], h[H_VB0])
    if va <= 0.0 or vb <= 0.0:
        return 1
    y = work[0:N_Y]
    f = work[N_Y : 2 * N_Y]
    lf = work[2 * N_Y : 2 * N_Y + 12]
    d = work[2 * N_Y + 12 : 2 * N_Y + 12 + N_D]
    jac = work[2 * N_Y + 12 + N_D : 2 * N_Y + 12 + N_D + N_Y * N_Y].reshape((N_Y, N_Y))
    for i in range(N_Y):
        y[i] = s[_Y_STATE[i]]
    _flows(h, s, xs, y, x, v, lf, f, jac, d)
    # linearly implicit Euler: (I - dt J) dy = dt f
    for i in range(N_Y):
        for j in range(N_Y):
            jac[i, j] = -dt * jac[i, j]
        jac[i, i] += 1.0
        f[i] *= dt
    _solve(jac, f, N_Y)
    pa = y[Y_PA] + f[Y_PA]
    pb = y[Y_PB] + f[Y_PB]
    ps = y[Y_PS] + f[Y_PS]
    for i in range(Y_PCA, N_Y):
        s[_Y_STATE[i]] = y[i] + f[i]
    if not (math.isfinite(pa) and math.isfinite(pb) and math.isfinite(ps)):
        return 2
    if h[H_SMODEL] > 0.5:
        s[S_PUMP_ANG] = (s[S_PUMP_ANG] + s[S_PUMP_N] * dt) % 1.0
    pcav = h[H_PCAV]
    if pa < pcav or s[S_VCAV_A] > 0.0:
        pa = _void_update(s, S_VCAV_A, pa, pcav, va, h)
    if pb < pcav or s[S_VCAV_B] > 0.0:
        pb = _void_update(s, S_VCAV_B, pb, pcav, vb, h)
    if ps < pcav:
        ps = pcav
    if s[S_PCA] < pcav:
        s[S_PCA] = pcav
    if s[S_PCB] < pcav:
        s[S_PCB] = pcav
    s[S_PA] = pa
    s[S_PB] = pb
    s[S_PS] = ps
    circuit_bookkeeping(h, s, x, v, diag, work)
    diag[D_UDEL] = ub
    return 0


@njit
def circuit_bookkeeping(h, s, x, v, diag, work) -> None:
    """Fill ``diag`` with the flows, losses, volumes and force at the current state."""
    y = work[0:N_Y]
    f = work[N_Y : 2 * N_Y]
    lf = work[2 * N_Y : 2 * N_Y + 12]
    jac = work[2 * N_Y + 12 + N_D : 2 * N_Y + 12 + N_D + N_Y * N_Y].reshape((N_Y, N_Y))
    for i in range(N_Y):
        y[i] = s[_Y_STATE[i]]
    _flows(h, s, s[S_X], y, x, v, lf, f, jac, diag)
    diag[D_FHYD] = s[S_PA] * h[H_AA] - s[S_PB] * h[H_AB] - h[H_PATM] * (h[H_AA] - h[H_AB])
    diag[D_FSTRIB] = stribeck_excess_force(v, h[H_FC], h[H_FS], h[H_VST], h[H_VSM])


WORK_LEN = 2 * N_Y + 12 + N_D + N_Y * N_Y


@njit
def _run_circuit(h, s0, u, x, v, energised, states, diags):
    s = s0.copy()
    buf = np.zeros(DELAY_BUFFER_LEN)
    diag = np.zeros(N_D)
    work = np.zeros(WORK_LEN)
    n = u.shape[0]
    every = int(h[H_EVERY])
    for k in range(n):
        s[S_BYPASS] = energised[k]
        if k % every == 0:
            command_push(h, s, buf, k // every, u[k])
        code = circuit_step(h, s, buf, k, x[k], v[k], diag, work)
        if code != 0:
            return code, k
        states[k] = s
        diags[k] = diag
    return 0, n


def run_circuit(
    p: CircuitParams,
    dt_s: float,
    command: np.ndarray,
    rod_position_m: np.ndarray,
    rod_velocity_m_s: np.ndarray,
    energised: np.ndarray | None = None,
    initial: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Drive one circuit alone with prescribed valve command and rod motion (no MuJoCo).

    Sample ``k`` of the inputs applies over step k -> k+1 (rod position and velocity at its
    end). Returns the states (n, N_S) and bookkeeping (n, N_D) after each step. For component
    studies and tests: the very functions of the coupled loop, with the mechanics prescribed.
    """
    n = len(command)
    h = pack_circuit(p, dt_s)
    s0 = initial_state(p) if initial is None else np.asarray(initial, dtype=float)
    en = np.ones(n) if energised is None else np.asarray(energised, dtype=float)
    states = np.zeros((n, N_S))
    diags = np.zeros((n, N_D))
    code, k = _run_circuit(
        h, s0, np.asarray(command, dtype=float), np.asarray(rod_position_m, dtype=float),
        np.asarray(rod_velocity_m_s, dtype=float), en, states, diags,
    )  # fmt: skip
    if code != 0:
        from twin.core.errors import DivergenceError

        raise DivergenceError(f"circuit step {k}: code {code} (1 = volume, 2 = non-finite)")
    return states, diags
