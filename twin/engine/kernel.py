"""The compiled tick loop: sensors, controllers, hydraulics and MuJoCo, all stations, per tick.

One call runs ``n_ticks`` control ticks without returning to Python. MuJoCo's ``mj_step`` is
called through its C entry point (a ctypes function pointer on the very library the Python
bindings loaded), so the whole per-tick hot path is compiled and the Python level runs once per
chunk (logging flush, divergence checks, flight-model exchange in later issues).

Order within tick ``k`` (time t_k = k dt), for each station:
  1. measure the load-cell force from MuJoCo's state at t_k;
  2. force controller -> valve command u_k, pushed into the valve's delay line;
  3. apply the rod force of the pressures p_k (and the Stribeck excess at v_k) to MuJoCo;
  4. log the row of t_k (every ``log_every`` ticks);
then ``mj_step`` (t_k -> t_k+1), then for each station the circuit advances to t_k+1 with the
rod's new position and velocity (symplectic hand-off, see :mod:`twin.hydraulics.circuit`).
"""

from __future__ import annotations

import ctypes
import math
import os
from typing import NamedTuple

import mujoco
import numpy as np

from twin.actuators.ema import ES_I, ema_control
from twin.actuators.sha import sha_control
from twin.controllers.feedforward import (
    F_DELAY,
    F_ON,
    F_RATIO,
    FS_UFF,
    FS_V,
    ff_command,
    speed_estimate,
)
from twin.controllers.filters import KS_NIS, ekf_step, mix_step
from twin.controllers.force import (
    C_AP,
    C_FB,
    C_MIXA,
    FB_LOAD_CELL,
    FB_MIX,
    FB_PRESSURE,
    force_command,
)
from twin.core.jit import njit
from twin.hydraulics.circuit import (
    D_FHYD,
    D_LOSS_OTHER,
    D_LOSS_VALVE,
    D_QA,
    D_QB,
    D_QBPA,
    D_QBPB,
    D_QCP,
    D_QEXTA,
    D_QEXTB,
    D_QHA,
    D_QHB,
    D_QINT,
    D_QPUMP,
    D_QRELA,
    D_QRELB,
    D_QS,
    D_QT,
    D_VA,
    D_VB,
    H_AA,
    H_AB,
    H_PATM,
    H_XMODEL,
    S_BPO,
    S_PA,
    S_PB,
    S_PCA,
    S_PCB,
    S_PS,
    S_VCAV_A,
    S_VCAV_B,
    S_X,
    circuit_force,
    circuit_step,
    command_push,
)
from twin.hydraulics.servo_valve import delayed_command
from twin.safety.supervisor import (
    E_OVERRUN,
    ES_NEXT,
    EV_CODE,
    EV_TICK,
    FL_OVERRUN_UNTIL,
    VS_CAUSE,
    VS_LAST_CTRL,
    VS_LEAK_Q,
    apply_event,
    apply_sensor_fault,
    overrun_start,
    supervise,
)
from twin.sensors.models import SEN_LC, SEN_PA, SEN_PB, SEN_X, sense

__all__ = ["STATION_CHANNELS", "Packed", "mj_step_pointer", "run_ticks"]

# station id row layout
I_ROD_QPOS, I_ROD_DOF, I_LC_QPOS, I_ACT, I_SURF_QPOS, I_DUT_QPOS = 0, 1, 2, 3, 4, 5
I_DUT_DOF, I_ROTOR_DOF, I_DUT_ACT = 6, 7, 8
N_I = 9

# station configuration row
SP_LC_K, SP_REF_MODE, SP_REF_GAIN, SP_R, SP_DUT_TYPE = 0, 1, 2, 3, 4
N_SP = 5
REF_PROFILE, REF_DUT_POSITION = 0, 1
DUT_NONE, DUT_EMA, DUT_SHA = 0, 1, 2

