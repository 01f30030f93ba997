"""One air-load station built from a scenario: parameters set onto the MuJoCo model and the
flat rows of every subsystem packed for the compiled loop.

The scenario is the single source of truth: seal friction, load-cell stiffness and damping,
the EMA's rotor inertia, viscous friction and screw lead are written into the MJCF model here,
so that no number lives in two places.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import SimpleNamespace

import mujoco
import numpy as np

from twin.actuators.ema import pack_ema
from twin.actuators.sha import pack_sha_controller
from twin.actuators.slots import N_EMAS
from twin.config.inputs import RunParams
from twin.config.parts import PARTS
from twin.config.scenario import Scenario, StationConfig
from twin.controllers.feedforward import FEEDFORWARD_HISTORY_LEN, fit_inverse_flow, pack_feedforward
from twin.controllers.filters import ekf_initial_state, pack_ekf
from twin.controllers.force import pack_force_controller
from twin.controllers.slots import N_FFS
from twin.core.errors import ScenarioError
from twin.engine.consistency import balance_init
from twin.engine.kernel import Packed
from twin.engine.layouts import DUT_TYPES, FORCE_PATH_IDS, STATION_CONFIG, STATION_IDS
from twin.engine.slots import (
    DUT_EMA,
    DUT_FMU,
    DUT_NONE,
    DUT_SHA,
    FV_WEIGHT,
    ID_DUT_QPOS,
    ID_LC_QPOS,
    ID_ROD_QPOS,
    N_CB,
    N_FV,
)
from twin.hydraulics.circuit import (
    VALVE_HISTORY_LEN,
    circuit_bookkeeping,
    initial_state,
    pack_circuit,
)
from twin.hydraulics.slots import HS_PA, HS_PB, N_HD, N_HW
from twin.hydraulics.steady import flow_gains
from twin.mjcf import set_ema_drive, station_ids
from twin.safety.events import pack_events
from twin.safety.slots import N_EV, N_EVC, N_FL, N_TL, N_VS
from twin.safety.supervisor import MAX_LOG, pack_safety
from twin.sensors.models import pack_sensors
from twin.sensors.slots import N_M, N_SEN, SEN_LC, SEN_PA, SEN_PB, SEN_X

__all__ = [
    "StationLayout",
    "build_station",
    "load_cell_damping_n_s_m",
    "stack_stations",
]

_OBJ = mujoco.mjtObj


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, required: bool = True) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0 and required:
        raise ScenarioError(f"the station model has no element {name!r}")
    return i


def load_cell_damping_n_s_m(mech, rod_mass_kg: float) -> float:
    """Load-cell damping [N s/m] from its damping ratio for the rod ringing against it."""
    return (
        2.0 * mech.load_cell_damping_ratio * math.sqrt(mech.load_cell_stiffness_n_m * rod_mass_kg)
    )


@dataclass(frozen=True)
class StationLayout:
    """What the orchestrator needs to know of a built station."""

    name: str
    dut_type: int
    dut_lock_eq: int
    force_ratio: float  # R = r_dut / r_load: load force per DUT-side force ([AL] eq. 28)
    inverse_flow_max_error: float
    dut_screw_eq: int = -1  # the EMA's ball-screw equality (-1 none)


def _arm(model, data, hinge_q, trunnion, pin, hinge_site) -> float:
    """Moment arm [m] of a rod (trunnion -> pin) about the hinge axis (y) at the current state."""
    p_pin = data.site_xpos[pin]
    p_tr = data.site_xpos[trunnion]
    p_h = data.site_xpos[hinge_site]
    u = (p_pin - p_tr) / np.linalg.norm(p_pin - p_tr)
    return float(abs(np.cross(p_pin - p_h, u)[1]))


def build_station(
    sc: StationConfig,
    run: RunParams,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    prefix: str = "",
) -> tuple[StationLayout, dict[str, np.ndarray]]:
    """Set station ``sc``'s parameters onto ``model`` (its elements named ``prefix...``) and
    pack the station's rows for the clock ``run``.

    Returns the layout and a dict of one-row arrays (the fields of :class:`Packed`).
    """
    m, d = model, data
    mech, cyl = sc.mechanics, sc.hydraulics.cylinder
    dt, dtc = run.physics_dt_s, run.control_dt_s
    load = prefix + ("load_" if _id(m, _OBJ.mjOBJ_JOINT, prefix + "load_rod_slide", False) >= 0
                     else "")  # fmt: skip
    rod_j = _id(m, _OBJ.mjOBJ_JOINT, load + "rod_slide")
    lc_j = _id(m, _OBJ.mjOBJ_JOINT, load + "load_cell_slide")
    act = _id(m, _OBJ.mjOBJ_ACTUATOR, load + "force")
    surf_j = _id(m, _OBJ.mjOBJ_JOINT, prefix + "surface_hinge", False)
    dut_j = _id(m, _OBJ.mjOBJ_JOINT, prefix + "dut_slide", False)
    rotor_j = _id(m, _OBJ.mjOBJ_JOINT, prefix + "dut_rotor_hinge", False)
    lock_eq = _id(m, _OBJ.mjOBJ_EQUALITY, prefix + "dut_lock", False)
    rod_dof = int(m.jnt_dofadr[rod_j])
    lc_dof = int(m.jnt_dofadr[lc_j])
    m.dof_frictionloss[rod_dof] = cyl.seal_coulomb_force_n
    m.dof_damping[rod_dof] = cyl.seal_viscous_n_s_m
    m.jnt_stiffness[lc_j] = mech.load_cell_stiffness_n_m
    rod_mass = float(m.body_mass[m.jnt_bodyid[rod_j]])
    m.dof_damping[lc_dof] = (
        2.0 * mech.load_cell_damping_ratio * math.sqrt(mech.load_cell_stiffness_n_m * rod_mass)
    )
    # the actuator under test
    if dut_j < 0:
        if not mech.dut_locked:
            raise ScenarioError("mechanics.dut_locked = false: this station has no DUT")
        dut_type = DUT_NONE
    elif mech.dut_locked:
        dut_type = DUT_NONE
    elif sc.dut_fmu.fmu:
        dut_type = DUT_FMU  # stepped by twin.cosim.dut_fmu at the control rate
    elif rotor_j >= 0:
        dut_type = DUT_EMA
    else:
        dut_type = DUT_SHA
    dut_act = -1
    rotor_dof = -1
    screw_eq = _id(m, _OBJ.mjOBJ_EQUALITY, prefix + "dut_screw", False)
    if dut_type == DUT_FMU:
        # the FMU is the whole actuator: the part's own drive (EMA rotor and screw, SHA
        # cylinder and seals) is disconnected; the FMU's output is a force on the rod
        # (dut_force) or the rod's position (the lock constraint's target, set each tick)
        dut_act = _id(m, _OBJ.mjOBJ_ACTUATOR, prefix + "dut_force")
        if rotor_j >= 0:
            rotor_dof = int(m.jnt_dofadr[rotor_j])
        if screw_eq >= 0:
            d.eq_active[screw_eq] = 0
    elif rotor_j >= 0:
        ema = sc.ema
        rotor_dof = int(m.jnt_dofadr[rotor_j])
        # J_m, B and the lead onto the model, the screw constraint's weighting kept consistent
        set_ema_drive(
            m, station_ids(m, prefix), screw_lead_m=ema.screw_lead_m,
            rotor_inertia_kg_m2=ema.rotor_inertia_kg_m2,
            rotor_damping_n_m_s_per_rad=ema.viscous_friction_n_m_s,
        )  # fmt: skip
        dut_act = _id(m, _OBJ.mjOBJ_ACTUATOR, prefix + "dut_motor")
    elif dut_j >= 0:
        dut_act = _id(m, _OBJ.mjOBJ_ACTUATOR, prefix + "dut_force")
        sha_cyl = sc.sha.hydraulics.cylinder
        dut_dof0 = int(m.jnt_dofadr[dut_j])
        m.dof_frictionloss[dut_dof0] = sha_cyl.seal_coulomb_force_n
        m.dof_damping[dut_dof0] = sha_cyl.seal_viscous_n_s_m
    if lock_eq >= 0:
        d.eq_active[lock_eq] = 1 if mech.dut_locked else 0
        if dut_type == DUT_FMU and sc.dut_fmu.fmu_drives == "position":
            d.eq_active[lock_eq] = 1
            m.eq_data[lock_eq, 0] = 0.0  # the FMU's rod position target, from mid-stroke
    mujoco.mj_forward(m, d)
    # lever ratio from the geometry at the initial state
    if dut_j >= 0 and surf_j >= 0:
        hs_site = _id(m, _OBJ.mjOBJ_SITE, prefix + "hinge_axis")
        r_load = _arm(m, d, surf_j, _id(m, _OBJ.mjOBJ_SITE, prefix + "load_trunnion"),
                      _id(m, _OBJ.mjOBJ_SITE, prefix + "arm_load_pin"), hs_site)  # fmt: skip
        r_dut = _arm(m, d, surf_j, _id(m, _OBJ.mjOBJ_SITE, prefix + "dut_trunnion_site"),
                     _id(m, _OBJ.mjOBJ_SITE, prefix + "arm_dut_pin"), hs_site)  # fmt: skip
        ratio = r_dut / r_load
    else:
        ratio = 1.0
    if sc.reference.type == "dut_position" and dut_j < 0:
        raise ScenarioError("reference.type = 'dut_position': this station has no DUT")

    addr = SimpleNamespace(
        rod_qpos=m.jnt_qposadr[rod_j], rod_dof=rod_dof, lc_qpos=m.jnt_qposadr[lc_j], act=act,
        surf_qpos=m.jnt_qposadr[surf_j] if surf_j >= 0 else -1,
        dut_qpos=m.jnt_qposadr[dut_j] if dut_j >= 0 else -1,
        dut_dof=m.jnt_dofadr[dut_j] if dut_j >= 0 else -1, rotor_dof=rotor_dof, dut_act=dut_act,
    )  # fmt: skip
    ids = STATION_IDS.pack(addr)[None, :].copy()
    sp = STATION_CONFIG.pack(SimpleNamespace(
        lc_k=mech.load_cell_stiffness_n_m,
        ref="dut_position" if sc.reference.type == "dut_position" else "profile",
        ref_gain=sc.reference.force_per_dut_position_n_m, ratio=ratio,
        dut=DUT_TYPES.name(dut_type),
    ))[None, :].copy()  # fmt: skip
    hp = pack_circuit(sc.hydraulics, dt, dtc)[None, :].copy()
    hs = initial_state(sc.hydraulics)[None, :].copy()
    diag = np.zeros((1, N_HD))
    work = np.zeros(N_HW)
    circuit_bookkeeping(hp[0], hs[0], float(d.qpos[ids[0, ID_ROD_QPOS]]),
                        float(d.qvel[rod_dof]), diag[0], work)  # fmt: skip
    fit = fit_inverse_flow(sc.hydraulics)
    model_kind = {DUT_EMA: "ema", DUT_SHA: "sha"}.get(dut_type, "none")
    if dut_type == DUT_FMU:  # the feed-forward's DUT model is the rig's: its part's kind
        model_kind = PARTS[sc.part].dut
    model_params = {"ema": sc.ema_model, "sha": sc.sha_model}.get(model_kind)
    if sc.feedforward.enabled and model_kind == "none":
        raise ScenarioError("feedforward.enabled = true needs a moving DUT (mechanics.dut_locked "
                            "= false on a station with a DUT)")  # fmt: skip
    sup = sc.hydraulics.supply
    fp = pack_feedforward(
        sc.feedforward, fit, model_kind, model_params, cyl.piston_area_a_m2, 1.0 / ratio,
        sup.supply_pressure_pa - sup.return_pressure_pa, dtc,
    )[None, :].copy()  # fmt: skip
    sha = sc.sha.hydraulics
    dhp = pack_circuit(sha, dt, dtc)[None, :].copy()
    dhs = initial_state(sha)[None, :].copy()
    ddiag = np.zeros((1, N_HD))
    if dut_type == DUT_SHA:
        circuit_bookkeeping(dhp[0], dhs[0], float(d.qpos[ids[0, ID_DUT_QPOS]]), 0.0, ddiag[0],
                            work)  # fmt: skip
    # consistency residuals (twin.engine.consistency): the balances start at the initial state
    bal = np.zeros((1, N_CB))
    balance_init(hp[0], hs[0], diag[0], bal[0], float(d.qvel[rod_dof]))
    dbal = np.zeros((1, N_CB))
    if dut_type == DUT_SHA:
        balance_init(dhp[0], dhs[0], ddiag[0], dbal[0], 0.0)
    fi = _force_path_ids(m, prefix, lock_eq, screw_eq, dut_j, rotor_j, dut_type)
    # sensor filters start at the true values (no start-up transient)
    sens0 = np.zeros((1, N_SEN))
    sens0[0, SEN_LC] = -mech.load_cell_stiffness_n_m * d.qpos[ids[0, ID_LC_QPOS]]
    sens0[0, SEN_PA] = hs[0, HS_PA]
    sens0[0, SEN_PB] = hs[0, HS_PB]
    sens0[0, SEN_X] = d.qpos[ids[0, ID_DUT_QPOS]] if dut_j >= 0 else 0.0
    _, leak = flow_gains(sc.hydraulics)
    armed = sc.safety.enabled and sc.hydraulics.bypass.energised
    rows = {
        "ids": ids,
        "sp": sp,
        "hp": hp,
        "hs": hs,
        "bufs": np.zeros((1, VALVE_HISTORY_LEN)),
        "diag": diag,
        "cp": pack_force_controller(sc.controller, dtc, cyl.piston_area_a_m2)[None, :].copy(),
        "ucur": np.zeros(1),
        "fp": fp,
        "fs": np.zeros((1, N_FFS)),
        "fbuf": np.zeros((1, FEEDFORWARD_HISTORY_LEN)),
        "ep": pack_ema(sc.ema)[None, :].copy(),
        "es": np.zeros((1, N_EMAS)),
        "dhp": dhp,
        "dhs": dhs,
        "dbufs": np.zeros((1, VALVE_HISTORY_LEN)),
        "ddiag": ddiag,
        "dcp": pack_sha_controller(sc.sha.controller)[None, :].copy(),
        "dcur": np.zeros(1),
        "fref": np.zeros(1),
        "senp": pack_sensors(sc.sensors, dtc)[None, :, :].copy(),
        "sens": sens0,
        "meas": np.zeros((1, N_M)),
        "mix": np.zeros(1),
        "kp": pack_ekf(sc.ekf, sc.hydraulics, dtc, leak)[None, :].copy(),
        "ks": ekf_initial_state(0.0)[None, :].copy(),
        # the supervisor is armed only when the load system starts connected (by-pass energised)
        "svp": pack_safety(
            dataclasses.replace(sc.safety, enabled=armed),
            pack_sensors(sc.sensors, dtc),
            sup.supply_pressure_pa,
            sc.controller.mode == "force",
            dut_j >= 0 and not mech.dut_locked,
        )[None, :].copy(),
        "svs": np.zeros((1, N_VS)),
        "flt": np.zeros((1, N_FL)),
        "bal": bal,
        "dbal": dbal,
        "fi": fi,
        "fv": _force_path_row(m, prefix),
    }
    layout = StationLayout(sc.name, dut_type, lock_eq, ratio, fit.max_error, screw_eq)
    return layout, rows


def _force_path_ids(m, prefix, lock_eq, screw_eq, dut_j, rotor_j, dut_type) -> np.ndarray:
    """The force path's constraints of a station (pins by their sites, lock, ball screw)."""
    pins = []
    for name in ("load_pin", "dut_pin"):
        e = _id(m, _OBJ.mjOBJ_EQUALITY, prefix + name, False)
        if e >= 0 and m.eq_objtype[e] != _OBJ.mjOBJ_SITE:
            raise ScenarioError(f"the station model's {prefix + name!r} is not a pin between sites")
        pins.append((int(m.eq_obj1id[e]), int(m.eq_obj2id[e])) if e >= 0 else (-1, -1))
    (lp1, lp2), (dp1, dp2) = pins
    screw = screw_eq if dut_type != DUT_FMU else -1  # an FMU DUT disconnects the screw
    ids = SimpleNamespace(
        lp_s1=lp1, lp_s2=lp2, dp_s1=dp1, dp_s2=dp2,
        lock_eq=lock_eq, lock_q=int(m.jnt_qposadr[dut_j]) if lock_eq >= 0 else -1,
        screw_eq=screw, screw_y=int(m.jnt_qposadr[dut_j]) if screw >= 0 else -1,
        screw_x=int(m.jnt_qposadr[rotor_j]) if screw >= 0 else -1,
    )  # fmt: skip
    return FORCE_PATH_IDS.pack(ids)[None, :].copy()


