"""Run the Hopsan *valve + cylinder + mass + spring* case (:mod:`.vcs_case`) in the twin:
MuJoCo carries the mass, spring and damper, the twin's circuit the valve and cylinder, a compiled
loop of the same kind as the air-load stations' steps them at Hopsan's fixed step."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from twin.core.errors import DivergenceError
from twin.core.jit import njit
from twin.engine.mujoco_step import mj_step_pointer
from twin.experiments.hopsan.slots import N_VCSCH, VCS_CHANNELS, write_vcs_row
from twin.experiments.hopsan.vcs_case import (
    VCS_PART,
    ValveCylinderSpringCase,
    spool_command,
    vcs_circuit,
)
from twin.hydraulics.circuit import (
    VALVE_HISTORY_LEN,
    circuit_bookkeeping,
    circuit_force,
    circuit_step,
    command_push,
    initial_state,
    pack_circuit,
)
from twin.hydraulics.slots import N_HD, N_HW
from twin.mjcf import load_model

__all__ = ["VCS_CHANNELS", "run_valve_cylinder_spring"]


@njit
def _open_loop(step, m_addr, d_addr, qpos, qvel, ctrl, iq, iv, ia, h, s, buf, cmd, xref, k_spring,
               dt, log, diag, work):  # fmt: skip
    """All steps of the open-loop case; logs row k (the state at k dt) every step.
    Returns (status, steps done): 0 ok, 1 chamber volume, 2 pressure non-finite, 3 MuJoCo."""
    n = cmd.shape[0]
    for k in range(n):
        x = qpos[iq]
        v = qvel[iv]
        command_push(h, s, buf, k, cmd[k] / xref)
        ctrl[ia] = circuit_force(h, s, v)
        write_vcs_row(log[k], k * dt, cmd[max(k - 1, 0)], x, v, s, xref, diag, ctrl[ia],
                      k_spring)  # fmt: skip
        step(m_addr, d_addr)
        x1 = qpos[iq]
        v1 = qvel[iv]
        if not (math.isfinite(x1) and math.isfinite(v1)):
            return 3, k + 1
        code = circuit_step(h, s, buf, k, x1, v1, diag, work)
        if code != 0:
            return code, k + 1
    return 0, n


def run_valve_cylinder_spring(
    case: ValveCylinderSpringCase | None = None,
) -> dict[str, np.ndarray]:
    """Run the case and return every logged channel (:data:`VCS_CHANNELS`) as arrays.

    Row k is the state at k dt, k = 0 .. duration/dt (Hopsan's logged instants, the state at the
    end of the step ending there); ``spool_command`` is the command that acted over the step
    ending at row k's time (as Hopsan logs it); forces and flows at row k's pressures.

    Raises
    ------
    DivergenceError
        If the circuit or MuJoCo state becomes non-finite or a chamber volume non-positive.
    """
    case = case or ValveCylinderSpringCase()
    m = load_model(VCS_PART)
    m.opt.timestep = case.timestep_s
    d = mujoco.MjData(m)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "mass_slide")
    iq, iv = int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])
    ia = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "rod_force")
    p = vcs_circuit(case)
    h = pack_circuit(p, case.timestep_s)
    s = initial_state(p)  # chambers at (ps + pt)/2: the symmetric valve's null equilibrium
    n = round(case.duration_s / case.timestep_s) + 1
    cmd = spool_command(case, n)
    buf = np.zeros(VALVE_HISTORY_LEN)
    diag = np.zeros(N_HD)
    work = np.zeros(N_HW)
    log = np.zeros((n, N_VCSCH))
    mujoco.mj_forward(m, d)
    circuit_bookkeeping(h, s, float(d.qpos[iq]), float(d.qvel[iv]), diag, work)
    code, done = _open_loop(
        mj_step_pointer(), m._address, d._address, d.qpos, d.qvel, d.ctrl, iq, iv, ia, h, s, buf,
        cmd, case.spool_stroke_m, float(m.jnt_stiffness[j]), case.timestep_s, log, diag, work,
    )  # fmt: skip
    if code != 0:
        raise DivergenceError(
            f"valve-cylinder-spring diverged at t = {done * case.timestep_s:.6g} s: code {code} "
            "(1 = chamber volume, 2 = pressure non-finite, 3 = MuJoCo state non-finite)"
        )
    return {name: log[:, i].copy() for i, (name, _, _) in enumerate(VCS_CHANNELS)}