# per-station log channels: (name, unit, description); the kernel writes them in this order
STATION_CHANNELS = (
    ("force_ref", "N", "load-cylinder force reference (open loop: valve command reference)"),
    ("force_meas", "N", "load-cell force, positive in compression (cylinder pushing)"),
    ("force_hyd", "N", "pressure force pA*AA - pB*AB on the piston"),
    ("valve_cmd", "1", "valve command, units of rated opening"),
    ("spool", "1", "spool position, units of rated opening"),
    ("p_a", "Pa", "chamber A pressure (absolute)"),
    ("p_b", "Pa", "chamber B pressure (absolute)"),
    ("p_s", "Pa", "supply pressure (absolute)"),
    ("x_rod", "m", "load-cylinder rod displacement from mid-stroke"),
    ("v_rod", "m/s", "load-cylinder rod velocity"),
    ("surface_angle", "rad", "control-surface hinge angle"),
    ("dut_x", "m", "actuator-under-test rod displacement"),
    ("q_a", "m^3/s", "servo-valve flow into chamber A"),
    ("q_b", "m^3/s", "servo-valve flow into chamber B"),
    ("q_supply", "m^3/s", "flow from the supply into the servo valve"),
    ("q_return", "m^3/s", "flow from the servo valve to return"),
    ("q_leak_int", "m^3/s", "internal leakage A -> B"),
    ("q_relief_a", "m^3/s", "chamber A relief flow to return"),
    ("q_relief_b", "m^3/s", "chamber B relief flow to return"),
    ("q_bypass_a", "m^3/s", "chamber A by-pass flow to return"),
    ("q_bypass_b", "m^3/s", "chamber B by-pass flow to return"),
    ("q_pump", "m^3/s", "pump delivery (pump_accumulator supply)"),
    ("loss_valve", "W", "throttling loss in the servo-valve lands"),
    ("loss_other", "W", "leakage, relief and by-pass losses"),
    ("vol_a", "m^3", "chamber A volume"),
    ("vol_b", "m^3", "chamber B volume"),
    ("vol_gas_a", "m^3", "void (gas/vapour) volume in A, opened at the cavitation floor"),
    ("vol_gas_b", "m^3", "void (gas/vapour) volume in B, opened at the cavitation floor"),
    ("dut_cmd", "m", "actuator-under-test position command"),
    ("dut_v", "m/s", "actuator-under-test rod velocity"),
    ("dut_load", "N", "load on the actuator under test opposing its extension (load cell)"),
    ("dut_current", "A", "EMA motor current (0 for an SHA)"),
    ("dut_motor_speed", "rad/s", "EMA motor speed (0 for an SHA)"),
    ("dut_valve_cmd", "1", "SHA valve command (0 for an EMA)"),
    ("dut_p_a", "Pa", "SHA chamber A pressure (0 for an EMA)"),
    ("dut_p_b", "Pa", "SHA chamber B pressure (0 for an EMA)"),
    ("v_est", "m/s", "DUT speed estimated by the feed-forward's DUT model"),
    ("valve_cmd_ff", "1", "feed-forward part of the valve command"),
    ("force_lc_meas", "N", "load-cell sensor output"),
    ("p_a_meas", "Pa", "pressure sensor A output (at the container if there is one)"),
    ("p_b_meas", "Pa", "pressure sensor B output (at the container if there is one)"),
    ("dut_x_meas", "m", "DUT position sensor output"),
    ("force_pressure", "N", "load pressure times area from the pressure sensors"),
    ("force_mix", "N", "mix-filter output"),
    ("force_feedback", "N", "force signal the controller fed back"),
    ("ekf_nis", "1", "EKF normalised innovation squared"),
    ("p_ca", "Pa", "container A pressure (= chamber A without containers)"),
    ("p_cb", "Pa", "container B pressure (= chamber B without containers)"),
    ("q_hose_a", "m^3/s", "flow from chamber A into its container"),
    ("q_hose_b", "m^3/s", "flow from chamber B into its container"),
    ("safety_cause", "1", "rig supervisor: 0 armed, else the latched trip cause"),
    ("bypass_opening", "1", "by-pass valve opening: 0 closed (energised), 1 open"),
    ("q_leak_ext", "m^3/s", "external leakage of both chambers to atmosphere (injected faults)"),
    ("q_cross_relief", "m^3/s", "cross-port relief (force limiter) flow A -> B"),
    ("q_leak_est", "m^3/s", "rig supervisor's oil-balance leak estimate (low-passed)"),
)
N_CH = len(STATION_CHANNELS)
(
    C_FREF, C_FMEAS, C_FHYD, C_U, C_SPOOL, C_PA, C_PB, C_PS, C_XROD, C_VROD, C_SURF, C_DUTX,
    C_QA, C_QB, C_QS, C_QT, C_QINT, C_QRELA, C_QRELB, C_QBPA, C_QBPB, C_QPUMP, C_LOSSV,
    C_LOSSO, C_VA, C_VB, C_VGA, C_VGB, C_DUTCMD, C_DUTV, C_DUTLOAD, C_DUTI, C_DUTW, C_DUTU,
    C_DUTPA, C_DUTPB, C_VEST, C_UFF, C_FLCM, C_PAM, C_PBM, C_XM, C_FP, C_FMIX, C_FFB, C_NIS,
    C_PCA, C_PCB, C_QHA, C_QHB, C_SAFETY, C_BPO, C_QEXT, C_QCP, C_QLEST,
) = range(N_CH)  # fmt: skip


