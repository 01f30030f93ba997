r"""Pilot control loader ([CL], SPEC 3): the model to follow, the dynamic-inversion controller
and the friction compensation (look-up table or frictional-torque observer).

Equation page
-------------
**Plant** (the active stick, MuJoCo + compiled loop), [CL] eq. 4:
:math:`J\ddot\theta = -K_2\theta^3 - K_1\theta - C\dot\theta + T_{pilot} + T_{servo} - T_{fric}`,
:math:`T_{servo} = K_t N i`, :math:`J` the stick's inertia plus the motor and gearbox
reflected (:math:`J_m N^2`). Gearbox friction: Coulomb with stiction (MuJoCo frictionloss),
a Stribeck excess :math:`(T_s - T_c)e^{-(\dot\theta/\omega_s)^2}` and viscous.

**Model to follow**: the real aircraft's stick, coupled to the elevator by gearing
:math:`\delta = G\theta_d`, with its own feel :math:`K_{1d}, K_{2d}, C_d, J_d` and the elevator
hinge moment of [CL] eq. 1 reflected through the gearing:

.. math::
   J_d\ddot\theta_d = T_{pilot} - K_{1d}\theta_d - K_{2d}\theta_d^3 - C_d\dot\theta_d
   + G\,\bar q S_e c_e\,(C_{h0} - K_{h\dot\delta}\dot\delta - K_{h\delta}\delta
   - K_{h\alpha}\alpha_t)

with the tail angle of attack through downwash, eq. 2,
:math:`\alpha_t = \alpha_{wb} - \epsilon + i_t - i_w`, :math:`\epsilon = \epsilon_0 +
(d\epsilon/d\alpha)\alpha_{wb}`, taken relative to the trim (a trim tab zeroes the stick force at
the trim point). Integrated at the control step (semi-implicit Euler); it gives
:math:`\theta_d, \dot\theta_d, \ddot\theta_d`.

**Dynamic inversion** ([CL] eq. 5): :math:`E = \theta - \theta_d`,
:math:`v = \ddot\theta_d - K_d\dot E - K_p E`,
:math:`i = (J v + K_2\theta^3 + K_1\theta + C\dot\theta - T_{pilot} + \hat T_{fric})/(N K_t)`,
saturated at the amplifier's limit, with measured :math:`\theta` (LVDT), :math:`\dot\theta` (its
filtered derivative) and :math:`T_{pilot}` (grip force sensor times the grip arm).

**Friction estimates**: a look-up table :math:`\hat T(\dot\theta)` identified open loop
(:func:`identify_friction_table`), or a frictional-torque observer (a disturbance observer in the
spirit of Nam and Hong): :math:`\xi' = L(T_{ext} + L J\dot\theta - \xi)`, :math:`\hat T = \xi - L
J\dot\theta`, :math:`T_{ext} = T_{servo} + T_{pilot} - K_1\theta - K_2\theta^3 - C\dot\theta`,
i.e. a first-order low-pass of bandwidth :math:`L` on :math:`T_{ext} - J\ddot\theta` without
differentiating twice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.core.jit import njit
from twin.core.params import ParamSet, param

__all__ = [
    "DIControllerParams",
    "FrictionParams",
    "ModelStickParams",
    "StickParams",
    "di_step",
    "pack_loader",
]


@dataclass(frozen=True)
class StickParams(ParamSet):
    """The active stick's drive and passive feel (the plant)."""

    k1_n_m_rad: float = param(30.0, "N m/rad", "[CL] eq. 4: K1 = 30", ge=0.0)
    k2_n_m_rad3: float = param(5.0, "N m/rad^3", "[CL] eq. 4: K2 = 5", ge=0.0)
    damping_n_m_s_rad: float = param(4.0, "N m s/rad", "[CL] eq. 4: C = 4", ge=0.0)
    gear_ratio: float = param(20.0, "1", "assumed: N of the reduction gearbox", gt=0.0)
    motor_inertia_kg_m2: float = param(2.0e-5, "kg m^2", "assumed: torque-motor rotor", ge=0.0)
    torque_constant_n_m_a: float = param(0.1, "N m/A", "assumed: K_t", gt=0.0)
    current_limit_a: float = param(12.0, "A", "assumed: amplifier limit (24 N m at the stick)",
                                   gt=0.0)  # fmt: skip
    grip_arm_m: float = param(0.5, "m", "twin/mjcf/stick: grip site above the pivot", gt=0.0)


@dataclass(frozen=True)
class FrictionParams(ParamSet):
    """Gearbox friction at the stick axis ([CL]: Coulomb, static and Stribeck; plus viscous)."""

    coulomb_n_m: float = param(0.6, "N m", "assumed: reduction gearbox", ge=0.0)
    static_n_m: float = param(0.9, "N m", "assumed: breakaway", ge=0.0)
    stribeck_velocity_rad_s: float = param(0.05, "rad/s", "assumed", gt=0.0)
    viscous_n_m_s_rad: float = param(0.05, "N m s/rad", "assumed", ge=0.0)
    smoothing_velocity_rad_s: float = param(0.01, "rad/s", "assumed: tanh width of the Stribeck "
                                            "excess", gt=0.0)  # fmt: skip

    def _check(self) -> None:
        if self.static_n_m < self.coulomb_n_m:
            self._fail("static_n_m", "must be >= coulomb_n_m")