def _force_path_row(m: mujoco.MjModel, prefix: str) -> np.ndarray:
    """The force-path accumulators, with the weight [N] of the station's moving bodies (those
    named with its prefix; every body of a station's own model)."""
    fv = np.zeros((1, N_FV))
    g = float(np.linalg.norm(m.opt.gravity))
    names = (mujoco.mj_id2name(m, _OBJ.mjOBJ_BODY, b) or "" for b in range(1, m.nbody))
    mass = sum(float(m.body_mass[b]) for b, n in enumerate(names, start=1) if n.startswith(prefix))
    fv[0, FV_WEIGHT] = mass * g
    return fv


def stack_stations(rows: list[dict[str, np.ndarray]], events: np.ndarray | None = None) -> Packed:
    """Stack the one-row arrays of several stations into the kernel's :class:`Packed`, with
    the event schedule (:func:`twin.safety.events.pack_events`; none by default)."""
    fields = {k: np.ascontiguousarray(np.concatenate([r[k] for r in rows])) for k in rows[0]}
    ev = np.zeros((0, N_EV)) if events is None else np.ascontiguousarray(events, dtype=float)
    return Packed(**fields, work=np.zeros(N_HW), ev=ev, evs=np.zeros(N_EVC, dtype=np.int64),
                  trips=np.zeros((MAX_LOG, N_TL)), cwork=np.zeros(16))  # fmt: skip


def station_events(sc: Scenario) -> np.ndarray:
    """The scenario's ``[[events]]`` packed for its stations (their circuits' oil and spool
    limits, the transducers' range of their supervisors)."""
    circuits = [s.hydraulics for s in sc.stations]
    safety = sc.stations[0].safety
    return pack_events(
        sc.events, sc.station_names, sc.run.physics_dt_s,
        tuple(p.oil.density_kg_m3 for p in circuits),
        (safety.pressure_range_min_pa, safety.pressure_range_max_pa),
        tuple(p.valve.spool_limit for p in circuits),
    )  # fmt: skip