class Packed(NamedTuple):
    """Flat per-station arrays the compiled loop reads and updates (rows = stations)."""

    ids: np.ndarray  # (ns, N_I) int64
    sp: np.ndarray  # (ns, N_SP) station configuration
    hp: np.ndarray  # load circuit parameters (ns, N_H)
    hs: np.ndarray  # load circuit state (ns, N_S)
    bufs: np.ndarray  # load valve command history (ns, DELAY_BUFFER_LEN)
    diag: np.ndarray  # load circuit bookkeeping (ns, N_D)
    cp: np.ndarray  # force controller (ns, N_C)
    ucur: np.ndarray  # held load valve command (ns,)
    fp: np.ndarray  # feed-forward (ns, N_F)
    fs: np.ndarray  # feed-forward state (ns, N_FS)
    fbuf: np.ndarray  # DUT command history for the model's delay (ns, FF_DELAY_LEN)
    ep: np.ndarray  # EMA parameters (ns, N_E)
    es: np.ndarray  # EMA controller state (ns, N_ES)
    dhp: np.ndarray  # SHA circuit parameters (ns, N_H)
    dhs: np.ndarray  # SHA circuit state (ns, N_S)
    dbufs: np.ndarray  # SHA valve command history
    ddiag: np.ndarray  # SHA circuit bookkeeping
    dcp: np.ndarray  # SHA position controller (ns, 2)
    dcur: np.ndarray  # held DUT effort: EMA torque [N m] or SHA valve command [1] (ns,)
    fref: np.ndarray  # current force reference (ns,)
    senp: np.ndarray  # sensor parameters (ns, N_SEN, N_SPF)
    sens: np.ndarray  # sensor filter states (ns, N_SEN)
    meas: np.ndarray  # latest sensor outputs and fed-back signals (ns, 8)
    mix: np.ndarray  # mix-filter state (ns,)
    kp: np.ndarray  # EKF parameters (ns, N_K)
    ks: np.ndarray  # EKF state (ns, N_KS)
    svp: np.ndarray  # supervisor limits (ns, N_VP)
    svs: np.ndarray  # supervisor state (ns, N_VS)
    flt: np.ndarray  # injected sensor faults and controller overrun (ns, N_FL)
    work: np.ndarray  # scratch
    ev: np.ndarray  # event schedule (n_events, N_EV), sorted by tick
    evs: np.ndarray  # event state: next event, trip-log entries (int64)
    trips: np.ndarray  # trip log (MAX_LOG, N_LOG)


def mj_step_pointer():
    """ctypes function pointer to ``mj_step`` of the library the bindings use."""
    libdir = os.path.dirname(mujoco.__file__)
    names = [n for n in os.listdir(libdir) if n.startswith("libmujoco.so")]
    lib = ctypes.CDLL(os.path.join(libdir, sorted(names)[-1]))
    proto = ctypes.CFUNCTYPE(None, ctypes.c_uint64, ctypes.c_uint64)
    return proto(ctypes.cast(lib.mj_step, ctypes.c_void_p).value)


# latest measurements per station (pk.meas columns)
M_FLC, M_PA, M_PB, M_X, M_FP, M_FMIX, M_FFB, M_VEST = 0, 1, 2, 3, 4, 5, 6, 7


