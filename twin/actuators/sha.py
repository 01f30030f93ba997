r"""Servohydraulic actuator under test (SHA): its own servo valve, cylinder and 210 bar supply
(the components of :mod:`twin.hydraulics`), with its own position loop.

Equation page
-------------
The SHA's hydraulics are a second :class:`~twin.hydraulics.circuit.CircuitParams` circuit per
station, integrated exactly like the load system's; its rod force drives ``dut_slide``. Position
loop (the actuator's own controller, at the rig rate):

.. math:: u = \mathrm{sat}_{\pm 1}\big(K_x (x_{cmd} - x)\big)

Parameter choice (assumed unless marked; [AL] 3.2 and 6.3 give the requirements): 210 bar supply
([AL] 2.1 SPEC); piston area 1.95e-3 m^2 for a stall force just over 40 kN; a valve rated
4.3 L/min at 70 bar, i.e. 7.4 L/min at full supply, for a no-load top speed of 0.06 m/s (with
the vented load cylinder in tow); valve dynamics 30 Hz, damping 0.9, lag 3 ms, delay 0.5 ms (an
older, smaller valve than the load valve) so that the rod reaches 63 % of top speed in about
13 ms; position gain 185 1/m for a
first-order position loop of about 90 ms to 63 % on small steps.

Leaves out: the SHA's own position sensor dynamics, its internal damping orifices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from twin.actuators.layouts import SHA_CONTROLLER
from twin.actuators.slots import SHA_KP, SHA_ULIM
from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.params import CylinderParams, ServoValveParams, SupplyParams

__all__ = [
    "SHAControllerParams",
    "SHACylinderParams",
    "SHAParams",
    "SHAServoValveParams",
    "SHASupplyParams",
    "pack_sha_controller",
    "sha_control",
]

_L_PER_MIN = 1.0e-3 / 60.0


@dataclass(frozen=True)
class SHAServoValveParams(ServoValveParams):
    """The SHA's own servo valve (defaults differ from the load valve's)."""

    rated_flow_m3_s: float = param(
        4.3 * _L_PER_MIN, "m^3/s", "assumed: 0.06 m/s no-load top speed ([AL] 3.2)", gt=0.0
    )
    spool_natural_frequency_hz: float = param(
        30.0, "Hz", "assumed: 63 % of top speed in about 13 ms ([AL] 6.3)", gt=0.0
    )
    spool_damping_ratio: float = param(0.9, "1", "assumed", gt=0.0)
    spool_time_constant_s: float = param(3.0e-3, "s", "assumed", gt=0.0)
    transport_delay_s: float = param(0.5e-3, "s", "assumed", ge=0.0)
    null_leakage_flow_m3_s: float = param(
        0.3 * _L_PER_MIN, "m^3/s", "assumed: small valve, 0.3 L/min at 210 bar", ge=0.0
    )


@dataclass(frozen=True)
class SHACylinderParams(CylinderParams):
    """The SHA's cylinder."""

    piston_area_a_m2: float = param(
        1.95e-3, "m^2", "assumed: stall 40.8 kN at 210 bar ([AL] 3.2: > 40 kN)", gt=0.0
    )
    piston_area_b_m2: float = param(1.95e-3, "m^2", "assumed: equal-area actuator", gt=0.0)
    dead_volume_a_m3: float = param(3.0e-5, "m^3", "assumed: compact actuator", gt=0.0)
    dead_volume_b_m3: float = param(3.0e-5, "m^3", "assumed", gt=0.0)
    relief_pressure_pa: float = param(
        240.0e5, "Pa", "assumed: chamber relief above the 210 bar supply", gt=0.0
    )
    seal_coulomb_force_n: float = param(300.0, "N", "assumed", ge=0.0)
    seal_static_force_n: float = param(400.0, "N", "assumed", ge=0.0)


@dataclass(frozen=True)
class SHASupplyParams(SupplyParams):
    """The SHA's supply."""

    supply_pressure_pa: float = param(210.0e5, "Pa", "[AL] 6.1: 210 bar", gt=0.0)
    relief_pressure_pa: float = param(230.0e5, "Pa", "assumed", gt=0.0)
    accumulator_precharge_pa: float = param(140.0e5, "Pa", "assumed", gt=0.0)


@dataclass(frozen=True)
class SHAControllerParams(ParamSet):
    """The SHA's own position loop."""

    position_gain_1_m: float = param(
        185.0, "1/m", "assumed: 63 % of a small step in about 90 ms ([AL] 6.3)", gt=0.0
    )
    command_limit: float = param(1.0, "1", "assumed: full valve opening", gt=0.0, le=1.5)


def _sha_circuit() -> CircuitParams:
    return CircuitParams(
        valve=SHAServoValveParams(), cylinder=SHACylinderParams(), supply=SHASupplyParams()
    )


@dataclass(frozen=True)
class SHAParams:
    """SHA under test: hydraulics and position controller."""

    hydraulics: CircuitParams = field(default_factory=_sha_circuit)
    controller: SHAControllerParams = field(default_factory=SHAControllerParams)


def pack_sha_controller(p: SHAControllerParams) -> np.ndarray:
    """Row (N_SHA,) of the SHA's position loop (:data:`twin.actuators.layouts.SHA_CONTROLLER`)."""
    return SHA_CONTROLLER.pack(p)


@njit
def sha_control(c, x_cmd, x) -> float:
    """Valve command [1] of the SHA's position loop."""
    u = c[SHA_KP] * (x_cmd - x)
    if u > c[SHA_ULIM]:
        return c[SHA_ULIM]
    if u < -c[SHA_ULIM]:
        return -c[SHA_ULIM]
    return u
