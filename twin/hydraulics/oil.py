r"""Hydraulic oil: effective bulk modulus and density.

Equation page
-------------
Constant modulus: :math:`\beta = \beta_{oil}` (``entrained_air_fraction = 0``).

With entrained free air, volume ratio :math:`x_0` of air to oil at atmospheric pressure
:math:`p_0`, polytropic index :math:`n` (air volume :math:`V_a = x_0 V_{oil} (p_0/p)^{1/n}`):

.. math:: \beta_{eff}(p) = \frac{1 + r}{1/\beta_{oil} + r/(n p)}, \qquad r = x_0 (p_0/p)^{1/n}

Density for mass bookkeeping (constant modulus): :math:`\rho(p) = \rho_0 e^{(p - p_0)/\beta}`,
so that :math:`d\rho/\rho = dp/\beta`, the law the chamber pressure equation uses.

States: none. Leaves out: temperature, air dissolution dynamics (free air is in equilibrium).
"""

from __future__ import annotations

import math

from twin.core.jit import njit

__all__ = ["effective_bulk_modulus", "oil_density"]


@njit
def effective_bulk_modulus(
    p: float, beta_oil: float, air_fraction: float, n_poly: float, p_atm: float
) -> float:
    """Effective bulk modulus [Pa] at absolute pressure ``p`` [Pa]."""
    if air_fraction <= 0.0:
        return beta_oil
    pp = max(p, 1.0)
    r = air_fraction * (p_atm / pp) ** (1.0 / n_poly)
    return (1.0 + r) / (1.0 / beta_oil + r / (n_poly * pp))


def oil_density(p, rho0: float, beta: float, p_ref: float):
    """Density [kg/m^3] at pressure ``p`` [Pa] for a constant bulk modulus ``beta`` [Pa]."""
    try:
        return rho0 * math.exp((p - p_ref) / beta)
    except TypeError:
        import numpy as np

        return rho0 * np.exp((np.asarray(p) - p_ref) / beta)
