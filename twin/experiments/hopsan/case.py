r"""Hopsan's *Position Servo* example rebuilt from the twin's hydraulic components.

Peer reference ([HMF]): the example model ``position_servo.hmf`` of Hopsan (Linköping
University, default component library, Apache-2.0) and its run by HopsanCLI 2.24.0, kept in
``twin/data/peers/hopsan-position-servo/`` (provenance in the README there). [HSRC]: the equations
of the Hopsan components named below, read from their sources in Hopsan/hopsan
(``componentLibraries/defaultLibrary``, ``HopsanCore/include/ComponentUtilities``) and
restated here; only Hopsan's data and parameter values are used, no Hopsan code.

Equation page
-------------
A PI position servo: reference :math:`r` (0.2 m, 0.7 m from 1 s), error :math:`e = r - x`,
valve input :math:`u = K_p e + K_i \int e\,dt` [m of spool] clipped to the spool stroke
:math:`\pm x_{v,max}`, a 4/3 closed-centre servo valve feeding a double-acting cylinder that
moves a 100 kg mass against a 100 N/m spring; the valve is fed by a fixed-displacement pump into a
1 L volume with a relief valve. 3 s at a fixed 0.1 ms step, all pressures starting at 1e5 Pa.

How each Hopsan component maps onto the twin ([HMF] names):

``Hydraulic43Valve`` -> :class:`~twin.hydraulics.params.ServoValveParams` and
:func:`~twin.hydraulics.servo_valve.land_flows`. The twin's spool is normalised: spool and
command in units of :math:`x_{ref} = x_{v,max}` = 0.01 m, ``spool_limit`` = 1 (the stroke). Each
edge has Hopsan's opening :math:`\max(x_v - x_{lap}, 0)` with the overlap
:math:`x_{lap}` = 1e-4 m, i.e. ``underlap`` :math:`= -x_{lap}/x_{ref}` = -0.01. Hopsan's
turbulent edge :math:`q = C_q f \pi d\,x\,\sqrt{2\Delta p/\rho}` is the twin's
:math:`q = K a\, g(\Delta p)` with :math:`K = C_q f \pi d\, x_{ref} \sqrt{2/\rho}` (9.98e-6
m^3/(s Pa^0.5)); the twin defines K through its rated flow at unit opening *including the lap*,
:math:`K (1 + \min(u_l, 0))\, g(\Delta p_r/2) = q_r`, so ``rated_flow_m3_s`` is computed from K
(:func:`valve_params`). No leakage (``null_leakage_flow_m3_s`` = 0, hence :math:`a_0` = 0). The
spool :math:`x_v = u/(s^2/\omega^2 + 2\delta s/\omega + 1)`, :math:`\omega` = 200 rad/s,
:math:`\delta` = 1, is the twin's third-order spool with its extra lag made negligible
(:math:`\tau` = 1e-6 s against the 5 ms spool time scale) and no transport delay. The twin's
orifice has a laminar region below ``laminar_transition_pressure_pa``; Hopsan's is turbulent down
to zero.

``HydraulicCylinderC`` -> :class:`~twin.hydraulics.params.CylinderParams`: areas, stroke, dead
volumes, bulk modulus as in [HMF]; no leakage, no friction; the twin's chamber relief valves are
disabled (cracking at 1e12 Pa) since [HMF] has none. The twin measures the rod from mid-stroke,
so ``x_twin = x - stroke/2``. Hopsan's end stops (``limitStroke``) and the mass's position clamp
are MuJoCo joint limits in ``twin/mjcf/hopsan_position_servo/``; the mass never reaches them
after the first millisecond.

``MechanicTranslationalMass``, ``MechanicTranslationalSpring`` -> the MJCF part (100 kg,
100 N/m, relaxed at x = 0), stepped by MuJoCo (implicitfast) through ``mj_step``'s C entry point.

``HydraulicVolumeMultiPort`` (1 L, 1e9 Pa) -> the supply node of the ``fixed_pump``
supply, ``line_volume_m3`` = 1e-3 with the oil's modulus (both 1e9 Pa in [HMF]); the
accumulator is made negligible (1e-12 m^3 of gas).

``HydraulicFixedDisplacementPump`` (2.5e-4 m^3/rev at 200 rad/s) -> the supply's constant-speed
pump (``fixed_pump``) at ``pump_max_speed_rev_s`` = 200/(2 pi). The pump's leakage
:math:`C_{lp}` = 1e-12 m^3/(s Pa) (0.3 % of the pump flow at 21.8 MPa) has no twin counterpart;
it is folded into the relief fit below.

``HydraulicPressureReliefValve`` -> the supply's linear relief :math:`g_r \max(p_s - p_r, 0)`.
Hopsan's valve has the static characteristic

.. math:: q = x_0 \sqrt{p - p_t},\quad x_0 = \mathrm{clip}\Big(\frac{p - p_{max}}
          {C_s + (p - p_t) C_f}, 0, x_{0,max}\Big),\quad C_s = \frac{\sqrt{p_{nom}}}{k_{cs}},
          \; C_f = \frac{1}{k_{cf}\sqrt{p_{nom}}},\; x_{0,max} = \frac{q_{nom}}{\sqrt{p_{nom}}}

(:math:`p_{nom}` = 7 MPa inside Hopsan) with a first-order lag on :math:`x_0` (``tao`` = 1 ms,
cut-off raised by the TLM impedances). The twin's relief is the tangent of
:math:`q(p) + C_{lp}(p - p_t)` at the pressure where it passes the whole pump flow
(:func:`relief_fit`: 21.85 MPa, cracking 199.5 bar, 4.20e-9 m^3/(s Pa)); the two agree within
1.2 % of the pump flow between 20.5 and 23 MPa and 2.8 % at 24 MPa (Hopsan's supply peaks at
23.8 MPa). Below the cracking pressure the twin drops the pump leakage (< 2.2e-5 m^3/s). The
twin's relief is static: it has no lag, so its supply overshoots less when the valve closes after
the second step (236 bar against Hopsan's 238 bar).

Tanks -> ``return_pressure_pa`` = 1e5 Pa.

Signal chain (``Step``, ``Subtract``, ``GainP``, ``Integrator``, ``GainI``, ``Add``) -> the
controller in :func:`_servo_loop`: Hopsan's ``SignalIntegrator2`` is trapezoidal (bilinear),
:math:`I_k = I_{k-1} + \tfrac{\Delta t}{2}(e_k + e_{k-1})`, starting at 0 with its input history
equal to the first error; the valve clips its input to :math:`\pm x_{v,max}`
(``limitValue``) and so does the controller here.

Cavitation: Hopsan clamps at 0 Pa, the twin at ``OilParams.cavitation_pressure_pa`` (> 0 by
validation), here 1 Pa (1 Pa or the twin's default 3 kPa give the same limit cycle to 0.1 %). The
models agree in memory: Hopsan's valve clamps the port pressure it sees and the cylinder hands
the piston ``max(c, 0)``, but its TLM chamber keeps integrating continuity below zero, so the
chamber stays at 0 Pa until the void it opened is refilled ([HSRC] HydraulicCylinderC); the
twin keeps each chamber's void volume, grown by the volume the floor adds and closed by later
compression before the pressure may rise (:mod:`twin.hydraulics.circuit`). (This cross-check is
what showed that the twin's first, memoryless floor stiffened a cavitating cycle: 27.1 Hz and
7.1 mm against Hopsan's 24.3 Hz and 11.1 mm.)

Integration schemes: Hopsan couples its components by transmission-line (TLM) elements (each
volume a pair of delayed wave variables with impedance :math:`Z_c \propto \beta\Delta t/V` and a
0.1..0.3 numerical damping filter); the twin advances the pressures by linearly implicit Euler
with the analytic Jacobian and the mass by MuJoCo's implicitfast Euler, both first order.

Loop order per step (as :mod:`twin.engine.kernel`): measure x_k -> PI -> command into the valve's
delay line -> apply the piston force of p_k -> log row k -> ``mj_step`` -> circuit to k+1 with
the new rod position and velocity.

Known differences (measured, MuJoCo 4.0.1; ``scripts/hopsan_position_servo.py`` prints them)
--------------------------------------------------------------------------------------------
The first step from rest matches: peak 0.2916 m at 0.0706 s against Hopsan's 0.2922 m at 0.0709
s (-0.22 %, -0.3 ms). After each step the servo hunts: PI with an overlapped valve and no
friction or leakage sustains a limit cycle near the oil-spring frequency in which chamber A
(later B) cavitates every cycle. The twin's cycle is 23.8 Hz and 11.9 mm on 0.4..1 s, Hopsan's
24.3 Hz and 11.1 mm. The twin's cycle converges at first order in its step, towards Hopsan's
(24.06 Hz at 25 us, 24.10 Hz at 10 us), and is insensitive to the laminar region and the spool
lag (< 0.1 %). Its phase at the 1 s step, after about 20 cycles, decides the second step: the
second peak's value matches (-0.05 %) but it comes 4.5 ms early, and over 3 s the drifting phase
of a cycle about 12 mm in amplitude alone gives an RMS position difference of order 2 % of the
step (measured 2.6 %). Started from Hopsan's logged state just before the step
(:func:`hopsan_state_at`), the twin reproduces the second peak to -0.08 % and -0.4 ms and the
trajectory to 1.1 s to 0.3 % RMS, supply collapse to 17 bar and 870 bar spike in chamber B
included: the components agree; the phase of the hunting cycle at the step does not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.core.errors import ParameterError
from twin.core.params import ParamSet, param
from twin.hydraulics.circuit import CircuitParams, initial_state, pack_circuit
from twin.hydraulics.params import (
    BypassValveParams,
    CylinderParams,
    OilParams,
    ServoValveParams,
    SupplyParams,
)
from twin.hydraulics.slots import HS_PA, HS_PB, HS_PS

__all__ = [
    "PART",
    "PositionServoCase",
    "circuit_params",
    "hopsan_relief_flow",
    "pack_position_servo",
    "relief_fit",
    "valve_params",
]

#: MJCF part of the load (mass, spring, stops, piston force actuator).
PART = "hopsan_position_servo"

#: Hopsan's relief valve nominal pressure, fixed inside the component ([HSRC]
#: HydraulicPressureReliefValve).
_RELIEF_NOMINAL_PRESSURE_PA = 7.0e6
_HMF = "[HMF] position_servo.hmf"


@dataclass(frozen=True)
class PositionServoCase(ParamSet):
    """Hopsan's *Position Servo* parameters ([HMF]) and the twin-side choices of the mapping."""

    # -- 4/3 servo valve (Hydraulic43Valve "4_3_Servo_Valve")
    spool_stroke_m: float = param(0.01, "m", f"{_HMF}: 4_3_Servo_Valve#x_vmax", gt=0.0)
    spool_diameter_m: float = param(0.01, "m", f"{_HMF}: 4_3_Servo_Valve#d", gt=0.0)
    area_gradient_fraction: float = param(
        1.0, "1", f"{_HMF}: 4_3_Servo_Valve#f_pa = f_pb = f_at = f_bt", gt=0.0, le=1.0
    )
    discharge_coefficient: float = param(0.67, "1", f"{_HMF}: 4_3_Servo_Valve#C_q", gt=0.0)
    density_kg_m3: float = param(890.0, "kg/m^3", f"{_HMF}: 4_3_Servo_Valve#rho", gt=0.0)
    spool_overlap_m: float = param(
        1.0e-4, "m", f"{_HMF}: 4_3_Servo_Valve#x_pa = x_pb = x_at = x_bt", ge=0.0
    )
    spool_natural_frequency_rad_s: float = param(
        200.0, "rad/s", f"{_HMF}: 4_3_Servo_Valve#omega_h", gt=0.0
    )
    spool_damping_ratio: float = param(1.0, "1", f"{_HMF}: 4_3_Servo_Valve#delta_h", gt=0.0)
    # -- cylinder (HydraulicCylinderC "Cylinder_C")
    piston_area_a_m2: float = param(1.0e-3, "m^2", f"{_HMF}: Cylinder_C#A_1", gt=0.0)
    piston_area_b_m2: float = param(1.0e-3, "m^2", f"{_HMF}: Cylinder_C#A_2", gt=0.0)
    stroke_m: float = param(1.0, "m", f"{_HMF}: Cylinder_C#s_l", gt=0.0)
    dead_volume_a_m3: float = param(3.0e-4, "m^3", f"{_HMF}: Cylinder_C#V_1", gt=0.0)
    dead_volume_b_m3: float = param(3.0e-4, "m^3", f"{_HMF}: Cylinder_C#V_2", gt=0.0)
    bulk_modulus_pa: float = param(
        1.0e9, "Pa", f"{_HMF}: Cylinder_C#Beta_e = Hydraulic_Volume_Multi_Port#Beta_e", gt=0.0
    )
    # -- supply: pump, volume, relief valve, tanks
    pump_displacement_m3_rev: float = param(
        2.5e-4, "m^3/rev", f"{_HMF}: Q_type_Fixed_Displacement_Pump_1#D_p", gt=0.0
    )
    pump_speed_rad_s: float = param(
        200.0, "rad/s", f"{_HMF}: Q_type_Fixed_Displacement_Pump_1#n_p", gt=0.0
    )
    pump_leakage_m3_s_pa: float = param(
        1.0e-12, "m^3/(s Pa)", f"{_HMF}: Q_type_Fixed_Displacement_Pump_1#C_lp", ge=0.0
    )
    supply_volume_m3: float = param(1.0e-3, "m^3", f"{_HMF}: Hydraulic_Volume_Multi_Port#V", gt=0.0)
    relief_pressure_pa: float = param(2.0e7, "Pa", f"{_HMF}: Pressure_Relief_Valve#p_max", gt=0.0)
    relief_spring_coefficient_m3_s_pa: float = param(
        1.0e-8, "m^3/(s Pa)", f"{_HMF}: Pressure_Relief_Valve#k_cs", gt=0.0
    )
    relief_flow_force_coefficient_m3_s_pa: float = param(
        1.0e-8, "m^3/(s Pa)", f"{_HMF}: Pressure_Relief_Valve#k_cf", gt=0.0
    )
    relief_nominal_flow_m3_s: float = param(
        0.01, "m^3/s", f"{_HMF}: Pressure_Relief_Valve#q_nom", gt=0.0
    )
    relief_time_constant_s: float = param(
        1.0e-3,
        "s",
        f"{_HMF}: Pressure_Relief_Valve#tao (not modelled: the twin's relief is static)",
        gt=0.0,
    )
    tank_pressure_pa: float = param(1.0e5, "Pa", f"{_HMF}: Tank_C, Tank_C_1, Tank_C_2 #p", gt=0.0)
    # -- controller, reference, run
    proportional_gain_m_m: float = param(0.0264249, "m/m", f"{_HMF}: GainP#k", ge=0.0)
    integral_gain_1_s: float = param(0.000672426, "1/s", f"{_HMF}: GainI#k", ge=0.0)
    reference_initial_m: float = param(0.2, "m", f"{_HMF}: Step#y_0")
    reference_step_m: float = param(0.5, "m", f"{_HMF}: Step#y_A")
    reference_step_time_s: float = param(1.0, "s", f"{_HMF}: Step#t_step", ge=0.0)
    duration_s: float = param(3.0, "s", f"{_HMF}: simulationtime stop", gt=0.0)
    timestep_s: float = param(1.0e-4, "s", f"{_HMF}: simulationtime timestep", gt=0.0)
    initial_pressure_pa: float = param(
        1.0e5, "Pa", f"{_HMF}: P1#Pressure, P2#Pressure start values", gt=0.0
    )
    # -- twin-side choices (no Hopsan counterpart)
    spool_lag_time_constant_s: float = param(
        1.0e-6,
        "s",
        "assumed: the twin's spool lag tau (must be > 0); 1e-6 s << 1/omega = 5 ms, harmless",
        gt=0.0,
    )
    laminar_transition_pressure_pa: float = param(
        1.0e3,
        "Pa",
        "assumed: the twin's orifice laminar region (Hopsan: turbulent to 0); "
        "1 kPa changes the flow by < 3e-5 relative above 1 bar",
        gt=0.0,
    )
    cavitation_pressure_pa: float = param(
        1.0, "Pa", "assumed: near Hopsan's 0 Pa floor (the twin requires > 0)", gt=0.0
    )
    rated_pressure_drop_pa: float = param(
        70.0e5, "Pa", "assumed: total drop at which the twin's rated flow is stated (any)", gt=0.0
    )

    def _check(self) -> None:
        if self.spool_overlap_m >= 0.2 * self.spool_stroke_m:
            self._fail("spool_overlap_m", "must be below 0.2 spool_stroke_m (twin's lap range)")
        if self.initial_pressure_pa < self.tank_pressure_pa:
            self._fail("initial_pressure_pa", "must be >= tank_pressure_pa")

    @property
    def pump_flow_m3_s(self) -> float:
        """Pump delivery D n / (2 pi) [m^3/s] (Hopsan's n is in rad/s)."""
        return self.pump_displacement_m3_rev * self.pump_speed_rad_s / (2.0 * math.pi)

    @property
    def flow_coefficient_m3_s_pa05(self) -> float:
        """Land flow coefficient K at unit normalised opening, x_ref = the spool stroke."""
        return (
            self.discharge_coefficient
            * self.area_gradient_fraction
            * math.pi
            * self.spool_diameter_m
            * self.spool_stroke_m
            * math.sqrt(2.0 / self.density_kg_m3)
        )