@njit
def _control_tick(pk, i, j, k, kc, qpos, qvel, ref, dt, dtc):
    """Sensors, DUT controller, force reference, feed-forward, feedback filters, the rig
    supervisor and the force controller of station ``i`` at control tick ``kc`` (physics step
    ``k``)."""
    ids = pk.ids[i]
    sp = pk.sp[i]
    hs = pk.hs[i]
    hp = pk.hp[i]
    senp = pk.senp[i]
    sens = pk.sens[i]
    meas = pk.meas[i]
    # sensors (noise samples: ref[j, i, 2:6])
    flt = pk.flt
    f_lc = sense(senp, sens, SEN_LC, -sp[SP_LC_K] * qpos[ids[I_LC_QPOS]], ref[j, i, 2])
    f_lc = apply_sensor_fault(flt, i, SEN_LC, f_lc)
    cont = hp[H_XMODEL] > 0.5
    pa_m = sense(senp, sens, SEN_PA, hs[S_PCA] if cont else hs[S_PA], ref[j, i, 3])
    pa_m = apply_sensor_fault(flt, i, SEN_PA, pa_m)
    pb_m = sense(senp, sens, SEN_PB, hs[S_PCB] if cont else hs[S_PB], ref[j, i, 4])
    pb_m = apply_sensor_fault(flt, i, SEN_PB, pb_m)
    dq = ids[I_DUT_QPOS]
    x_d = sense(senp, sens, SEN_X, qpos[dq] if dq >= 0 else 0.0, ref[j, i, 5])
    x_d = apply_sensor_fault(flt, i, SEN_X, x_d)
    meas[M_FLC] = f_lc
    meas[M_PA] = pa_m
    meas[M_PB] = pb_m
    meas[M_X] = x_d
    load_dut = -f_lc / sp[SP_R]
    x_cmd = ref[j, i, 1]
    dut_type = int(sp[SP_DUT_TYPE])
    if dut_type == DUT_EMA:
        pk.dcur[i] = ema_control(pk.ep[i], pk.es[i], x_cmd, x_d, qvel[ids[I_ROTOR_DOF]], dtc)
    elif dut_type == DUT_SHA:
        pk.dcur[i] = sha_control(pk.dcp[i], x_cmd, x_d)
        command_push(pk.dhp[i], pk.dhs[i], pk.dbufs[i], kc, pk.dcur[i])
    if sp[SP_REF_MODE] == REF_DUT_POSITION:
        f_ref = -sp[SP_R] * sp[SP_REF_GAIN] * x_d
    else:
        f_ref = ref[j, i, 0]
    pk.fref[i] = f_ref
    u_ff = 0.0
    v_est = 0.0
    fp = pk.fp[i]
    if fp[F_ON] > 0.5:
        buf = pk.fbuf[i]
        buf[kc % buf.shape[0]] = x_cmd
        x_del, _ = delayed_command(buf, kc, 1, fp[F_DELAY])
        v_est = speed_estimate(fp, pk.fs[i], x_del, x_d, load_dut, dtc)
        u_ff = ff_command(fp, v_est, pa_m - pb_m)
        pk.fs[i, FS_UFF] = u_ff
    # feedback signal
    cp = pk.cp[i]
    f_p = pa_m * hp[H_AA] - pb_m * hp[H_AB] - hp[H_PATM] * (hp[H_AA] - hp[H_AB])
    fb = int(cp[C_FB])
    f_mix = mix_step(pk.mix, i, cp[C_MIXA], f_lc, f_p)
    if fb == FB_LOAD_CELL:
        f_fb = f_lc
    elif fb == FB_PRESSURE:
        f_fb = f_p
    elif fb == FB_MIX:
        f_fb = f_mix
    else:
        v_piston = fp[F_RATIO] * v_est
        pl = ekf_step(pk.kp[i], pk.ks[i], pk.ucur[i], v_piston, f_mix / cp[C_AP])
        f_fb = pl * cp[C_AP]
    meas[M_FP] = f_p
    meas[M_FMIX] = f_mix
    meas[M_FFB] = f_fb
    # the supervisor judges this tick's sensor outputs before any command leaves
    _supervise(pk, i, k, qpos, qvel, dt, dtc)
    if pk.svs[i, VS_CAUSE] != 0.0:
        pk.ucur[i] = 0.0  # tripped: the supervisor has switched the valve drive off
    else:
        pk.ucur[i] = force_command(cp, f_ref, f_fb, u_ff)
    command_push(pk.hp[i], pk.hs[i], pk.bufs[i], kc, pk.ucur[i])


@njit
def _supervise(pk, i, k, qpos, qvel, dt, dtc):
    """The rig supervisor of station ``i`` at control tick step ``k`` (reads the outputs the
    sensors last gave)."""
    sp = pk.sp[i]
    meas = pk.meas[i]
    f_true = -sp[SP_LC_K] * qpos[pk.ids[i, I_LC_QPOS]]
    ids = pk.ids[i]
    supervise(pk.svp[i], pk.svs[i], pk.hs[i], pk.hp[i], pk.diag[i], pk.trips, pk.evs, i, k, dt,
              dtc, sp[SP_R], -f_true / sp[SP_R], meas[M_FLC], meas[M_PA], meas[M_PB], meas[M_X],
              meas[M_FP], pk.fref[i] - meas[M_FFB], qpos[ids[I_ROD_QPOS]],
              qvel[ids[I_ROD_DOF]])  # fmt: skip


