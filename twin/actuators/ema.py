r"""Electromechanical actuator under test: DC-equivalent motor, ball screw, cascade controller.

Equation page
-------------
Plant ([AL] eqs. 12 to 16), in MuJoCo: rotor on hinge ``dut_rotor_hinge`` with inertia
:math:`J_m` (joint armature) and viscous friction :math:`B` (joint damping), coupled to the nut
(``dut_slide``) by the ball-screw equality :math:`x = L\theta_m/(2\pi)`, so the load reaches the
rotor as :math:`T_L = L F_L/(2\pi)` through the constraint:

.. math:: T_m = K_t i, \qquad J_m \dot\omega_m = T_m - B\omega_m - T_L

Controller (the EMA's own control unit, at the rig rate; the current loop is neglected as in
[AL] 6.1.2): actuator position loop around a motor speed loop,

.. math::
   \omega_{cmd} = \mathrm{sat}_{\pm\omega_{max}}\Big(\frac{2\pi}{L} K_x (x_{cmd} - x)\Big), \quad
   i = \mathrm{sat}_{\pm i_{max}}\big(K_\omega(\omega_{cmd} - \omega_m) + I\big), \quad
   \dot I = K_{\omega i} (\omega_{cmd} - \omega_m)

with conditional integration (no integration while the current saturates).

Parameter choice (all assumed; [AL] gives only the requirements): lead 5 mm; top speed 0.2 m/s
gives :math:`\omega_{max}` = 251 rad/s; stall 40 kN gives :math:`T = F L/2\pi` = 31.8 N m, so
:math:`K_t` = 1 N m/A with :math:`i_{max}` = 32 A; rotor + screw :math:`J_m` = 2e-3 kg m^2; speed
loop crossover about 80 Hz; position loop 150 1/s (63 % of a small step in 9 ms, final value
within 30 ms).

States: speed-loop integral. Leaves out: current loop and electrical time constant, screw
efficiency and backlash, motor cogging.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.actuators.layouts import EMA_PARAMS
from twin.actuators.slots import (
    EMA_IMAX,
    EMA_KT,
    EMA_KW,
    EMA_KWI,
    EMA_KX,
    EMA_LEAD,
    EMA_WMAX,
    EMAS_I,
    EMAS_INT,
    EMAS_WCMD,
)
from twin.core.jit import njit
from twin.core.params import ParamSet, param

__all__ = ["EMAParams", "cascade_current", "ema_control", "pack_ema"]

# packed layout
# state layout


@dataclass(frozen=True)
class EMAParams(ParamSet):
    """EMA under test: motor, ball screw and its cascade controller."""

    torque_constant_n_m_a: float = param(1.0, "N m/A", "assumed: stall 40 kN at 32 A", gt=0.0)
    rotor_inertia_kg_m2: float = param(2.0e-3, "kg m^2", "assumed: rotor + screw", gt=0.0)
    viscous_friction_n_m_s: float = param(
        2.0e-3, "N m s/rad", "assumed: 0.5 N m at top speed", ge=0.0
    )
    screw_lead_m: float = param(0.005, "m", "assumed: ball-screw lead per revolution", gt=0.0)
    current_limit_a: float = param(
        32.5, "A", "assumed: stall force K_t i 2 pi / L = 40.8 kN ([AL] 3.2: > 40 kN)", gt=0.0
    )
    speed_limit_rad_s: float = param(
        251.3, "rad/s", "assumed: 0.2 m/s top speed ([AL] 3.2) with a 5 mm lead", gt=0.0
    )
    position_gain_1_s: float = param(
        150.0, "1/s", "assumed: position-loop bandwidth, small steps settle within 30 ms", gt=0.0
    )
    speed_gain_a_s_rad: float = param(
        1.0, "A s/rad", "assumed: speed-loop P gain, crossover K_t K/J = 80 Hz", gt=0.0
    )
    speed_integral_a_rad: float = param(
        60.0, "A/rad", "assumed: speed-loop integral gain (zero at 10 Hz)", ge=0.0
    )


def pack_ema(p: EMAParams) -> np.ndarray:
    """Row (N_EMA,) of the EMA's parameters (:data:`twin.actuators.layouts.EMA_PARAMS`)."""
    return EMA_PARAMS.pack(p)


@njit
def cascade_current(lead, kx, wmax, kw, kwi, imax, x_cmd, x, w, integ, dt):
    """The EMA's cascade: position P -> speed command (limited) -> speed PI -> current
    (limited, conditional integration). Returns (current [A], new integral, speed command)."""
    wcmd = 2.0 * math.pi / lead * kx * (x_cmd - x)
    wcmd = min(max(wcmd, -wmax), wmax)
    err = wcmd - w
    i = kw * err + integ
    if i > imax:
        i = imax
    elif i < -imax:
        i = -imax
    else:
        integ += kwi * err * dt
    return i, integ, wcmd


@njit
def ema_control(e, s, x_cmd, x, w, dt) -> float:
    """Cascade controller tick: motor torque [N m] from position command and measurements.

    ``x`` [m] actuator position, ``w`` [rad/s] motor speed; ``s`` state (current, integral,
    speed command) updated in place; ``dt`` the control step [s].
    """
    i, s[EMAS_INT], s[EMAS_WCMD] = cascade_current(
        e[EMA_LEAD],
        e[EMA_KX],
        e[EMA_WMAX],
        e[EMA_KW],
        e[EMA_KWI],
        e[EMA_IMAX],
        x_cmd,
        x,
        w,
        s[EMAS_INT],
        dt,
    )
    s[EMAS_I] = i
    return e[EMA_KT] * i
