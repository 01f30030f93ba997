"""The compiled EKF of the force loop against filterpy's ExtendedKalmanFilter (issue 5): same
equations, same input sequence, same estimates to 1e-9."""

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter

from twin.controllers.filters import (
    EKFParams,
    ekf_initial_state,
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

    def jacobian(self, u):
        k = self.k
        x1, x2 = float(self.x[0, 0]), float(self.x[1, 0])
        drop, area = self._drop_area(x1, x2)
        c = k[EKF_TS] * k[EKF_C4BV]
        f21 = c * k[EKF_CQ] * (k[EKF_A2] + 2 * k[EKF_A1] * abs(x1)) * np.sqrt(drop / k[EKF_RHO])
        f22 = 1 - c * (k[EKF_CQ] * abs(area) / (2 * np.sqrt(k[EKF_RHO] * drop)) + k[EKF_KL])
        return np.array([[1 - k[EKF_TS] / k[EKF_TAU], 0.0], [f21, f22]])

    def predict_x(self, u=0):
        k = self.k
        x1, x2 = float(self.x[0, 0]), float(self.x[1, 0])
        drop, area = self._drop_area(x1, x2)
        c = k[EKF_TS] * k[EKF_C4BV]
        n1 = x1 * (1 - k[EKF_TS] / k[EKF_TAU]) + k[EKF_TS] / k[EKF_TAU] * u[0]
        n2 = x2 + c * (
            k[EKF_CQ] * area * np.sqrt(drop / k[EKF_RHO]) - k[EKF_KL] * x2 - k[EKF_AP] * u[1]
        )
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
    for i in range(n):
        ref.F = ref.jacobian((u1[i], u2[i]))
        ref.predict(u=(u1[i], u2[i]))
        ref.update(np.array([z[i]]), lambda x: np.array([[0.0, 1.0]]), lambda x: x[1:2])
        ekf_step(k, s, u1[i], u2[i], z[i])
        assert s[EKFS_X1] == pytest.approx(ref.x[0, 0], rel=1e-9, abs=1e-12)
        assert s[EKFS_X2] == pytest.approx(ref.x[1, 0], rel=1e-9, abs=1e-3)
        assert s[EKFS_P22] == pytest.approx(ref.P[1, 1], rel=1e-9)


def test_opening_curve_reproduces_the_rated_flow():
    from twin.hydraulics.params import ServoValveParams

    p = CircuitParams(valve=ServoValveParams.ideal())
    a1, a2 = fit_opening_curve(p, 0.7)
    q = 0.7 * (a2 + a1) * np.sqrt(70e5 / p.oil.density_kg_m3)
    assert q == pytest.approx(38 / 60000, rel=1e-3)
