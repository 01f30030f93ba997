r"""Air-load force controller, feedback part ([AL] 5.1, 5.2).

Equation page
-------------
Purely proportional feedback on the force error, no integrator ([AL] 5.1: an integrator
limit-cycles with the valve hysteresis), saturated to the valve's command range:

.. math:: u = \mathrm{sat}_{\pm u_{max}}\big(K_p (F_{ref} - F_{meas}) + u_{ff}\big)

**Signal scaling.** :math:`u` is dimensionless, in units of the servo valve's rated opening
(:mod:`twin.hydraulics.servo_valve`): :math:`u = 1` opens the valve fully (38 L/min at 70 bar valve
drop). Hence :math:`K_p` is in 1/N: a force error of 1 kN with :math:`K_p = 10^{-5}` 1/N asks for
1 % opening. [AL]'s gains (5e-5 EMA, 1e-4 SHA) are in the rig's own, unstated, signal units
(probably volts per volt of the force channel); see the closing notes for the relation.

The feed-forward command :math:`u_{ff}` of :mod:`twin.controllers.feedforward` is added before
the saturation.

States: none.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from twin.controllers.layouts import FEEDBACKS, FORCE_CONTROLLER, FORCE_MODES
from twin.controllers.slots import (
    FC_KP,
    FC_MODE,
    FC_ULIM,
    FCM_OPEN_LOOP,
)
from twin.core.jit import njit
from twin.core.params import ParamSet, param

__all__ = ["ForceControllerParams", "force_command", "pack_force_controller"]


@dataclass(frozen=True)
class ForceControllerParams(ParamSet):
    """Proportional force controller of one air-load station."""

    proportional_gain_1_n: float = param(
        1.314e-5,
        "1/N",
        "twin design ([AL] 5.1 rule): 60 deg phase margin, 11.0 dB gain margin, 120 Hz "
        "closed-loop bandwidth at zero load and speed, EMA side (twin.analysis.linear)",
        gt=0.0,
    )
    command_limit: float = param(
        1.0, "1", "assumed: valve command saturation at full rated opening", gt=0.0, le=1.5
    )
    feedback: str = param(
        "load_cell",
        "",
        "[AL] 6.2: force fed back from the load cell, the load pressure times area, the mix "
        "filter of both, or the mix filter followed by the EKF",
        kind=str,
        choices=FEEDBACKS.names,
    )
    mix_corner_hz: float = param(
        3.16,
        "Hz",
        "designed ([AL] 6.2 gives none): the highest corner keeping 45 deg phase and 6 dB gain "
        "margin on option A at its gain (60 deg through the containers' load pressure), where "
        "the small chamber raises the load cell's path; the friction's error then decays within "
        "5 / omega_c = 0.25 s (twin.analysis.filter_study.design_mix_corner)",
        gt=0.0,
    )
    mode: str = param(
        "force",
        "",
        "'force' closes the force loop; 'open_loop' feeds the reference to the valve as command",
        kind=str,
        choices=FORCE_MODES.names,
    )


def pack_force_controller(
    p: ForceControllerParams, control_dt_s: float = 1e-4, piston_area_m2: float = 0.00194
) -> np.ndarray:
    """Row (N_FC,) of the controller's parameters (:data:`~twin.controllers.layouts.
    FORCE_CONTROLLER`)."""
    return FORCE_CONTROLLER.pack(SimpleNamespace(p=p, dt=control_dt_s, ap=piston_area_m2))


@njit
def force_command(c, reference, measured, u_ff) -> float:
    """Valve command [1]: P control on the force error [N] plus the feed-forward command
    ``u_ff`` [1], saturated; in open loop the reference itself is the command."""
    if c[FC_MODE] == FCM_OPEN_LOOP:
        u = reference
    else:
        u = c[FC_KP] * (reference - measured) + u_ff
    lim = c[FC_ULIM]
    if u > lim:
        return lim
    if u < -lim:
        return -lim
    return u
