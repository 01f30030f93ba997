"""Hinge moments and load references (issue 6): sign convention, scaling with dynamic pressure,
zero at zero deflection and local alpha when Ch0 = 0, [AL] eq. 28 scaling."""

import pytest

from twin.flight.hinge_moments import SurfaceParams, hinge_moment, load_reference
from twin.flight.params import default_surfaces


@pytest.mark.parametrize("name", ["elevator", "aileron", "rudder"])
def test_restoring_sign_and_linear_in_qbar(name):
    s = default_surfaces()[name]
    m1 = hinge_moment(s, 10e3, 0.0, 0.0, 0.05)
    m2 = hinge_moment(s, 20e3, 0.0, 0.0, 0.05)
    assert m1 < 0.0  # a positive deflection is pushed back (Ch_delta < 0)
    assert m2 == pytest.approx(2 * m1, rel=1e-12)
    assert hinge_moment(s, 10e3, 0.0, 0.0, -0.05) == pytest.approx(-m1, rel=1e-12)


def test_zero_at_zero_deflection_and_local_alpha():
    for s in default_surfaces().values():
        assert s.ch0 == 0.0
        assert hinge_moment(s, 18e3, 0.0, 0.0, 0.0) == 0.0


def test_local_angle_of_attack_per_surface():
    tail = SurfaceParams(downwash_gradient=0.4, ch_delta_1_rad=0.0, ch_alpha_1_rad=-0.1)
    wing = SurfaceParams(local_alpha="wing", downwash_gradient=0.0, ch_delta_1_rad=0.0)
    fin = SurfaceParams(local_alpha="fin", downwash_gradient=0.0, ch_delta_1_rad=0.0)
    q, sc = 1e4, tail.area_m2 * tail.chord_m
    # tail: alpha - eps = alpha (1 - d eps / d alpha)
    assert hinge_moment(tail, q, 0.1, 0.0, 0.0) == pytest.approx(q * sc * -0.1 * 0.1 * 0.6)
    assert hinge_moment(wing, q, 0.1, 0.0, 0.0) == pytest.approx(
        q * wing.area_m2 * wing.chord_m * wing.ch_alpha_1_rad * 0.1
    )
    # fin: sideslip to the right is a negative local angle of attack
    assert hinge_moment(fin, q, 0.0, 0.1, 0.0) == pytest.approx(
        -q * fin.area_m2 * fin.chord_m * fin.ch_alpha_1_rad * 0.1
    )


def test_load_reference_scaling():
    s = SurfaceParams(max_hinge_moment_n_m=10_000.0)
    # the design maximum hinge moment maps to the DUT's maximum load, times the lever ratio
    assert load_reference(10_000.0, s, 40e3, 0.5) == pytest.approx(20e3)
    assert load_reference(-2_500.0, s, 40e3, 1.0) == pytest.approx(-10e3)


def test_max_hinge_moment_is_derived_not_chosen():
    """M_max of [AL] eq. 28 per surface: the hinge moment of full deflection (JSBSim f16.xml's
    limits) at the dynamic pressure of [AL] 6.4's test point, gamma/2 p M^2 at 5000 m and Mach
    0.7 (ISA p = 54.05 kPa); a set value replaces the derivation."""
    from twin.flight.hinge_moments import max_hinge_moment

    q = 0.5 * 1.4 * 54.048e3 * 0.7**2
    limits = {"elevator": 0.436, "aileron": 0.375, "rudder": 0.524}  # rad, f16.xml
    for name, s in default_surfaces().items():
        assert s.max_hinge_moment_n_m == 0.0  # derived
        assert s.design_dynamic_pressure_pa == pytest.approx(q, rel=1e-3)
        assert s.max_deflection_rad == limits[name]
        m = max_hinge_moment(s)
        assert m == pytest.approx(abs(hinge_moment(s, q, 0.0, 0.0, s.max_deflection_rad)),
                                  rel=1e-3)  # fmt: skip
    assert max_hinge_moment(SurfaceParams(max_hinge_moment_n_m=5e3)) == 5e3
