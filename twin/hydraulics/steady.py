r"""Static equilibria of a station, from the same parameter objects as the nonlinear twin.

Locked piston at steady state: pressures constant and the piston at rest, so the valve must
deliver exactly the internal leakage (and make up the valve's own null leakage imbalance):

.. math:: q_A(\hat x, p_A, p_B) = q_i, \quad q_B(\hat x, p_A, p_B) = -q_i, \quad
          p_A A_A - p_B A_B - p_0(A_A - A_B) = F

Three equations for :math:`\hat x, p_A, p_B`. A proportional controller holds :math:`\hat x`
only through a force error, so the steady-state error is :math:`e = \hat x / K_p` (friction at
rest makes the pressure force and the measured force differ by at most the breakaway force; the
equilibrium here is the friction-free one).
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.orifice import orifice_flow_array
from twin.hydraulics.servo_valve import valve_coefficients

__all__ = [
    "flow_gains",
    "load_flow",
    "locked_equilibrium",
    "locked_steady_state_error",
    "valve_port_flows",
]


def valve_port_flows(p: CircuitParams, xs: float, pa: float, pb: float) -> tuple[float, float]:
    """Servo-valve flows into chambers A and B [m^3/s] at spool position ``xs`` [1] (the spool
    state: the valve's null bias is added here, as in the compiled land flows)."""
    v = p.valve
    c = valve_coefficients(v)
    ps, pt = p.supply.supply_pressure_pa, p.supply.return_pressure_pa
    k, a0, dpl, ul = (
        c.flow_coefficient_m3_s_pa05,
        c.leakage_opening,
        (v.laminar_transition_pressure_pa),
        v.underlap,
    )
    xh = xs + v.null_bias  # from the hydraulic null (servo_valve.land_flows)
    o_pos = max(xh + ul, 0.0) + a0
    o_neg = (max(-xh + ul, 0.0) + a0) * (1.0 - v.flow_gain_asymmetry)
    qa = orifice_flow_array(k, o_pos, ps - pa, dpl) - orifice_flow_array(k, o_neg, pa - pt, dpl)
    qb = orifice_flow_array(k, o_neg, ps - pb, dpl) - orifice_flow_array(k, o_pos, pb - pt, dpl)
    return float(qa), float(qb)


def locked_equilibrium(p: CircuitParams, force_n: float) -> tuple[float, float, float]:
    """Spool position [1] and chamber pressures [Pa] holding ``force_n`` on a locked piston."""
    cyl = p.cylinder
    patm = p.oil.atmospheric_pressure_pa
    mid = 0.5 * (p.supply.supply_pressure_pa + p.supply.return_pressure_pa)
    scale_q = p.valve.rated_flow_m3_s

    def res(z):
        xs, pa = z[0], z[1] * 1e7
        pb = (
            pa * cyl.piston_area_a_m2
            - patm * (cyl.piston_area_a_m2 - cyl.piston_area_b_m2)
            - force_n
        ) / cyl.piston_area_b_m2
        qi = cyl.internal_leakage_m3_s_pa * (pa - pb)
        qa, qb = valve_port_flows(p, xs, pa, pb)
        return [(qa - qi) / scale_q, (qb + qi) / scale_q]

    pa0 = mid + 0.5 * force_n / cyl.piston_area_a_m2
    sol = scipy.optimize.fsolve(res, [0.0, pa0 * 1e-7], xtol=1e-13, full_output=True)
    z = sol[0]
    pa = z[1] * 1e7
    pb = (
        pa * cyl.piston_area_a_m2 - patm * (cyl.piston_area_a_m2 - cyl.piston_area_b_m2) - force_n
    ) / cyl.piston_area_b_m2
    if np.max(np.abs(res(z))) > 1e-9:
        raise RuntimeError(f"locked equilibrium at {force_n} N did not converge")
    return float(z[0]), float(pa), float(pb)


def locked_steady_state_error(p: CircuitParams, gain_1_n: float, force_n: float) -> float:
    """Force error [N] a P controller of gain ``gain_1_n`` [1/N] keeps at ``force_n``."""
    xs, _, _ = locked_equilibrium(p, force_n)
    return xs / gain_1_n


def load_flow(p: CircuitParams, xs: float, pl: float) -> float:
    """Load flow q_L = (q_A - q_B)/2 [m^3/s] at spool ``xs`` [1] and load pressure ``pl`` [Pa]
    (chambers symmetric about the mean of supply and return)."""
    mid = 0.5 * (p.supply.supply_pressure_pa + p.supply.return_pressure_pa)
    qa, qb = valve_port_flows(p, xs, mid + 0.5 * pl, mid - 0.5 * pl)
    return 0.5 * (qa - qb)


def flow_gains(
    p: CircuitParams, load_pressure_pa: float = 0.0, spool: float = 0.0
) -> tuple[float, float]:
    """K_q [m^3/s per unit command] and K_c [m^3/(s Pa)] at an operating point (K_c includes
    the cylinder's internal leakage)."""
    dx = 1e-6
    dp = 1e3
    kq = (load_flow(p, spool + dx, load_pressure_pa) - load_flow(p, spool - dx, load_pressure_pa)
          ) / (2 * dx)  # fmt: skip
    kc = -(load_flow(p, spool, load_pressure_pa + dp) - load_flow(p, spool, load_pressure_pa - dp)
           ) / (2 * dp)  # fmt: skip
    kc += p.cylinder.internal_leakage_m3_s_pa
    return kq, kc
