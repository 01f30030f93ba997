"""The compiled EKF of the force loop against filterpy's ExtendedKalmanFilter (issue 5): the same
process model written again in numpy, its Jacobian by central differences (so the reference does
not share the compiled filter's derivation, issue 17), the same input sequence, the same
estimates to 1e-7; and the analytic Jacobian against finite differences of the compiled model."""

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter

from twin.controllers.filters import (
    EKFParams,
    ekf_initial_state,
    ekf_model,
    ekf_step,
    fit_opening_curve,
    pack_ekf,
)
from twin.controllers.slots import (
    EKF_A1,
    EKF_A2,
    EKF_AP,
    EKF_C4BV,
    EKF_CQ,
    EKF_DROP,
    EKF_KL,
    EKF_Q1,
    EKF_Q2,
    EKF_R,
    EKF_RHO,
    EKF_TAU,
    EKF_TS,
    EKFS_P11,
    EKFS_P22,
    EKFS_X1,
    EKFS_X2,
)
from twin.hydraulics.circuit import CircuitParams
from twin.hydraulics.params import CylinderParams


class _ValveEKF(ExtendedKalmanFilter):
    """filterpy EKF with the station's nonlinear process model (predict_x overridden)."""

    def __init__(self, k):
        super().__init__(dim_x=2, dim_z=1, dim_u=2)
        self.k = k

    def _drop_area(self, x1, x2):
        k = self.k
        sgn = 1.0 if x1 >= 0.0 else -1.0
        drop = max(k[EKF_DROP] - sgn * x2, 1.0e3)
        area = k[EKF_A2] * x1 + k[EKF_A1] * x1 * abs(x1)
        return drop, area

    def f(self, x1, x2, u):
        """The process model, written again here (numpy, independent of the compiled one)."""
        k = self.k
        drop, area = self._drop_area(x1, x2)
        c = k[EKF_TS] * k[EKF_C4BV]
        n1 = x1 * (1 - k[EKF_TS] / k[EKF_TAU]) + k[EKF_TS] / k[EKF_TAU] * u[0]
        n2 = x2 + c * (
            k[EKF_CQ] * area * np.sqrt(drop / k[EKF_RHO]) - k[EKF_KL] * x2 - k[EKF_AP] * u[1]
        )
        return n1, n2

    def jacobian(self, u):
        """By central differences of the process model, not the analytic Jacobian: the
        reference is independent of the compiled filter's derivation."""
        x = (float(self.x[0, 0]), float(self.x[1, 0]))
        steps = (1e-7, 1.0)  # spool [1], pressure [Pa]
        jac = np.zeros((2, 2))
        for j, h in enumerate(steps):
            hi = list(x)
            lo = list(x)
            hi[j] += h
            lo[j] -= h
            jac[:, j] = (np.array(self.f(*hi, u)) - np.array(self.f(*lo, u))) / (2 * h)
        return jac

    def predict_x(self, u=0):
        n1, n2 = self.f(float(self.x[0, 0]), float(self.x[1, 0]), u)
        self.x = np.array([[n1], [n2]])