def hopsan_relief_flow(case: PositionServoCase, p_pa, include_pump_leakage: bool = False):
    """Static flow [m^3/s] of Hopsan's relief valve at inlet pressure ``p_pa`` [Pa] to tank.

    With ``include_pump_leakage`` the pump's leakage :math:`C_{lp}(p - p_t)` is added (the total
    that the twin's linear relief stands for).
    """
    p = np.asarray(p_pa, dtype=float)
    pn = _RELIEF_NOMINAL_PRESSURE_PA
    cs = math.sqrt(pn) / case.relief_spring_coefficient_m3_s_pa
    cf = 1.0 / (case.relief_flow_force_coefficient_m3_s_pa * math.sqrt(pn))
    x0max = case.relief_nominal_flow_m3_s / math.sqrt(pn)
    dp = np.maximum(p - case.tank_pressure_pa, 0.0)
    x0 = np.clip((p - case.relief_pressure_pa) / (cs + dp * cf), 0.0, x0max)
    q = x0 * np.sqrt(dp)
    if include_pump_leakage:
        q = q + case.pump_leakage_m3_s_pa * dp
    return q


def relief_fit(case: PositionServoCase) -> tuple[float, float, float]:
    """Linear relief (cracking pressure [Pa], conductance [m^3/(s Pa)]) fitted to Hopsan's.

    The tangent of Hopsan's static characteristic plus the pump leakage at the pressure where they
    pass the whole pump flow (the supply's steady state with the servo valve closed). Returns
    (cracking_pa, conductance_m3_s_pa, operating_pa).
    """
    q_pump = case.pump_flow_m3_s

    def f(p):
        return float(hopsan_relief_flow(case, p, include_pump_leakage=True)) - q_pump

    lo, hi = case.relief_pressure_pa, 10.0 * case.relief_pressure_pa
    if f(hi) < 0.0:
        raise ParameterError(
            f"PositionServoCase.relief_nominal_flow_m3_s = {case.relief_nominal_flow_m3_s!r} m^3/s:"
            f" the relief cannot pass the pump flow {q_pump:.4g} m^3/s"
        )
    for _ in range(200):  # bisection: the characteristic is monotonic above p_max
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0.0 else (lo, mid)
    p0 = 0.5 * (lo + hi)
    h = 1.0e-4 * (p0 - case.tank_pressure_pa)
    g = (f(p0 + h) - f(p0 - h)) / (2.0 * h)
    return p0 - q_pump / g, g, p0


