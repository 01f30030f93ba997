r"""Feedback filters of the force controller: mix (complementary) filter and extended Kalman
filter ([AL] 6.2, eqs. 17 to 27; SPEC 2.5).

Equation page
-------------
**Mix filter.** High-frequency content from the load pressure times area, low-frequency content
from the load cell, one corner :math:`\omega_c`:

.. math:: F_{mix} = \frac{s}{s + \omega_c} A_p P_L + \frac{\omega_c}{s + \omega_c} F_{lc}
          = A_p P_L + \mathrm{LP}_{\omega_c}(F_{lc} - A_p P_L)

(one state, exact first-order discretisation).

**EKF.** States :math:`x_1 = x_v` (spool, units of rated opening), :math:`x_2 = P_L`; inputs
:math:`u_1 = U` (valve command), :math:`u_2 = v` (piston speed); sample time :math:`T_s`:

.. math::
   x_1^+ = x_1 (1 - T_s/\tau_v) + (T_s/\tau_v) u_1, \qquad
   x_2^+ = x_2 + T_s \frac{4\beta}{V}\big(C_q A(x_1)\sqrt{\Delta/\rho} - K_l x_2 - A_p u_2\big)

with :math:`A(x_1) = A_2 x_1 + A_1 x_1|x_1|` and :math:`\Delta = P_s - P_T - \mathrm{sgn}(x_1) x_2`.
Jacobian:
:math:`F_{11} = 1 - T_s/\tau_v`, :math:`F_{12} = 0`,
:math:`F_{21} = T_s \frac{4\beta}{V} C_q (A_2 + 2 A_1 |x_1|)\sqrt{\Delta/\rho}`,
:math:`F_{22} = 1 - T_s \frac{4\beta}{V}\big(C_q |A(x_1)| / (2\sqrt{\rho\Delta}) + K_l\big)`.
Measurement :math:`z = P_L` (the feedback signal divided by :math:`A_p`), :math:`H = [0, 1]`;
update as filterpy's ``ExtendedKalmanFilter`` (Joseph form).

**Corrections to [AL]'s printed equations** (the print has slips): the piston-speed term enters
continuity with a minus sign (flow into the chambers minus the displacement flow; printed
``+ A_p u_2``); the square root takes the valve pressure drop for the flow direction
(:math:`P_s - P_T - \mathrm{sgn}(x_1) P_L`, printed :math:`P_s - x_2` for both directions); the
opening curve is made odd, :math:`A_1 x_1|x_1|` instead of :math:`A_1 x_1^2`, so that a negative
spool opens the other way; and :math:`\partial \sqrt{\Delta}/\partial x_2` carries the factor
:math:`-\mathrm{sgn}(x_1)/(2\sqrt\Delta)` (printed without the sign). A laminar leakage
:math:`K_l` (the valve's null pressure gain) is added so that the model holds pressure at null.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from twin.controllers.layouts import EKF_PARAMS
from twin.controllers.slots import (
    EKF_A1,
    EKF_A2,
    EKF_AP,
    EKF_C4BV,
    EKF_CQ,
    EKF_DROP,
    EKF_KL,
    EKF_Q1,
    EKF_Q2,
    EKF_R,
    EKF_RHO,
    EKF_TAU,
    EKF_TS,
    EKFS_NIS,
    EKFS_P11,
    EKFS_P12,
    EKFS_P21,
    EKFS_P22,
    EKFS_X1,
    EKFS_X2,
    EKFS_Y,
    N_EKFS,
)
from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.steady import valve_port_flows

__all__ = [
    "EKFParams",
    "ekf_model",
    "ekf_step",
    "fit_opening_curve",
    "mix_step",
    "pack_ekf",
]

# packed EKF row
# EKF state row: x1, x2, P11, P12, P21, P22, innovation, NIS


@dataclass(frozen=True)
class EKFParams(ParamSet):
    """Extended Kalman filter on spool position and load pressure."""

    valve_time_constant_s: float = param(
        1.4e-3,
        "s",
        "assumed: first-order equivalent of [AL] eq. 2 (2/w + tau + tau_d), [AL] eq. 17",
        gt=0.0,
    )
    discharge_coefficient: float = param(0.7, "1", "[AL] 6.1", gt=0.0, le=1.0)
    process_noise_spool: float = param(
        0.002, "1", "assumed: spool model error per step (std)", gt=0.0
    )
    process_noise_pressure_pa: float = param(
        2.0e3,
        "Pa",
        "tuned on ema-option-a-mix-ekf: model error per step (std) for a consistent filter "
        "(NIS mean 0.9, 96 % inside the 95 % chi-square bound)",
        gt=0.0,
    )
    measurement_noise_pa: float = param(
        1.446e4,
        "Pa",
        "tuned: the mean NIS 1 on ema-option-a-mix-ekf, seed 1 (twin.analysis.filter_study."
        "tune_ekf_noise); consistent on seed 2 and on option B (tests/regression/"
        "test_filter_studies.py): the mix output's noise over the piston area",
        gt=0.0,
    )


@functools.lru_cache(maxsize=64)  # a pure function of frozen parameters
def fit_opening_curve(p: CircuitParams, cq: float, pressure_drop_pa: float = 70.0e5):
    """A1, A2 [m^2] of A(x) = A2 x + A1 x|x| fitted to the valve's bench flow curve
    (q = Cq A(x) sqrt(dp/rho), ports joined, ``pressure_drop_pa`` across the valve)."""
    from twin.hydraulics.params import SupplyParams

    pt = 1.0e5
    bench = CircuitParams(oil=p.oil, valve=p.valve, cylinder=p.cylinder, bypass=p.bypass,
                          supply=SupplyParams(supply_pressure_pa=pt + pressure_drop_pa,
                                              return_pressure_pa=pt))  # fmt: skip
    x = np.linspace(-1.0, 1.0, 201)
    mid = pt + 0.5 * pressure_drop_pa
    q = np.array([valve_port_flows(bench, xi, mid, mid)[0] for xi in x])
    area = q / (cq * math.sqrt(pressure_drop_pa / p.oil.density_kg_m3))
    basis = np.column_stack([x * np.abs(x), x])
    (a1, a2), *_ = np.linalg.lstsq(basis, area, rcond=None)
    return float(a1), float(a2)


def pack_ekf(e: EKFParams, p: CircuitParams, control_dt_s: float, leakage_m3_s_pa: float):
    """Flat EKF row from its parameters and the circuit it models."""
    a1, a2 = fit_opening_curve(p, e.discharge_coefficient)
    c = p.cylinder
    vol = (c.dead_volume_a_m3 + c.dead_volume_b_m3 + c.extra_volume_a_m3 + c.extra_volume_b_m3
           + 0.5 * c.stroke_m * (c.piston_area_a_m2 + c.piston_area_b_m2))  # fmt: skip
    ctx = SimpleNamespace(
        e=e, dt=control_dt_s, a1=a1, a2=a2, rho=p.oil.density_kg_m3, beta=p.oil.bulk_modulus_pa,
        vol=vol, drop=p.supply.supply_pressure_pa - p.supply.return_pressure_pa,
        ap=0.5 * (c.piston_area_a_m2 + c.piston_area_b_m2), kl=leakage_m3_s_pa,
    )  # fmt: skip
    return EKF_PARAMS.pack(ctx)


def ekf_initial_state(load_pressure_pa: float = 0.0) -> np.ndarray:
    s = np.zeros(N_EKFS)
    s[EKFS_X2] = load_pressure_pa
    s[EKFS_P11] = 1e-4
    s[EKFS_P22] = 1e10
    return s


@njit
def ekf_model(k, x1, x2, u1, u2):
    """The EKF's process model and its analytic Jacobian (equation page): returns the predicted
    (x1, x2) and the Jacobian's entries F11, F21, F22 (F12 = 0) at the prior (x1, x2)."""
    ts, tau = k[EKF_TS], k[EKF_TAU]
    sgn = 1.0 if x1 >= 0.0 else -1.0
    drop = k[EKF_DROP] - sgn * x2
    if drop < 1.0e3:
        drop = 1.0e3
    area = k[EKF_A2] * x1 + k[EKF_A1] * x1 * abs(x1)
    root = math.sqrt(drop / k[EKF_RHO])
    c = ts * k[EKF_C4BV]
    f11 = 1.0 - ts / tau
    f21 = c * k[EKF_CQ] * (k[EKF_A2] + 2.0 * k[EKF_A1] * abs(x1)) * root
    f22 = 1.0 - c * (k[EKF_CQ] * abs(area) / (2.0 * math.sqrt(k[EKF_RHO] * drop)) + k[EKF_KL])
    nx1 = x1 * f11 + ts / tau * u1
    nx2 = x2 + c * (k[EKF_CQ] * area * root - k[EKF_KL] * x2 - k[EKF_AP] * u2)
    return nx1, nx2, f11, f21, f22


