r"""Sensor models: the load cell, the two chamber pressure sensors and the DUT position sensor.

Equation page
-------------
Each sensor measures its true signal :math:`x` through

.. math:: y = Q_r\big(\mathrm{LP}_{f_b}(x + o + n)\big)

with offset :math:`o`, seeded Gaussian white noise :math:`n` of standard deviation
:math:`\sigma` sampled at the control rate (band-limited by the sensor's own first-order
low-pass of bandwidth :math:`f_b`, discretised exactly: :math:`y_{k+1} = y_k + (1 - e^{-2\pi f_b
\Delta t})(u_k - y_k)`) and quantisation :math:`Q_r` to the resolution :math:`r` (0 = none).
The noise comes from one ``numpy.random.Generator`` seeded by the scenario's ``run.seed``: the
same seed gives the same noise, bit for bit.

Where they sit: the load cell in the rod (its amplifier's bandwidth); the pressure sensors
near the extra volumes ([AL] 6.2: "two pressure sensors are installed in the vicinity of the
containers"), i.e. on the container node when the extra volumes are containers, on the chamber
otherwise; the DUT position sensor on the DUT rod.

Leaves out: sensor nonlinearity, drift, temperature.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.sensors.layouts import SENSOR_FIELDS
from twin.sensors.slots import N_SEN, N_SENF, SENF_ALPHA, SENF_OFF, SENF_RES, SENF_STD

__all__ = [
    "LoadCellSensorParams",
    "PositionSensorParams",
    "PressureSensorParams",
    "SensorSet",
    "StickSensorParams",
    "pack_sensors",
    "sense",
]

# sensor order in the packed rows and the noise array
# per-sensor packed fields


@dataclass(frozen=True)
class LoadCellSensorParams(ParamSet):
    """Strain-gauge load cell with its amplifier."""

    bandwidth_hz: float = param(2000.0, "Hz", "assumed: load-cell amplifier", gt=0.0)
    noise_std_n: float = param(0.0, "N", "assumed: 0 = ideal; a rig amplifier ~10 N", ge=0.0)
    resolution_n: float = param(0.0, "N", "assumed: 16-bit over +-100 kN = 3 N; 0 = none", ge=0.0)
    offset_n: float = param(0.0, "N", "assumed: zero offset", le=1e5, ge=-1e5)


@dataclass(frozen=True)
class PressureSensorParams(ParamSet):
    """Pressure transducer on one chamber (or its container)."""

    bandwidth_hz: float = param(1000.0, "Hz", "assumed: piezoresistive transducer", gt=0.0)
    noise_std_pa: float = param(0.0, "Pa", "assumed: 0 = ideal; ~0.1 bar on a rig", ge=0.0)
    resolution_pa: float = param(0.0, "Pa", "assumed: 0 = none", ge=0.0)
    offset_pa: float = param(0.0, "Pa", "assumed", le=1e7, ge=-1e7)


@dataclass(frozen=True)
class PositionSensorParams(ParamSet):
    """Position sensor of the DUT rod (LVDT or encoder)."""

    bandwidth_hz: float = param(500.0, "Hz", "assumed: LVDT demodulator", gt=0.0)
    noise_std_m: float = param(0.0, "m", "assumed: 0 = ideal; ~2 um on a rig", ge=0.0)
    resolution_m: float = param(0.0, "m", "assumed: 0 = none", ge=0.0)
    offset_m: float = param(0.0, "m", "assumed", le=0.01, ge=-0.01)


@dataclass(frozen=True)
class SensorSet:
    """The sensors of one station."""

    load_cell: LoadCellSensorParams = field(default_factory=LoadCellSensorParams)
    pressure_a: PressureSensorParams = field(default_factory=PressureSensorParams)
    pressure_b: PressureSensorParams = field(default_factory=PressureSensorParams)
    dut_position: PositionSensorParams = field(default_factory=PositionSensorParams)


def pack_sensors(s: SensorSet, dt_s: float) -> np.ndarray:
    """Rows (N_SEN, N_SENF): low-pass factor, noise std, resolution, offset."""
    out = np.zeros((N_SEN, N_SENF))
    rows = [
        (s.load_cell.bandwidth_hz, s.load_cell.noise_std_n, s.load_cell.resolution_n,
         s.load_cell.offset_n),
        (s.pressure_a.bandwidth_hz, s.pressure_a.noise_std_pa, s.pressure_a.resolution_pa,
         s.pressure_a.offset_pa),
        (s.pressure_b.bandwidth_hz, s.pressure_b.noise_std_pa, s.pressure_b.resolution_pa,
         s.pressure_b.offset_pa),
        (s.dut_position.bandwidth_hz, s.dut_position.noise_std_m, s.dut_position.resolution_m,
         s.dut_position.offset_m),
    ]  # fmt: skip
    for i, (bw, std, res, off) in enumerate(rows):
        ctx = SimpleNamespace(alpha=1.0 - math.exp(-2.0 * math.pi * bw * dt_s), std=std, res=res,
                              off=off)  # fmt: skip
        SENSOR_FIELDS.pack(ctx, out=out[i])
    return out


@njit
def sense(sp, state, i, true_value, noise_unit) -> float:
    """Sensor ``i``'s output for ``true_value`` with a unit-variance noise sample."""
    u = true_value + sp[i, SENF_OFF] + sp[i, SENF_STD] * noise_unit
    state[i] += sp[i, SENF_ALPHA] * (u - state[i])
    res = sp[i, SENF_RES]
    if res > 0.0:
        return math.floor(state[i] / res + 0.5) * res
    return state[i]


@dataclass(frozen=True)
class StickSensorParams(ParamSet):
    """Grip force sensor (strain-gauge half bridge + amplifier) and LVDT."""

    force_bandwidth_hz: float = param(200.0, "Hz", "assumed: bridge amplifier low-pass", gt=0.0)
    force_noise_std_n: float = param(0.0, "N", "scenario: band-limited white noise", ge=0.0)
    lvdt_bandwidth_hz: float = param(500.0, "Hz", "assumed: LVDT demodulator", gt=0.0)
    lvdt_noise_std_rad: float = param(0.0, "rad", "scenario: band-limited white noise", ge=0.0)