def valve_params(case: PositionServoCase) -> ServoValveParams:
    """The servo valve in the twin's normalised parameters (see the equation page)."""
    underlap = -case.spool_overlap_m / case.spool_stroke_m
    dpl = case.laminar_transition_pressure_pa
    half = 0.5 * case.rated_pressure_drop_pa
    g_half = half / (half * half + dpl * dpl) ** 0.25
    rated = case.flow_coefficient_m3_s_pa05 * (1.0 + underlap) * g_half
    return ServoValveParams(
        rated_flow_m3_s=rated,
        rated_pressure_drop_pa=case.rated_pressure_drop_pa,
        spool_natural_frequency_hz=case.spool_natural_frequency_rad_s / (2.0 * math.pi),
        spool_damping_ratio=case.spool_damping_ratio,
        spool_time_constant_s=case.spool_lag_time_constant_s,
        transport_delay_s=0.0,
        spool_limit=1.0,
        underlap=underlap,
        null_leakage_flow_m3_s=0.0,
        laminar_transition_pressure_pa=dpl,
        hysteresis=0.0,
        null_bias=0.0,
        flow_gain_asymmetry=0.0,
    )


def circuit_params(case: PositionServoCase) -> CircuitParams:
    """Hopsan's components expressed in the twin's parameter sets."""
    crack, g_relief, _ = relief_fit(case)
    oil = OilParams(
        bulk_modulus_pa=case.bulk_modulus_pa,
        density_kg_m3=case.density_kg_m3,
        entrained_air_fraction=0.0,
        atmospheric_pressure_pa=case.tank_pressure_pa,
        cavitation_pressure_pa=case.cavitation_pressure_pa,
    )
    cyl = CylinderParams(
        piston_area_a_m2=case.piston_area_a_m2,
        piston_area_b_m2=case.piston_area_b_m2,
        stroke_m=case.stroke_m,
        dead_volume_a_m3=case.dead_volume_a_m3,
        dead_volume_b_m3=case.dead_volume_b_m3,
        extra_volume_a_m3=0.0,
        extra_volume_b_m3=0.0,
        internal_leakage_m3_s_pa=0.0,
        relief_pressure_pa=1.0e12,  # no chamber relief in [HMF]
        seal_coulomb_force_n=0.0,
        seal_static_force_n=0.0,
        seal_viscous_n_s_m=0.0,
    )
    # constant-speed pump, the relief valve sets the pressure
    supply = SupplyParams(
        model="fixed_pump",
        supply_pressure_pa=0.99 * crack,
        return_pressure_pa=case.tank_pressure_pa,
        pump_displacement_m3_rev=case.pump_displacement_m3_rev,
        pump_max_speed_rev_s=case.pump_speed_rad_s / (2.0 * math.pi),
        pump_pressure_gain_rev_s_pa=1.0,
        pump_pressure_integral_rev_s2_pa=0.0,
        accumulator_gas_volume_m3=1.0e-12,  # negligible: ~1e-8 of the volume's capacitance
        accumulator_precharge_pa=0.5 * crack,
        line_volume_m3=case.supply_volume_m3,
        relief_pressure_pa=crack,
        relief_conductance_m3_s_pa=g_relief,
    )
    return CircuitParams(
        oil=oil,
        valve=valve_params(case),
        cylinder=cyl,
        supply=supply,
        bypass=BypassValveParams(energised=True),
    )


def pack_position_servo(case: PositionServoCase) -> tuple[np.ndarray, np.ndarray]:
    """Packed parameter row and initial state of the circuit.

    The row is :func:`~twin.hydraulics.circuit.pack_circuit`'s; the state has every pressure at
    ``initial_pressure_pa`` and the spool at rest.
    """
    p = circuit_params(case)
    h = pack_circuit(p, case.timestep_s)
    s = initial_state(p)
    s[HS_PA] = s[HS_PB] = s[HS_PS] = case.initial_pressure_pa
    return h, s