@njit
def ekf_step(k, s, u1, u2, z) -> float:
    """One predict (inputs u1 [1], u2 [m/s]) and update (z = measured P_L [Pa]) of the EKF;
    returns the filtered load pressure [Pa]. ``s`` (N_EKFS,) is updated in place."""
    x1, x2 = s[EKFS_X1], s[EKFS_X2]
    p11, p12, p21, p22 = s[EKFS_P11], s[EKFS_P12], s[EKFS_P21], s[EKFS_P22]
    # predict, with the Jacobian at the prior state
    nx1, nx2, f11, f21, f22 = ekf_model(k, x1, x2, u1, u2)
    # P = F P F' + Q with F = [[f11, 0], [f21, f22]]
    a11 = f11 * p11
    a12 = f11 * p12
    a21 = f21 * p11 + f22 * p21
    a22 = f21 * p12 + f22 * p22
    q11 = a11 * f11 + k[EKF_Q1]
    q12 = a11 * f21 + a12 * f22
    q21 = a21 * f11
    q22 = a21 * f21 + a22 * f22 + k[EKF_Q2]
    # update, H = [0, 1], Joseph form as filterpy
    r = k[EKF_R]
    sv = q22 + r
    k1 = q12 / sv
    k2 = q22 / sv
    y = z - nx2
    nx1 += k1 * y
    nx2 += k2 * y
    # (I - K H) = [[1, -k1], [0, 1 - k2]]
    b11 = q11 - k1 * q21
    b12 = q12 - k1 * q22
    b21 = (1.0 - k2) * q21
    b22 = (1.0 - k2) * q22
    s[EKFS_P11] = b11 - b12 * k1 + k1 * r * k1
    s[EKFS_P12] = b12 * (1.0 - k2) + k1 * r * k2
    s[EKFS_P21] = b21 - b22 * k1 + k2 * r * k1
    s[EKFS_P22] = b22 * (1.0 - k2) + k2 * r * k2
    s[EKFS_X1] = nx1
    s[EKFS_X2] = nx2
    s[EKFS_Y] = y
    s[EKFS_NIS] = y * y / sv
    return nx2


@njit
def mix_step(state, i, alpha, f_lc, f_p) -> float:
    """Complementary mix: f_p + LP(f_lc - f_p); ``state[i]`` holds the low-pass output."""
    state[i] += alpha * (f_lc - f_p - state[i])
    return f_p + state[i]
