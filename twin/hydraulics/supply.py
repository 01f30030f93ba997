r"""Pressure supply: ideal source, or pump on a servomotor with accumulator and relief.

Equation page
-------------
``constant``: :math:`p_s = P_s` (an ideal source; the default of [AL]-type studies).

``pump_accumulator`` ([AL] 3.3: fixed-displacement pump driven by a servomotor, accumulator):
supply node with capacitance :math:`C_s = V_{line}/\beta + C_{acc}(p_s)`, gas-charged accumulator
:math:`C_{acc} = V_g/(n p_s)`, :math:`V_g = V_0 (p_0/p_s)^{1/n}` above the pre-charge :math:`p_0`
(0 below it), and

.. math:: C_s \dot p_s = D N - q_{valve} - g_r \max(p_s - p_r, 0)

Pump speed :math:`N` [rev/s] from a PI pressure regulator on the servomotor,
:math:`N = \mathrm{clip}(K_p (P_{set} - p_s) + I, 0, N_{max})`, :math:`\dot I = K_i (P_{set}-p_s)`
with conditional integration (anti-windup). ``fixed_pump``: the pump runs at
:math:`N_{max}` and the relief valve sets the pressure (Hopsan's position-servo supply). The
supply pressure is integrated implicitly with the chambers (:mod:`twin.hydraulics.circuit`).

States: :math:`p_s`, :math:`I`. Leaves out: pump flow ripple (a later issue), motor dynamics,
pump leakage.
"""

from __future__ import annotations

from twin.core.jit import njit

__all__ = ["accumulator_capacitance", "pump_speed"]


@njit
def accumulator_capacitance(ps, gas_volume0, precharge, n_poly) -> float:
    """Gas accumulator capacitance dV/dp [m^3/Pa] at supply pressure ``ps`` [Pa]."""
    if ps <= precharge:
        return 0.0
    vg = gas_volume0 * (precharge / ps) ** (1.0 / n_poly)
    return vg / (n_poly * ps)


@njit
def pump_speed(error_pa, integral, kp, nmax) -> tuple[float, bool]:
    """Regulated pump speed [rev/s] and whether the regulator is saturated."""
    n = kp * error_pa + integral
    if n < 0.0:
        return 0.0, True
    if n > nmax:
        return nmax, True
    return n, False
