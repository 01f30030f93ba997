"""The control loader's compiled loop ([CL], SPEC 3): sensors, supervisor, dynamic inversion
and ``mj_step`` of the active stick, one flight frame at a time.

Order within step ``k``: the grip force and LVDT filters take their samples; due events apply;
the supervisor judges the sensors (and the motor encoder) before the controller; the dynamic
inversion sets the current (held through an overrun; zero after a trip); the motor, pilot and
passive-feel torques go to MuJoCo; the row of t_k is logged; then ``mj_step``.
"""

from __future__ import annotations

import math

from twin.controllers.loader import di_step, stribeck_excess
from twin.controllers.slots import (
    DI_ARM,
    DI_KTN,
    DI_PK1,
    DI_PK2,
    DIS_E,
    DIS_I,
    DIS_RATE,
    DIS_TD,
    DIS_TDD,
    DIS_TDDD,
    DIS_THAT,
    DIS_THPREV,
    DIS_XI,
)
from twin.core.jit import njit
from twin.engine.consistency import stick_balance_step
from twin.engine.slots import (
    SID_DOF,
    SID_MOTOR,
    SID_PILOT,
    SID_QPOS,
    SLS_GRIP,
    SLS_I_ACT,
    SLS_LVDT,
    SSEN_F_ALPHA,
    SSEN_F_STD,
    SSEN_X_ALPHA,
    SSEN_X_STD,
    write_stick_row,
)
from twin.safety.loader_events import loader_apply_event, loader_sensor_out
from twin.safety.loader_supervisor import loader_supervise
from twin.safety.slots import (
    EVC_NEXT,
    LEV_TICK,
    LF_OVERRUN_UNTIL,
    LF_RUNAWAY,
    LP_ENC_Q,
    LP_GEAR,
    LSEN_F,
    LSEN_X,
    LV_LAST_CTRL,
)

__all__ = ["stick_ticks"]


@njit
def stick_ticks(step, m_addr, d_addr, qpos, qvel, ctrl, qfrc, qfrc_con, ids, row, st, sen,
                table, force, noise, i_open, qbar, alpha_t, dt, k0, n, log_every, log,
                flight, vp, svs, flt, ev, evs, trips, qfrc_act, qfrc_passive, qfrc_bias, inertia,
                damping, sb):  # fmt: skip
    """Run ``n`` steps from step ``k0``: ``force`` [N] the pilot's force, ``noise`` (n, 2) the
    unit noise samples of the grip force and the LVDT, ``i_open`` [A] the open-loop current,
    ``qbar`` [Pa] and ``alpha_t`` [rad] held from the last flight frame.

    ``qfrc_act``, ``qfrc_passive``, ``qfrc_bias`` are MuJoCo's generalised forces, ``inertia``
    [kg m^2] and ``damping`` [N m s/rad] the axis's, ``sb`` the energy-balance accumulators
    (:mod:`twin.engine.consistency`).

    Returns (status, steps done, rows logged): 0 ok, 1 MuJoCo state non-finite, 2 a non-finite
    reading reached the controller (supervisor off).
    """
    q, dof, a_m, a_p = ids[SID_QPOS], ids[SID_DOF], ids[SID_MOTOR], ids[SID_PILOT]
    gear, qe = vp[LP_GEAR], vp[LP_ENC_Q]
    rows = 0
    for j in range(n):
        k = k0 + j
        th = qpos[q]
        w = qvel[dof]
        # sensors: first-order low-passes with white noise
        st[SLS_GRIP] += sen[SSEN_F_ALPHA] * (force[j] + sen[SSEN_F_STD] * noise[j, 0]
                                             - st[SLS_GRIP])  # fmt: skip
        st[SLS_LVDT] += sen[SSEN_X_ALPHA] * (th + sen[SSEN_X_STD] * noise[j, 1] - st[SLS_LVDT])
        while evs[EVC_NEXT] < ev.shape[0] and ev[evs[EVC_NEXT], LEV_TICK] <= k:
            loader_apply_event(ev[evs[EVC_NEXT]], flt, svs, trips, evs, k, st[SLS_GRIP],
                               st[SLS_LVDT], force[j], th)  # fmt: skip
            evs[EVC_NEXT] += 1
        f_m = loader_sensor_out(flt, LSEN_F, st[SLS_GRIP])
        th_m = loader_sensor_out(flt, LSEN_X, st[SLS_LVDT])
        # motor encoder through the (rigid) gearbox, quantised, read at the stick
        th_enc = math.floor(gear * th / qe + 0.5) * qe / gear
        cause = loader_supervise(vp, svs, trips, evs, k, dt, f_m, th_m, th_enc, st[SLS_I_ACT],
                                 force[j], th)  # fmt: skip
        if cause != 0:
            # power stage off; the controller held in reset, its model stick at the stick
            if math.isfinite(th_m):
                st[DIS_TD] = th_m
                st[DIS_THPREV] = th_m
            st[DIS_TDD] = st[DIS_TDDD] = st[DIS_RATE] = st[DIS_XI] = st[DIS_THAT] = 0.0
            st[DIS_I] = st[DIS_E] = 0.0
            i = 0.0
        else:
            if k >= flt[LF_OVERRUN_UNTIL]:
                di_step(row, st, table, th_m, f_m * row[DI_ARM], qbar, alpha_t, i_open[j], dt)
                svs[LV_LAST_CTRL] = k
            i = st[DIS_I]  # held through an overrun
            if flt[LF_RUNAWAY] != 0.0:
                i = flt[LF_RUNAWAY]  # the amplifier drives its limit, whatever the command
        if not math.isfinite(i):
            return 2, j, rows
        st[SLS_I_ACT] = i
        ctrl[a_m] = row[DI_KTN] * i
        ctrl[a_p] = force[j]
        strib = stribeck_excess(row, w)
        qfrc[dof] = -row[DI_PK1] * th - row[DI_PK2] * th**3 - strib
        if k % log_every == 0:
            r = log[rows]
            r[0] = k * dt
            write_stick_row(r, th, th_m, w, st, force[j], f_m, i, row, qfrc_con, dof, strib,
                            flight, cause, th_enc)  # fmt: skip
            rows += 1
        step(m_addr, d_addr)
        if not (math.isfinite(qpos[q]) and math.isfinite(qvel[dof])):
            return 1, j + 1, rows
        # energy balance of the step just taken: the forces MuJoCo computed at its start, the
        # damping at the step's end velocity (implicitfast integrates it implicitly)
        d_impl = -damping * (qvel[dof] - w)
        tau_diss = qfrc_passive[dof] + d_impl + qfrc_con[dof] - strib
        tau = (qfrc_act[dof] + qfrc[dof] + qfrc_passive[dof] + d_impl + qfrc_con[dof]
               - qfrc_bias[dof])  # fmt: skip
        stick_balance_step(sb, qvel[dof], inertia, tau, qfrc_act[dof], tau_diss, dt)
    return 0, n, rows
