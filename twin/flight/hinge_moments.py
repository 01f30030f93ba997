r"""Aerodynamic hinge moments of the rig's surfaces and the load references they give.

Equation page
-------------
Per surface ([AL] 6.4, SPEC 2.7 item 6):

.. math:: M = \bar q\,S\,c\,(C_{h0} + C_{h\alpha}\alpha_{loc} + C_{h\delta}\delta)

with the local angle of attack: horizontal tails :math:`\alpha - \epsilon` with the downwash
:math:`\epsilon = \epsilon_0 + (d\epsilon/d\alpha)\alpha`; flaperons :math:`\alpha`; rudder
:math:`-\beta` (sideslip to the right loads the fin like a negative angle of attack). Positive
:math:`M` turns the surface towards positive deflection. Coefficients per surface are in
``SurfaceParams``; where they come from is said at each (DATCOM-style estimates, assumed).

The force reference of the load cylinder ([AL] eq. 28, read dimensionally):
the DUT-side force equivalent to the hinge moment, scaled so that the surface's maximum hinge
moment :math:`M_{max}` maps to the DUT's maximum allowed load :math:`F_{max}`,

.. math:: F_{DUT} = M\,F_{max}/M_{max}, \qquad F_{ref} = R\,F_{DUT}

with :math:`R = r_{DUT}/r_{load}` the DUT-to-load lever ratio (the load force giving the same
moment as :math:`F_{DUT}` at the DUT's arm). [AL] prints
:math:`F_{ref} = M_{hinge}/l \cdot F_{max}/M_{max} \cdot R`, whose :math:`1/l` only cancels
if :math:`M_{max}` is taken per unit arm; the form above is the dimensionally consistent one.

**The maximum hinge moment** is derived, not chosen for a load: the hinge moment of the surface
at full deflection at the design dynamic pressure, with no angle of attack,

.. math:: M_{max} = \bar q_d\,S\,c\,|C_{h\delta}|\,\delta_{max}

with :math:`\delta_{max}` the aircraft's surface limit (JSBSim's f16.xml) and :math:`\bar q_d`
the dynamic pressure of [AL] 6.4's test point (5000 m, Mach 0.7, ISA:
:math:`\bar q = \tfrac{\gamma}{2} p M^2` = 18.54 kPa): the largest hinge moment the surface
can produce there stands for the DUT's :math:`F_{max}` (:func:`max_hinge_moment`). A value set
in ``max_hinge_moment_n_m`` replaces the derivation.
"""

from __future__ import annotations

from dataclasses import dataclass

from twin.core.params import ParamSet, param

__all__ = ["SurfaceParams", "hinge_moment", "load_reference", "max_hinge_moment"]


@dataclass(frozen=True)
class SurfaceParams(ParamSet):
    """One control surface's hinge-moment model."""

    area_m2: float = param(2.97, "m^2", "assumed: F-16 horizontal tail, one side (5.94 total)",
                           gt=0.0)  # fmt: skip
    chord_m: float = param(1.6, "m", "assumed: mean chord of the surface", gt=0.0)
    ch0: float = param(0.0, "1", "assumed: symmetric section")
    ch_alpha_1_rad: float = param(
        -0.10, "1/rad", "assumed: DATCOM-type estimate for a hinge near 25 % chord"
    )
    ch_delta_1_rad: float = param(-0.25, "1/rad", "assumed: DATCOM-type estimate")
    local_alpha: str = param(
        "tail", "", "how the local angle of attack is formed", kind=str,
        choices=("tail", "wing", "fin"),
    )  # fmt: skip
    downwash_eps0_rad: float = param(0.0, "rad", "assumed: downwash at zero alpha (tails)")
    downwash_gradient: float = param(0.35, "1", "assumed: d eps / d alpha (tails)", ge=0.0,
                                     lt=1.0)  # fmt: skip
    max_deflection_rad: float = param(
        0.436,
        "rad",
        "JSBSim aircraft/f16/f16.xml: the surface's limit (horizontal tail +-0.436, flaperon "
        "+-0.375, rudder +-0.524 rad)",
        gt=0.0,
        le=1.0,
    )
    design_dynamic_pressure_pa: float = param(
        18.54e3,
        "Pa",
        "[AL] 6.4's test point, 5000 m and Mach 0.7: gamma/2 p M^2 with the ISA's 54.05 kPa",
        gt=0.0,
    )
    max_hinge_moment_n_m: float = param(
        0.0,
        "N m",
        "M_max of [AL] eq. 28; 0 = derived: the hinge moment of full deflection at the design "
        "dynamic pressure, q_d S c |Ch_delta| delta_max (max_hinge_moment)",
        ge=0.0,
    )


def hinge_moment(s: SurfaceParams, qbar_pa: float, alpha_rad: float, beta_rad: float,
                 delta_rad: float) -> float:  # fmt: skip
    """Hinge moment [N m] of surface ``s`` at dynamic pressure ``qbar_pa`` [Pa]."""
    if s.local_alpha == "tail":
        a = alpha_rad - (s.downwash_eps0_rad + s.downwash_gradient * alpha_rad)
    elif s.local_alpha == "wing":
        a = alpha_rad
    else:
        a = -beta_rad
    return qbar_pa * s.area_m2 * s.chord_m * (s.ch0 + s.ch_alpha_1_rad * a
                                              + s.ch_delta_1_rad * delta_rad)  # fmt: skip


def max_hinge_moment(s: SurfaceParams) -> float:
    """:math:`M_{max}` [N m] of [AL] eq. 28: ``max_hinge_moment_n_m`` if set, else the hinge
    moment of full deflection at the design dynamic pressure (see above)."""
    if s.max_hinge_moment_n_m > 0.0:
        return s.max_hinge_moment_n_m
    return (
        s.design_dynamic_pressure_pa
        * s.area_m2
        * s.chord_m
        * abs(s.ch_delta_1_rad)
        * (s.max_deflection_rad)
    )


def load_reference(moment_n_m: float, s: SurfaceParams, dut_max_load_n: float,
                   lever_ratio: float) -> float:  # fmt: skip
    """Load-cylinder force reference [N] for a hinge moment ([AL] eq. 28, see above)."""
    return lever_ratio * moment_n_m * dut_max_load_n / max_hinge_moment(s)