@dataclass(frozen=True)
class ModelStickParams(ParamSet):
    """The aircraft stick to follow ([CL] eqs. 1, 2; light aircraft: JSBSim c172p)."""

    inertia_kg_m2: float = param(0.058, "kg m^2", "assumed: = the plant's J", gt=0.0)
    k1_n_m_rad: float = param(30.0, "N m/rad", "[CL]: the plant's feel", ge=0.0)
    k2_n_m_rad3: float = param(5.0, "N m/rad^3", "[CL]", ge=0.0)
    damping_n_m_s_rad: float = param(4.0, "N m s/rad", "[CL]", ge=0.0)
    gearing: float = param(0.8, "rad/rad", "assumed: G, elevator per stick angle", gt=0.0)
    elevator_area_m2: float = param(1.35, "m^2", "assumed: c172p-class elevator", gt=0.0)
    elevator_chord_m: float = param(0.4, "m", "assumed", gt=0.0)
    ch0: float = param(0.0, "1", "assumed: trim tab zeroes the trim hinge moment")
    kh_delta_dot_s: float = param(0.02, "s", "assumed: elevator damping Kh_delta_dot", ge=0.0)
    kh_delta_1_rad: float = param(0.1, "1/rad", "assumed: Kh_delta (restoring)")
    kh_alpha_1_rad: float = param(0.08, "1/rad", "assumed: Kh_alpha")
    downwash_gradient: float = param(0.45, "1", "assumed: d eps / d alpha", ge=0.0, lt=1.0)
    elevator_max_rad: float = param(0.49, "rad", "c172p: elevator travel (JSBSim)", gt=0.0)


@dataclass(frozen=True)
class DIControllerParams(ParamSet):
    """Dynamic-inversion controller and its friction compensation."""

    kp_1_s2: float = param(400.0, "1/s^2", "[CL] 5: Kp = 400", gt=0.0)
    kd_1_s: float = param(12.0, "1/s", "[CL] 5: Kd = 12 (printed 'Kd 1 2')", ge=0.0)
    friction_compensation: str = param(
        "observer", "", "look-up table, frictional-torque observer, or none", kind=str,
        choices=("table", "observer", "none"),
    )  # fmt: skip
    observer_bandwidth_rad_s: float = param(150.0, "rad/s", "assumed: observer L", gt=0.0)
    rate_filter_hz: float = param(150.0, "Hz", "assumed: LVDT derivative filter", gt=0.0)
    mode: str = param("closed_loop", "", "'open_loop': current from the scenario profile",
                      kind=str, choices=("closed_loop", "open_loop"))  # fmt: skip
    plant_feel_factor: float = param(
        1.0, "1", "scenario: the real plant's K1, K2 and C are this times those the controller "
        "assumes in eq. 5 (1 = matched; [CL]: mismatched passive feel)", gt=0.0,
    )  # fmt: skip


# packed rows ---------------------------------------------------------------------------
(L_J, L_K1, L_K2, L_C, L_KTN, L_IMAX, L_ARM, L_JD, L_K1D, L_K2D, L_CD, L_G, L_QSC, L_CH0, L_KDD,
 L_KD_, L_KA, L_DW, L_KP, L_KDG, L_COMP, L_LOBS, L_RATEA, L_MODE, L_TS, L_TC, L_WS,
 L_VSM, L_PK1, L_PK2, L_TDMAX) = range(31)  # fmt: skip
N_L = 31
# state: model theta_d, rate, accel; rate filter (last theta, rate); observer xi; T_hat; current
(LS_TD, LS_TDD, LS_TDDD, LS_THPREV, LS_RATE, LS_XI, LS_THAT, LS_I, LS_E) = range(9)
N_LS = 9
COMP_NONE, COMP_TABLE, COMP_OBS = 0, 1, 2
TABLE_N = 41