@njit
def _log_row(pk, i, r, qpos, qvel, x_cmd):
    ids = pk.ids[i]
    hs = pk.hs[i]
    diag = pk.diag[i]
    c0 = 1 + i * N_CH
    f_lc = -pk.sp[i, SP_LC_K] * qpos[ids[I_LC_QPOS]]
    r[c0 + C_FREF] = pk.fref[i]
    r[c0 + C_FMEAS] = f_lc
    r[c0 + C_FHYD] = diag[D_FHYD]
    r[c0 + C_U] = pk.ucur[i]
    r[c0 + C_SPOOL] = hs[S_X]
    r[c0 + C_PA] = hs[S_PA]
    r[c0 + C_PB] = hs[S_PB]
    r[c0 + C_PS] = hs[S_PS]
    r[c0 + C_XROD] = qpos[ids[I_ROD_QPOS]]
    r[c0 + C_VROD] = qvel[ids[I_ROD_DOF]]
    sq = ids[I_SURF_QPOS]
    r[c0 + C_SURF] = qpos[sq] if sq >= 0 else 0.0
    dq = ids[I_DUT_QPOS]
    r[c0 + C_DUTX] = qpos[dq] if dq >= 0 else 0.0
    r[c0 + C_QA] = diag[D_QA]
    r[c0 + C_QB] = diag[D_QB]
    r[c0 + C_QS] = diag[D_QS]
    r[c0 + C_QT] = diag[D_QT]
    r[c0 + C_QINT] = diag[D_QINT]
    r[c0 + C_QRELA] = diag[D_QRELA]
    r[c0 + C_QRELB] = diag[D_QRELB]
    r[c0 + C_QBPA] = diag[D_QBPA]
    r[c0 + C_QBPB] = diag[D_QBPB]
    r[c0 + C_QPUMP] = diag[D_QPUMP]
    r[c0 + C_LOSSV] = diag[D_LOSS_VALVE]
    r[c0 + C_LOSSO] = diag[D_LOSS_OTHER]
    r[c0 + C_VA] = diag[D_VA]
    r[c0 + C_VB] = diag[D_VB]
    r[c0 + C_VGA] = hs[S_VCAV_A]
    r[c0 + C_VGB] = hs[S_VCAV_B]
    dd = ids[I_DUT_DOF]
    r[c0 + C_DUTV] = qvel[dd] if dd >= 0 else 0.0
    r[c0 + C_DUTLOAD] = -f_lc / pk.sp[i, SP_R]
    dut_type = int(pk.sp[i, SP_DUT_TYPE])
    r[c0 + C_DUTI] = pk.es[i, ES_I] if dut_type == DUT_EMA else 0.0
    rd = ids[I_ROTOR_DOF]
    r[c0 + C_DUTW] = qvel[rd] if (dut_type == DUT_EMA and rd >= 0) else 0.0
    r[c0 + C_DUTU] = pk.dcur[i] if dut_type == DUT_SHA else 0.0
    r[c0 + C_DUTPA] = pk.dhs[i, S_PA] if dut_type == DUT_SHA else 0.0
    r[c0 + C_DUTPB] = pk.dhs[i, S_PB] if dut_type == DUT_SHA else 0.0
    r[c0 + C_VEST] = pk.fs[i, FS_V]
    r[c0 + C_UFF] = pk.fs[i, FS_UFF]
    r[c0 + C_DUTCMD] = x_cmd
    meas = pk.meas[i]
    r[c0 + C_FLCM] = meas[M_FLC]
    r[c0 + C_PAM] = meas[M_PA]
    r[c0 + C_PBM] = meas[M_PB]
    r[c0 + C_XM] = meas[M_X]
    r[c0 + C_FP] = meas[M_FP]
    r[c0 + C_FMIX] = meas[M_FMIX]
    r[c0 + C_FFB] = meas[M_FFB]
    r[c0 + C_NIS] = pk.ks[i, KS_NIS]
    cont = pk.hp[i, H_XMODEL] > 0.5
    r[c0 + C_PCA] = hs[S_PCA] if cont else hs[S_PA]
    r[c0 + C_PCB] = hs[S_PCB] if cont else hs[S_PB]
    r[c0 + C_QHA] = diag[D_QHA]
    r[c0 + C_QHB] = diag[D_QHB]
    r[c0 + C_SAFETY] = pk.svs[i, VS_CAUSE]
    r[c0 + C_BPO] = hs[S_BPO]
    r[c0 + C_QEXT] = diag[D_QEXTA] + diag[D_QEXTB]
    r[c0 + C_QCP] = diag[D_QCP]
    r[c0 + C_QLEST] = pk.svs[i, VS_LEAK_Q]


