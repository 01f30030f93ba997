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
filtered derivative) and :math:`T_{pilot}` (grip force sensor times the grip arm). Here
:math:`K_1, K_2, C` are the plant's own (the loader's stick hardware, :class:`StickParams`) and
:math:`K_{1d}, K_{2d}, C_d` the aircraft stick's (:class:`ModelStickParams`): when they differ
([CL]: mismatched passive feel) the motor supplies the difference.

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
from types import SimpleNamespace

import numpy as np

from twin.controllers.layouts import LOADER_PARAMS
from twin.controllers.slots import (
    DI_C,
    DI_CD,
    DI_CH0,
    DI_COMP,
    DI_G,
    DI_IMAX,
    DI_J,
    DI_JD,
    DI_K1,
    DI_K1D,
    DI_K2,
    DI_K2D,
    DI_KA,
    DI_KD_,
    DI_KDD,
    DI_KDG,
    DI_KP,
    DI_KTN,
    DI_LOBS,
    DI_MODE,
    DI_QSC,
    DI_RATEA,
    DI_TC,
    DI_TDMAX,
    DI_TS,
    DI_VSM,
    DI_WS,
    DIC_OBSERVER,
    DIC_TABLE,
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
    """The active stick (the plant, the loader's hardware): its drive and its own passive feel
    K1, K2, C. The inversion of [CL] eq. 5 uses these values (the loader knows its stick);
    the feel it renders is :class:`ModelStickParams`' (the aircraft's). [CL]'s "mismatched
    passive feel" is this stick's K1, K2, C differing from the aircraft stick's."""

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
    k1_n_m_rad: float = param(30.0, "N m/rad", "[CL] eq. 4: the aircraft stick's K1 (= the "
                              "plant's: matched feel)", ge=0.0)  # fmt: skip
    k2_n_m_rad3: float = param(5.0, "N m/rad^3", "[CL] eq. 4: K2 (matched)", ge=0.0)
    damping_n_m_s_rad: float = param(4.0, "N m s/rad", "[CL] eq. 4: C (matched)", ge=0.0)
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


# packed rows ---------------------------------------------------------------------------
# state: model theta_d, rate, accel; rate filter (last theta, rate); observer xi; T_hat; current
TABLE_N = 41
#: the model stick's travel: the plant's hard stops (twin/mjcf/stick, stick_pitch range)
MODEL_STICK_TRAVEL_RAD = 0.35


def pack_loader(stick: StickParams, model: ModelStickParams, di: DIControllerParams,
                fric: FrictionParams, j_plant: float, dt: float) -> np.ndarray:  # fmt: skip
    ctx = SimpleNamespace(stick=stick, model=model, di=di, fric=fric, j_plant=j_plant, dt=dt,
                          stop_rad=MODEL_STICK_TRAVEL_RAD)  # fmt: skip
    return LOADER_PARAMS.pack(ctx)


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
    raw = (theta_m - st[DIS_THPREV]) / dt
    st[DIS_THPREV] = theta_m
    st[DIS_RATE] += row[DI_RATEA] * (raw - st[DIS_RATE])
    w = st[DIS_RATE]
    # model to follow
    td, tdd = st[DIS_TD], st[DIS_TDD]
    g = row[DI_G]
    delta, ddelta = g * td, g * tdd
    t_aero = qbar * row[DI_QSC] * (row[DI_CH0] - row[DI_KDD] * ddelta - row[DI_KD_] * delta
                                  - row[DI_KA] * alpha_t_rel)  # fmt: skip
    acc = (t_pilot_m - row[DI_K1D] * td - row[DI_K2D] * td**3 - row[DI_CD] * tdd
           + g * t_aero) / row[DI_JD]  # fmt: skip
    tdd += dt * acc
    td += dt * tdd
    if abs(td) > row[DI_TDMAX]:  # the model stick's own stops
        td = row[DI_TDMAX] if td > 0 else -row[DI_TDMAX]
        tdd = 0.0
        acc = 0.0
    st[DIS_TD], st[DIS_TDD], st[DIS_TDDD] = td, tdd, acc
    # friction estimate
    th = theta_m
    passive = row[DI_K1] * th + row[DI_K2] * th**3 + row[DI_C] * w
    comp = int(row[DI_COMP])
    t_servo_prev = row[DI_KTN] * st[DIS_I]
    if comp == DIC_OBSERVER:
        lo = row[DI_LOBS]
        t_ext = t_servo_prev + t_pilot_m - passive
        st[DIS_XI] += dt * lo * (t_ext + lo * row[DI_J] * w - st[DIS_XI])
        st[DIS_THAT] = st[DIS_XI] - lo * row[DI_J] * w
    elif comp == DIC_TABLE:
        st[DIS_THAT] = table_lookup(table, w)
    else:
        st[DIS_THAT] = 0.0
    # dynamic inversion, [CL] eq. 5
    e = th - td
    de = w - tdd
    st[DIS_E] = e
    if row[DI_MODE] > 0.5:
        i = i_open
    else:
        v = acc - row[DI_KDG] * de - row[DI_KP] * e
        i = (row[DI_J] * v + passive - t_pilot_m + st[DIS_THAT]) / row[DI_KTN]
    imax = row[DI_IMAX]
    i = min(max(i, -imax), imax)
    st[DIS_I] = i
    return i


@njit
def stribeck_excess(row, w) -> float:
    """Stribeck part of the gearbox friction [N m] (the Coulomb part is MuJoCo's)."""
    r = w / row[DI_WS]
    return (row[DI_TS] - row[DI_TC]) * math.exp(-r * r) * math.tanh(w / row[DI_VSM])
