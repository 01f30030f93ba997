r"""The twin's EMA under test as an FMI 2.0 co-simulation slave (``twin fmu export --model ema``):
a DUT model another tool can run, and that the twin itself can take back as ``[dut] fmu``.

Equation page
-------------
The EMA of :mod:`twin.actuators.ema` ([AL] eqs. 12 to 16) with its rotor, screw and cascade
controller inside the FMU, its rod's position the output: per control tick :math:`\Delta t`,
the cascade (the twin's own compiled :func:`~twin.actuators.ema.cascade_current`, fed the
FMU's own ideal position and speed) gives :math:`T = K_t i`; the rotor, loaded through the
screw :math:`C = L/2\pi` by the force :math:`F` the rod takes from the actuator (input, positive
extending), advances as MuJoCo's implicit-damping Euler does:

.. math::
   \omega_{k+1} = \frac{J\omega_k + \Delta t\,(T_k - C F_k)}{J + \Delta t\,B}, \qquad
   \theta_{k+1} = \theta_k + \Delta t\,\omega_{k+1}, \qquad x = C\theta

The rod's own mass stays with the rig (MuJoCo), whose DUT lock constraint makes the rod follow
:math:`x`; the constraint's force is :math:`F` of the next tick (one tick of coupling delay).
Leaves out what the built-in EMA leaves out, and the rig's DUT position sensor: the FMU's
controller sees its own position.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from twin.actuators.ema import EMAParams, cascade_current
from twin.cosim.fmu_slave import TwinSlave
from twin.cosim.fmu_spec import NEEDS

__all__ = ["EMASlave"]


class EMASlave(TwinSlave):
    """The EMA of the FMU's ``resources/ema.json`` (its parameters, control tick)."""

    author = "Iron Bird digital twin"
    license = "Apache-2.0"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        spec = json.loads((Path(self.resources) / "ema.json").read_text())
        self.dtc = float(spec["control_dt_s"])
        p = EMAParams(**spec["params"])
        self.description = (
            f"Iron Bird twin: the EMA under test of scenario {spec['scenario']!r} (motor, ball "
            f"screw, cascade controller), control tick {self.dtc:g} s: a communication step of "
            "any whole number of ticks; position command and the rod's force in, rod position "
            "out. " + NEEDS
        )
        self.default_experiment = DefaultExperiment(0.0, None, self.dtc)
        self.v = {"position_command_m": 0.0, "load_force_n": 0.0, "rod_position_m": 0.0,
                  "rod_velocity_m_s": 0.0, "motor_current_a": 0.0,
                  "motor_speed_rad_s": 0.0}  # fmt: skip
        for name, unit, doc in (
            ("position_command_m", "m", "position command"),
            ("load_force_n", "N", "force the rod takes from the actuator, positive extending"),
        ):
            self.add("real", name, "input", lambda n=name: self.v[n],
                     lambda x, n=name: self.v.__setitem__(n, float(x)), unit, doc)  # fmt: skip
        for name, unit, doc in (
            ("rod_position_m", "m", "rod position from mid-stroke"),
            ("rod_velocity_m_s", "m/s", "rod velocity"),
            ("motor_current_a", "A", "motor current of the last tick"),
            ("motor_speed_rad_s", "rad/s", "motor speed"),
        ):
            self.add("real", name, "output", lambda n=name: self.v[n], None, unit, doc)
        self.p: dict[str, float] = {}
        for f in dataclasses.fields(EMAParams):
            self.p[f.name] = float(getattr(p, f.name))
            self.add("real", f.name, "parameter", lambda n=f.name: self.p[n],
                     lambda x, n=f.name: self.p.__setitem__(n, float(x)), f.metadata["unit"],
                     f"dut.ema.{f.name}: {f.metadata['source']}")  # fmt: skip
        self.theta = self.w = self.integ = 0.0
        self.k = 0

    def exit_initialization_mode(self) -> None:
        EMAParams(**self.p)  # the importer's values pass the twin's own checks

    def do_step(self, current_time: float, step_size: float) -> bool:
        n_real = step_size / self.dtc
        n = round(n_real)
        if n < 1 or abs(n_real - n) > 1e-6 * n:
            self.log(f"communication step {step_size!r} s: must be a whole number of control "
                     f"ticks of {self.dtc!r} s", Fmi2Status.error)  # fmt: skip
            return False
        p, v, dt = self.p, self.v, self.dtc
        lead = p["screw_lead_m"]
        c = lead / (2.0 * math.pi)
        j, b = p["rotor_inertia_kg_m2"], p["viscous_friction_n_m_s"]
        for _ in range(n):
            i, self.integ, _ = cascade_current(
                lead, p["position_gain_1_s"], p["speed_limit_rad_s"], p["speed_gain_a_s_rad"],
                p["speed_integral_a_rad"], p["current_limit_a"], v["position_command_m"],
                c * self.theta, self.w, self.integ, dt,
            )  # fmt: skip
            torque = p["torque_constant_n_m_a"] * i
            self.w = (j * self.w + dt * (torque - c * v["load_force_n"])) / (j + dt * b)
            self.theta += dt * self.w
            v["motor_current_a"] = i
        v["rod_position_m"] = c * self.theta
        v["rod_velocity_m_s"] = c * self.w
        v["motor_speed_rad_s"] = self.w
        return True
