r"""Hopsan's open-loop *valve + cylinder + mass + stiff spring* case rebuilt from the twin's
hydraulic components (the second Hopsan peer).

Peer reference ([VCS]): the model ``valve_cylinder_spring.hmf`` (derived from Hopsan's example
*Position Servo*; Hopsan, Linköping University, default component library, Apache-2.0) and its
runs by HopsanCLI 2.24.0 at 1e-4 s and 1e-5 s, kept in
``twin/data/peers/hopsan-valve-cylinder-spring/`` (provenance in the README there). Only Hopsan's
data and parameter values are used, no Hopsan code; the component equations are those the shared
README states.

Equation page
-------------
A 4/3 servo valve fed from an ideal 300 bar source drives a symmetric cylinder that pushes a
10 kg mass (2000 N s/m viscous to ground) against a 1e7 N/m spring to ground; the spool command
is a 1e-4 m pulse from 0.01 to 0.2 s; 0.4 s at a fixed 1e-4 s step, the chambers starting at the
null equilibrium (ps + pt)/2.

How each Hopsan component maps onto the twin ([VCS] names):

``Hydraulic43Valve`` -> :class:`~twin.hydraulics.params.ServoValveParams`. Spool and command in
units of :math:`x_{ref} = x_{v,max}` = 5e-4 m (``spool_limit`` = 1). Hopsan's edges open by
:math:`\max(x_v - x_{lap}, 0)` with :math:`x_{lap}` = -4e-6 m on all four: an underlap, the
twin's ``underlap`` :math:`= 4\cdot10^{-6}/x_{ref}` = 0.008. Hopsan's turbulent edge
:math:`q = C_q \pi d\,x\sqrt{2\Delta p/\rho}` is the twin's :math:`q = K a\,g(\Delta p)` with
:math:`K = C_q \pi d\,x_{ref}\sqrt{2/\rho}` (3.38e-7 m^3/(s Pa^0.5)); the twin defines K by its
rated flow at unit opening including the underlap, :math:`K (1 + u_l) g(\Delta p_r/2) = q_r`,
and its leakage opening :math:`a_0` by the null leakage, which here is the underlap's alone
(:math:`a_0` = 0: ``null_leakage_flow_m3_s`` = :math:`2 K u_l g(p_l/2)`, :func:`valve_params`).
No null bias, asymmetry or hysteresis. The spool :math:`x_v = u/(s^2/\omega^2 + 2\delta s/\omega +
1)`, 500 Hz, :math:`\delta` = 1 (Hopsan: Tustin) is the twin's third-order spool (exact
first-order hold) with its extra lag made negligible (:math:`\tau` = 1e-7 s against the 0.3 ms
spool time scale) and no transport delay. The twin's orifices are laminar below
``laminar_transition_pressure_pa`` (1 kPa here); Hopsan's are turbulent down to zero.

``HydraulicCylinderC`` -> :class:`~twin.hydraulics.params.CylinderParams`: areas, stroke, dead
volumes (Hopsan's :math:`V_A = V_1 + A_1 x` from the retracted end is the twin's
:math:`V_{dA} + A_A (x + s/2)` from mid stroke), bulk modulus; no leakage, no friction; the twin's
chamber reliefs off (cracking at 1e12 Pa). The rod force on the mass is :math:`p_A A_1 - p_B A_2`.

``MechanicTranslationalMass``, ``MechanicTranslationalSpring`` -> the MJCF part
``twin/mjcf/hopsan_valve_cylinder_spring/`` (10 kg, 2000 N s/m, 1e7 N/m relaxed at the start),
stepped by MuJoCo (implicitfast) through ``mj_step``'s C entry point.

``HydraulicPressureSourceC``, ``HydraulicTankC`` -> the twin's ideal (``constant``) supply at
3e7 Pa and return at 1e5 Pa.

``SignalPulse`` -> the command: Hopsan evaluates its sources at the end of the step they act
over (a step ends at :math:`t_k`, the pulse active where :math:`t_k + \Delta t/2 \in [t_{start},
t_{end})`); the twin's command of tick :math:`k` acts over :math:`(t_k, t_{k+1}]`, so tick
:math:`k` takes Hopsan's pulse at :math:`t_{k+1}` (:func:`spool_command`).

Expected differences: Hopsan couples its components by transmission lines (one step of delay in
each C-type component, a 0.1 numerical filter on the chamber wave variables); the twin advances
the pressures by linearly implicit Euler and the mass by MuJoCo's implicitfast Euler, both first
order. Hopsan's own 1e-4 s against 1e-5 s runs differ by 0.2 % of the range in pressure,
position and force, by 1 % in the ringing frequency (221 against 222.5 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.core.params import ParamSet, param
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.params import (
    BypassValveParams,
    CylinderParams,
    OilParams,
    ServoValveParams,
    SupplyParams,
)

__all__ = ["VCS_PART", "ValveCylinderSpringCase", "spool_command", "vcs_circuit", "vcs_valve"]

#: MJCF part of the load (mass, spring, damper, rod force actuator).
VCS_PART = "hopsan_valve_cylinder_spring"
_VCS = "[VCS] valve_cylinder_spring.hmf"


@dataclass(frozen=True)
class ValveCylinderSpringCase(ParamSet):
    """The [VCS] model's parameters and the twin-side choices of the mapping."""

    # -- 4/3 servo valve (Hydraulic43Valve "4_3_Servo_Valve")
    discharge_coefficient: float = param(0.67, "1", f"{_VCS}: 4_3_Servo_Valve#C_q", gt=0.0)
    density_kg_m3: float = param(870.0, "kg/m^3", f"{_VCS}: 4_3_Servo_Valve#rho", gt=0.0)
    spool_diameter_m: float = param(6.7e-3, "m", f"{_VCS}: 4_3_Servo_Valve#d", gt=0.0)
    area_gradient_fraction: float = param(
        1.0, "1", f"{_VCS}: 4_3_Servo_Valve#f_pa = f_pb = f_at = f_bt", gt=0.0, le=1.0
    )
    spool_underlap_m: float = param(
        4.0e-6, "m", f"{_VCS}: 4_3_Servo_Valve#x_pa = x_pb = x_at = x_bt = -4e-6 m", ge=0.0
    )
    spool_stroke_m: float = param(5.0e-4, "m", f"{_VCS}: 4_3_Servo_Valve#x_vmax", gt=0.0)
    spool_natural_frequency_rad_s: float = param(
        2.0 * math.pi * 500.0, "rad/s", f"{_VCS}: 4_3_Servo_Valve#omega_h", gt=0.0
    )
    spool_damping_ratio: float = param(1.0, "1", f"{_VCS}: 4_3_Servo_Valve#delta_h", gt=0.0)
    # -- cylinder (HydraulicCylinderC "Cylinder_C")
    piston_area_m2: float = param(1.159e-3, "m^2", f"{_VCS}: Cylinder_C#A_1 = A_2", gt=0.0)
    stroke_m: float = param(0.1, "m", f"{_VCS}: Cylinder_C#s_l", gt=0.0)
    dead_volume_m3: float = param(2.3205e-4, "m^3", f"{_VCS}: Cylinder_C#V_1 = V_2", gt=0.0)
    bulk_modulus_pa: float = param(1.0e9, "Pa", f"{_VCS}: Cylinder_C#Beta_e", gt=0.0)
    # -- sources, load, command, run
    supply_pressure_pa: float = param(3.0e7, "Pa", f"{_VCS}: Supply#p", gt=0.0)
    tank_pressure_pa: float = param(1.0e5, "Pa", f"{_VCS}: Tank_C#p", gt=0.0)
    mass_kg: float = param(10.0, "kg", f"{_VCS}: Mass#m (twin/mjcf part)", gt=0.0)
    viscous_n_s_m: float = param(2000.0, "N s/m", f"{_VCS}: Mass#B (twin/mjcf part)", ge=0.0)
    spring_n_m: float = param(1.0e7, "N/m", f"{_VCS}: Translational_Spring#k (twin/mjcf)", gt=0.0)
    command_m: float = param(1.0e-4, "m", f"{_VCS}: Spool_Command#y_A", gt=0.0)
    command_start_s: float = param(0.01, "s", f"{_VCS}: Spool_Command#t_start", ge=0.0)
    command_end_s: float = param(0.2, "s", f"{_VCS}: Spool_Command#t_end", gt=0.0)
    duration_s: float = param(0.4, "s", f"{_VCS}: simulationtime stop", gt=0.0)
    timestep_s: float = param(1.0e-4, "s", f"{_VCS}: simulationtime timestep", gt=0.0)
    # -- twin-side choices (no Hopsan counterpart)
    spool_lag_time_constant_s: float = param(
        1.0e-7, "s", "assumed: the twin's spool lag tau (> 0); 1e-7 s << 1/omega = 0.3 ms", gt=0.0
    )
    laminar_transition_pressure_pa: float = param(
        1.0e3,
        "Pa",
        "assumed: the twin's orifice laminar region (Hopsan: turbulent to 0); 1 kPa changes the "
        "flow by < 3e-5 relative above 1 bar",
        gt=0.0,
    )
    rated_pressure_drop_pa: float = param(
        70.0e5, "Pa", "assumed: total drop at which the twin's rated flow is stated (any)", gt=0.0
    )

    def _check(self) -> None:
        if self.spool_underlap_m >= 0.2 * self.spool_stroke_m:
            self._fail("spool_underlap_m", "must be below 0.2 spool_stroke_m (twin's lap range)")
        if self.command_m > self.spool_stroke_m:
            self._fail("command_m", "must be within the spool stroke")

    @property
    def flow_coefficient_m3_s_pa05(self) -> float:
        """Land flow coefficient K at unit normalised opening, x_ref = the spool stroke."""
        return (self.discharge_coefficient * self.area_gradient_fraction * math.pi
                * self.spool_diameter_m * self.spool_stroke_m
                * math.sqrt(2.0 / self.density_kg_m3))  # fmt: skip