@pytest.mark.parametrize("lap", [0.0, -0.02])
def test_compiled_ekf_matches_filterpy(lap):
    from twin.hydraulics.params import ServoValveParams

    p = CircuitParams(cylinder=CylinderParams(extra_volume_a_m3=2.5e-3, extra_volume_b_m3=2.5e-3),
                      valve=ServoValveParams(underlap=lap))  # fmt: skip
    k = pack_ekf(EKFParams(), p, 1e-4, 3.5e-13)
    rng = np.random.default_rng(5)
    n = 3000
    t = np.arange(n) * 1e-4
    u1 = 0.05 * np.sin(2 * np.pi * 13 * t) + 0.01 * rng.standard_normal(n)
    u2 = 0.05 * np.sin(2 * np.pi * 3 * t)
    z = 40e5 * np.sin(2 * np.pi * 5 * t) + 3e5 * rng.standard_normal(n)
    s = ekf_initial_state()
    ref = _ValveEKF(k)
    ref.x = np.array([[s[EKFS_X1]], [s[EKFS_X2]]])
    ref.P = np.diag([s[EKFS_P11], s[EKFS_P22]])
    ref.Q = np.diag([k[EKF_Q1], k[EKF_Q2]])
    ref.R = np.array([[k[EKF_R]]])
    dx1 = dx2 = dp = 0.0
    for i in range(n):
        ref.F = ref.jacobian((u1[i], u2[i]))
        ref.predict(u=(u1[i], u2[i]))
        ref.update(np.array([z[i]]), lambda x: np.array([[0.0, 1.0]]), lambda x: x[1:2])
        ekf_step(k, s, u1[i], u2[i], z[i])
        # the reference's Jacobian is a central difference (its error largest where the spool
        # crosses null within a difference step, the |x1| kink): over the 3000 steps the
        # estimates agree to 1e-7 of their scales (the 0.05 spool command, the 40 bar load
        # pressure) and the covariance to 1e-7 of itself (measured 5e-9, 1e-10, 3e-9)
        dx1 = max(dx1, abs(s[EKFS_X1] - ref.x[0, 0]) / 0.05)
        dx2 = max(dx2, abs(s[EKFS_X2] - ref.x[1, 0]) / 40e5)
        dp = max(dp, abs(s[EKFS_P22] - ref.P[1, 1]) / ref.P[1, 1])
    print(f"largest relative differences: x1 {dx1:.2g}, x2 {dx2:.2g}, P22 {dp:.2g}")
    assert dx1 < 1e-7 and dx2 < 1e-7 and dp < 1e-7


def test_opening_curve_reproduces_the_rated_flow():
    from twin.hydraulics.params import ServoValveParams

    p = CircuitParams(valve=ServoValveParams.ideal())
    a1, a2 = fit_opening_curve(p, 0.7)
    q = 0.7 * (a2 + a1) * np.sqrt(70e5 / p.oil.density_kg_m3)
    assert q == pytest.approx(38 / 60000, rel=1e-3)


@pytest.mark.parametrize("x1", [-0.3, -0.01, 0.0005, 0.02, 0.4])
@pytest.mark.parametrize("x2", [-120e5, -5e5, 0.0, 30e5, 200e5])
def test_analytic_jacobian_is_the_finite_difference_of_the_model(x1, x2):
    """F = d f / d x of the compiled process model at states across both flow directions and
    load pressures, against central differences of the same compiled model (off the kinks:
    x1 = 0 and the drop floor)."""
    p = CircuitParams(cylinder=CylinderParams(extra_volume_a_m3=2.5e-3, extra_volume_b_m3=2.5e-3))
    k = pack_ekf(EKFParams(), p, 1e-4, 3.5e-13)
    u1, u2 = 0.02, 0.03
    _, _, f11, f21, f22 = ekf_model(k, x1, x2, u1, u2)
    h1, h2 = 1e-7, 10.0
    d11 = (ekf_model(k, x1 + h1, x2, u1, u2)[0] - ekf_model(k, x1 - h1, x2, u1, u2)[0]) / (2 * h1)
    d21 = (ekf_model(k, x1 + h1, x2, u1, u2)[1] - ekf_model(k, x1 - h1, x2, u1, u2)[1]) / (2 * h1)
    d12 = (ekf_model(k, x1, x2 + h2, u1, u2)[0] - ekf_model(k, x1, x2 - h2, u1, u2)[0]) / (2 * h2)
    d22 = (ekf_model(k, x1, x2 + h2, u1, u2)[1] - ekf_model(k, x1, x2 - h2, u1, u2)[1]) / (2 * h2)
    assert f11 == pytest.approx(d11, rel=1e-9)
    assert d12 == pytest.approx(0.0, abs=1e-12)
    assert f21 == pytest.approx(d21, rel=1e-6)
    assert f22 == pytest.approx(d22, rel=1e-9, abs=1e-12)