@njit
def run_ticks(step, m_addr, d_addr, qpos, qvel, ctrl, pk, ref, k0, n_ticks, log_every, log_buf,
              dt, ctrl_every, qlog):  # fmt: skip
    """Run ``n_ticks`` physics steps from step ``k0``; controllers act every ``ctrl_every``
    steps (their commands are held in between).

    ``ref`` (n_ticks, stations, 6): force reference profile [N] (or open-loop valve command
    [1]), DUT position command [m], and unit-variance noise samples of the four sensors (load
    cell, pressure A, pressure B, DUT position) at each step.

    Returns
    -------
    (status, ticks_done, rows, station, which)
        status 0 = ok; 1 = chamber volume non-positive; 2 = pressure non-finite;
        3 = MuJoCo state non-finite. ``station`` is the failing station index, ``which`` 0 for
        the load circuit, 1 for the SHA's.
    """
    ns = pk.ids.shape[0]
    rows = 0
    dtc = dt * ctrl_every
    work = pk.work
    ev = pk.ev
    evs = pk.evs
    for j in range(n_ticks):
        k = k0 + j
        do_log = (k % log_every) == 0
        while evs[ES_NEXT] < ev.shape[0] and ev[evs[ES_NEXT], EV_TICK] <= k:
            e = ev[evs[ES_NEXT]]
            if int(e[EV_CODE]) == E_OVERRUN:
                overrun_start(pk, e, k, ns)
            else:
                apply_event(pk, e, ns)
            evs[ES_NEXT] += 1
        for i in range(ns):
            ids = pk.ids[i]
            if k % ctrl_every == 0:
                if k >= pk.flt[i, FL_OVERRUN_UNTIL]:
                    pk.svs[i, VS_LAST_CTRL] = k
                    _control_tick(pk, i, j, k, k // ctrl_every, qpos, qvel, ref, dt, dtc)
                else:
                    # overrun: the controller misses its tick, its supervisor (own task) runs
                    _supervise(pk, i, k, qpos, qvel, dt, dtc)
            ctrl[ids[I_ACT]] = circuit_force(pk.hp[i], pk.hs[i], qvel[ids[I_ROD_DOF]])
            dut_type = int(pk.sp[i, SP_DUT_TYPE])
            if dut_type == DUT_EMA:
                ctrl[ids[I_DUT_ACT]] = pk.dcur[i]
            elif dut_type == DUT_SHA:
                ctrl[ids[I_DUT_ACT]] = circuit_force(pk.dhp[i], pk.dhs[i], qvel[ids[I_DUT_DOF]])
            if do_log:
                log_buf[rows, 0] = k * dt
                _log_row(pk, i, log_buf[rows], qpos, qvel, ref[j, i, 1])
        if do_log:
            if qlog.shape[0] > rows:
                qlog[rows, :] = qpos
            rows += 1
        step(m_addr, d_addr)
        for i in range(ns):
            ids = pk.ids[i]
            x = qpos[ids[I_ROD_QPOS]]
            v = qvel[ids[I_ROD_DOF]]
            if not (math.isfinite(x) and math.isfinite(v)):
                return 3, j + 1, rows, i, 0
            code = circuit_step(pk.hp[i], pk.hs[i], pk.bufs[i], k, x, v, pk.diag[i], work)
            if code != 0:
                return code, j + 1, rows, i, 0
            if int(pk.sp[i, SP_DUT_TYPE]) == DUT_SHA:
                xd = qpos[ids[I_DUT_QPOS]]
                vd = qvel[ids[I_DUT_DOF]]
                code = circuit_step(pk.dhp[i], pk.dhs[i], pk.dbufs[i], k, xd, vd, pk.ddiag[i],
                                    work)  # fmt: skip
                if code != 0:
                    return code, j + 1, rows, i, 1
    return 0, n_ticks, rows, -1, 0
