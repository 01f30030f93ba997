"""Sensor models: bandwidth, band-limited noise level, quantisation, offset."""

import math

import numpy as np
import pytest

from twin.sensors.models import LoadCellSensorParams, SensorSet, pack_sensors, sense
from twin.sensors.slots import SEN_LC

DT = 1e-4


def _run(params, true, noise):
    sp = pack_sensors(SensorSet(load_cell=params), DT)
    state = np.zeros(4)
    return np.array([sense(sp, state, SEN_LC, x, n) for x, n in zip(true, noise, strict=True)])


def test_first_order_bandwidth():
    bw = 500.0
    y = _run(LoadCellSensorParams(bandwidth_hz=bw), np.ones(200), np.zeros(200))
    tau = 1 / (2 * math.pi * bw)
    k63 = np.flatnonzero(y >= 1 - math.exp(-1))[0]
    assert k63 * DT == pytest.approx(tau, abs=DT)


def test_band_limited_noise_level():
    """White noise of std sigma through the exact first-order filter: output variance
    sigma^2 alpha / (2 - alpha)."""
    sigma, bw = 20.0, 2000.0
    rng = np.random.default_rng(0)
    n = 200_000
    y = _run(LoadCellSensorParams(bandwidth_hz=bw, noise_std_n=sigma), np.zeros(n),
             rng.standard_normal(n))  # fmt: skip
    alpha = 1 - math.exp(-2 * math.pi * bw * DT)
    assert np.std(y[1000:]) == pytest.approx(sigma * math.sqrt(alpha / (2 - alpha)), rel=0.02)


def test_quantisation_and_offset():
    y = _run(LoadCellSensorParams(bandwidth_hz=1e6, resolution_n=5.0, offset_n=12.0),
             np.full(50, 101.0), np.zeros(50))  # fmt: skip
    assert y[-1] == 115.0  # 101 + 12 = 113 -> nearest multiple of 5
    assert np.all(np.mod(y, 5.0) == 0.0)
