r"""By-pass (safety) valve ([AL] 3.3).

Equation page
-------------
Energised (normal): the servo valve's A and B ports connect to the cylinder; the by-pass is
closed. De-energised (safe): the servo valve ports are blocked and each chamber connects to return
through the by-pass orifice, :math:`q_b = K_b\,g(p - p_T)` with the regularised orifice law of
:mod:`.orifice`; :math:`K_b` reproduces ``open_flow_m3_s`` at ``open_pressure_drop_pa``. The
actuator under test then only feels the by-pass throttling of the load cylinder.

States: the energised flag (the command, from the rig supervisor :mod:`twin.safety.supervisor`) and
the opening :math:`b \in [0, 1]`, which follows the command at the constant rate
:math:`1/T_{sw}` (``switching_time_s``; 0 = instantaneous). While it switches the servo-valve
ports are connected through :math:`1 - b` and the by-pass orifice through :math:`b`
(:math:`K_b b`): a linear crossover. Leaves out: the solenoid's delay before the spool moves
(lump it into ``switching_time_s``).
"""

from __future__ import annotations

from twin.hydraulics.params import BypassValveParams

__all__ = ["bypass_coefficient"]


def bypass_coefficient(p: BypassValveParams, dp_laminar_pa: float) -> float:
    """Flow coefficient K_b [m^3/(s Pa^0.5)] of the open by-pass path of one chamber."""
    dp = p.open_pressure_drop_pa
    return p.open_flow_m3_s / (dp / (dp * dp + dp_laminar_pa * dp_laminar_pa) ** 0.25)