def _g(dp: float, dpl: float) -> float:
    return dp / (dp * dp + dpl * dpl) ** 0.25


def vcs_valve(case: ValveCylinderSpringCase) -> ServoValveParams:
    """The servo valve in the twin's normalised parameters (see the equation page)."""
    ul = case.spool_underlap_m / case.spool_stroke_m
    dpl = case.laminar_transition_pressure_pa
    k = case.flow_coefficient_m3_s_pa05
    p_leak = case.supply_pressure_pa - case.tank_pressure_pa
    return ServoValveParams(
        rated_flow_m3_s=k * (1.0 + ul) * _g(0.5 * case.rated_pressure_drop_pa, dpl),
        rated_pressure_drop_pa=case.rated_pressure_drop_pa,
        spool_natural_frequency_hz=case.spool_natural_frequency_rad_s / (2.0 * math.pi),
        spool_damping_ratio=case.spool_damping_ratio,
        spool_time_constant_s=case.spool_lag_time_constant_s,
        transport_delay_s=0.0,
        spool_limit=1.0,
        underlap=ul,
        null_bias=0.0,
        flow_gain_asymmetry=0.0,
        hysteresis=0.0,
        # the underlap's own leakage only (leakage opening a0 = 0)
        null_leakage_flow_m3_s=2.0 * k * ul * _g(0.5 * p_leak, dpl),
        null_leakage_pressure_pa=p_leak,
        laminar_transition_pressure_pa=dpl,
    )


