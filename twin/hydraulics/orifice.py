r"""Orifice flow with a laminar region near zero pressure drop.

Equation page
-------------
Turbulent orifice flow :math:`q = C_d A \sqrt{2\,\Delta p/\rho}` has an infinite slope at
:math:`\Delta p = 0`, which makes implicit integration and linearisation (Jacobians for the
EKF, :math:`K_c`) ill-posed. The twin uses the smooth, odd regularisation

.. math:: q = K\,a\,\frac{\Delta p}{(\Delta p^2 + \Delta p_l^2)^{1/4}}

with flow coefficient :math:`K` [m^3/(s Pa^0.5)], relative opening :math:`a` [1] and laminar
transition pressure :math:`\Delta p_l` [Pa]. It is laminar (linear) for
:math:`|\Delta p| \ll \Delta p_l`, with slope :math:`K a/\sqrt{\Delta p_l}`, and turbulent
(square-root) for :math:`|\Delta p| \gg \Delta p_l`; the relative deviation from the square-root
law is :math:`1 - (1 + (\Delta p_l/\Delta p)^2)^{-1/4}`, e.g. 2e-4 at 35 bar with 1 bar transition.

States: none. Leaves out: cavitation choking of the jet, temperature dependence of viscosity
(the transition pressure is a constant).
"""

from __future__ import annotations

import numpy as np

from twin.core.jit import njit

__all__ = ["orifice_flow", "orifice_shape"]


@njit(inline="always")
def orifice_shape(dp: float, dp_laminar: float) -> tuple[float, float]:
    """Shape function g(dp) = dp / (dp^2 + dp_l^2)^(1/4) [Pa^0.5] and its derivative dg/ddp.

    Parameters
    ----------
    dp : float
        Pressure drop across the orifice [Pa] (signed).
    dp_laminar : float
        Laminar transition pressure [Pa].

    Returns
    -------
    g : float
        Shape value [Pa^0.5].
    dg : float
        Derivative [Pa^-0.5]; finite at dp = 0 (1/sqrt(dp_l)).
    """
    s = dp * dp + dp_laminar * dp_laminar
    r = s**-0.25
    g = dp * r
    dg = r * (0.5 * dp * dp + dp_laminar * dp_laminar) / s
    return g, dg


@njit
def orifice_flow(coefficient: float, opening: float, dp: float, dp_laminar: float) -> float:
    """Signed volume flow [m^3/s] through an orifice of relative opening ``opening``.

    ``coefficient`` is the flow coefficient K [m^3/(s Pa^0.5)] of unit opening.
    """
    g, _ = orifice_shape(dp, dp_laminar)
    return coefficient * opening * g


def orifice_flow_array(coefficient: float, opening, dp, dp_laminar: float) -> np.ndarray:
    """Vectorised :func:`orifice_flow` for analysis and plotting (numpy arrays)."""
    dp = np.asarray(dp, dtype=float)
    return coefficient * np.asarray(opening, dtype=float) * dp / (dp**2 + dp_laminar**2) ** 0.25
