r"""Two-chamber cylinder: chamber volumes, pressure force and seal friction.

Equation page
-------------
Rod displacement :math:`x` [m] from mid-stroke (positive = extension), stroke :math:`s`,
chamber A on the cap side:

.. math::
   V_A = V_{dA} + V_{eA} + A_A (x + s/2), \qquad V_B = V_{dB} + V_{eB} + A_B (s/2 - x)

with dead volumes :math:`V_d` (at the end stop, hoses and valve block included) and extra
volumes :math:`V_e` ([AL] 3.3: emptied accumulators). Continuity per chamber
(see :mod:`twin.hydraulics.circuit` for the integration):

.. math::
   \dot p_A = \frac{\beta}{V_A}(q_A - A_A \dot x - q_i - q_{rA} - q_{bA}), \quad
   \dot p_B = \frac{\beta}{V_B}(q_B + A_B \dot x + q_i - q_{rB} - q_{bB})

Internal leakage :math:`q_i = C_i (p_A - p_B)` (laminar), relief to return
:math:`q_r = g_r \max(p - p_r, 0)`, by-pass flow :math:`q_b` (:mod:`.bypass`). Pressures are floored
at the cavitation pressure; the volume that the floor adds is kept as the chamber's void, closed
again by compression before the pressure rises (see :mod:`.circuit`), so the oil mass balance
stays exact.

Rod force :math:`F = p_A A_A - p_B A_B - p_0 (A_A - A_B) - F_f`. Seal friction
:math:`F_f`: Coulomb :math:`F_c` and viscous :math:`b\dot x` are given to MuJoCo as the rod joint's
``frictionloss`` and ``damping`` (solved implicitly by its constraint solver, so sticking is
exact); the Stribeck excess :math:`(F_s - F_c) e^{-(\dot x/v_s)^2}\tanh(\dot x/v_\epsilon)` is
applied explicitly here.

States: none here (pressures live in the circuit). Leaves out: chamber temperature, seal
pressure dependence of friction, end-cushioning.
"""

from __future__ import annotations

import math

from twin.core.jit import njit

__all__ = ["chamber_volumes", "stribeck_excess_force"]


@njit
def chamber_volumes(x, area_a, area_b, stroke, v0a, v0b) -> tuple[float, float]:
    """Chamber volumes [m^3] at rod displacement ``x`` [m]; ``v0*`` are dead + extra volumes."""
    return v0a + area_a * (x + 0.5 * stroke), v0b + area_b * (0.5 * stroke - x)


@njit
def stribeck_excess_force(v, f_coulomb, f_static, v_stribeck, v_smooth) -> float:
    """Stribeck part of the seal friction [N] (opposes motion; the Coulomb part is MuJoCo's)."""
    r = v / v_stribeck
    return (f_static - f_coulomb) * math.exp(-r * r) * math.tanh(v / v_smooth)