def pack_loader(stick: StickParams, model: ModelStickParams, di: DIControllerParams,
                fric: FrictionParams, j_plant: float, dt: float) -> np.ndarray:  # fmt: skip
    row = np.zeros(N_L)
    row[L_J], row[L_K1], row[L_K2] = j_plant, stick.k1_n_m_rad, stick.k2_n_m_rad3
    row[L_C] = stick.damping_n_m_s_rad
    row[L_KTN] = stick.torque_constant_n_m_a * stick.gear_ratio
    row[L_IMAX], row[L_ARM] = stick.current_limit_a, stick.grip_arm_m
    row[L_JD], row[L_K1D], row[L_K2D] = model.inertia_kg_m2, model.k1_n_m_rad, model.k2_n_m_rad3
    row[L_CD], row[L_G] = model.damping_n_m_s_rad, model.gearing
    row[L_QSC] = model.elevator_area_m2 * model.elevator_chord_m  # times qbar at run time
    row[L_CH0], row[L_KDD], row[L_KD_] = model.ch0, model.kh_delta_dot_s, model.kh_delta_1_rad
    row[L_KA], row[L_DW] = model.kh_alpha_1_rad, model.downwash_gradient
    row[L_KP], row[L_KDG] = di.kp_1_s2, di.kd_1_s
    row[L_COMP] = {"none": COMP_NONE, "table": COMP_TABLE, "observer": COMP_OBS}[
        di.friction_compensation
    ]
    row[L_LOBS] = di.observer_bandwidth_rad_s
    row[L_RATEA] = 1.0 - math.exp(-2 * math.pi * di.rate_filter_hz * dt)
    row[L_MODE] = 0.0 if di.mode == "closed_loop" else 1.0
    row[L_TS], row[L_TC] = fric.static_n_m, fric.coulomb_n_m
    row[L_WS], row[L_VSM] = fric.stribeck_velocity_rad_s, fric.smoothing_velocity_rad_s
    row[L_PK1] = stick.k1_n_m_rad * di.plant_feel_factor
    row[L_PK2] = stick.k2_n_m_rad3 * di.plant_feel_factor
    row[L_TDMAX] = 0.35  # the model stick's travel: the plant's hard stops (twin/mjcf/stick)
    return row


@njit
def table_lookup(table, w) -> float:
    """Friction torque [N m] from the table (speeds table[0], torques table[1]), linear."""
    ws = table[0]
    n = ws.shape[0]
    if w <= ws[0]:
        return table[1, 0]
    if w >= ws[n - 1]:
        return table[1, n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ws[mid] <= w:
            lo = mid
        else:
            hi = mid
    f = (w - ws[lo]) / (ws[hi] - ws[lo])
    return table[1, lo] + f * (table[1, hi] - table[1, lo])


@njit
def di_step(row, st, table, theta_m, t_pilot_m, qbar, alpha_t_rel, i_open, dt) -> float:
    """One control tick of the control loader: model, rate filter, friction estimate, DI;
    returns the motor current [A] (saturated)."""
    # measured rate: filtered backward difference of the LVDT signal
    raw = (theta_m - st[LS_THPREV]) / dt
    st[LS_THPREV] = theta_m
    st[LS_RATE] += row[L_RATEA] * (raw - st[LS_RATE])
    w = st[LS_RATE]
    # model to follow
    td, tdd = st[LS_TD], st[LS_TDD]
    g = row[L_G]
    delta, ddelta = g * td, g * tdd
    t_aero = qbar * row[L_QSC] * (row[L_CH0] - row[L_KDD] * ddelta - row[L_KD_] * delta
                                  - row[L_KA] * alpha_t_rel)  # fmt: skip
    acc = (t_pilot_m - row[L_K1D] * td - row[L_K2D] * td**3 - row[L_CD] * tdd
           + g * t_aero) / row[L_JD]  # fmt: skip
    tdd += dt * acc
    td += dt * tdd
    if abs(td) > row[L_TDMAX]:  # the model stick's own stops
        td = row[L_TDMAX] if td > 0 else -row[L_TDMAX]
        tdd = 0.0
        acc = 0.0
    st[LS_TD], st[LS_TDD], st[LS_TDDD] = td, tdd, acc
    # friction estimate
    th = theta_m
    passive = row[L_K1] * th + row[L_K2] * th**3 + row[L_C] * w
    comp = int(row[L_COMP])
    t_servo_prev = row[L_KTN] * st[LS_I]
    if comp == COMP_OBS:
        lo = row[L_LOBS]
        t_ext = t_servo_prev + t_pilot_m - passive
        st[LS_XI] += dt * lo * (t_ext + lo * row[L_J] * w - st[LS_XI])
        st[LS_THAT] = st[LS_XI] - lo * row[L_J] * w
    elif comp == COMP_TABLE:
        st[LS_THAT] = table_lookup(table, w)
    else:
        st[LS_THAT] = 0.0
    # dynamic inversion, [CL] eq. 5
    e = th - td
    de = w - tdd
    st[LS_E] = e
    if row[L_MODE] > 0.5:
        i = i_open
    else:
        v = acc - row[L_KDG] * de - row[L_KP] * e
        i = (row[L_J] * v + passive - t_pilot_m + st[LS_THAT]) / row[L_KTN]
    imax = row[L_IMAX]
    i = min(max(i, -imax), imax)
    st[LS_I] = i
    return i


@njit
def stribeck_excess(row, w) -> float:
    """Stribeck part of the gearbox friction [N m] (the Coulomb part is MuJoCo's)."""
    r = w / row[L_WS]
    return (row[L_TS] - row[L_TC]) * math.exp(-r * r) * math.tanh(w / row[L_VSM])