def vcs_circuit(case: ValveCylinderSpringCase) -> CircuitParams:
    """Hopsan's components expressed in the twin's parameter sets."""
    a = case.piston_area_m2
    return CircuitParams(
        oil=OilParams(
            bulk_modulus_pa=case.bulk_modulus_pa,
            density_kg_m3=case.density_kg_m3,
            entrained_air_fraction=0.0,
            atmospheric_pressure_pa=case.tank_pressure_pa,
            cavitation_pressure_pa=1.0,
        ),
        valve=vcs_valve(case),
        cylinder=CylinderParams(
            piston_area_a_m2=a,
            piston_area_b_m2=a,
            stroke_m=case.stroke_m,
            dead_volume_a_m3=case.dead_volume_m3,
            dead_volume_b_m3=case.dead_volume_m3,
            extra_volume_a_m3=0.0,
            extra_volume_b_m3=0.0,
            internal_leakage_m3_s_pa=0.0,
            relief_pressure_pa=1.0e12,
            seal_coulomb_force_n=0.0,
            seal_static_force_n=0.0,
            seal_viscous_n_s_m=0.0,
        ),
        supply=SupplyParams(
            model="constant",
            supply_pressure_pa=case.supply_pressure_pa,
            return_pressure_pa=case.tank_pressure_pa,
        ),
        bypass=BypassValveParams(energised=True),
    )


def spool_command(case: ValveCylinderSpringCase, n: int) -> np.ndarray:
    """The spool command [m] of the twin's ticks 0..n-1: Hopsan's pulse at the end of each step
    (``SignalPulse`` active where t + dt/2 is in [t_start, t_end), t the step's end)."""
    dt = case.timestep_s
    t_end_of_step = (np.arange(n) + 1) * dt
    mid = t_end_of_step + 0.5 * dt
    on = (mid >= case.command_start_s) & (mid < case.command_end_s)
    return np.where(on, case.command_m, 0.0)
