"""An air-load station as an FMI 2.0 co-simulation slave (the model of ``twin fmu export``).

The FMU carries its scenario, resolved at export (``resources/scenario.json``: the file's keys
with what it extends, and the ``--set`` overrides). At the end of initialisation the slave
builds the station's experiment with the parameters the importer set, and every ``doStep``
runs the compiled loop for the communication step, any whole number of physics steps.

Inputs are **added** to the scenario's own references (export with ``reference.force_n =
[0.0]`` to leave the force reference to the importer alone); the load gain of a
position-proportional load replaces ``reference.force_per_dut_position_n_m``; E-stop and reset
act on their rising edges. They are held over the step. Outputs are what the rig's real-time
target holds at the end of the step (:data:`twin.experiments.station.LIVE_OUTPUTS`): the sensor
outputs, valve command and force reference of the step's last control tick and the supervisor's
latched trip cause, the same values as the logged channels of that tick.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from twin.config import scenario_from_dict
from twin.config.keys import scenario_keys
from twin.core.errors import ScenarioError, TwinError
from twin.cosim.fmu_slave import TwinSlave
from twin.cosim.fmu_spec import NEEDS, check_exportable
from twin.experiments import create_experiment
from twin.experiments.station import LIVE_OUTPUTS
from twin.safety.supervisor import CAUSES
from twin.sensors.slots import SEN_LC, SEN_PA, SEN_PB, SEN_X

__all__ = ["TUNABLE_KEYS", "StationSlave", "tunable_keys"]
#: scenario keys offered as FMU parameters (those the scenario uses: :func:`tunable_keys`)
TUNABLE_KEYS = (
    "controller.proportional_gain_1_n",
    "controller.mix_corner_hz",
    "feedforward.gain",
    "feedforward.bias",
    "hydraulics.cylinder.dead_volume_a_m3",
    "hydraulics.cylinder.dead_volume_b_m3",
    "hydraulics.cylinder.extra_volume_a_m3",
    "hydraulics.cylinder.extra_volume_b_m3",
    "hydraulics.oil.bulk_modulus_pa",
    "hydraulics.supply.supply_pressure_pa",
    "sensors.load_cell.noise_std_n",
    "sensors.pressure_a.noise_std_pa",
    "sensors.pressure_b.noise_std_pa",
    "sensors.dut_position.noise_std_m",
    "dut.ema.position_gain_1_s",
    "dut.ema.speed_gain_a_s_rad",
    "dut.ema.speed_integral_a_rad",
    "run.seed",
)
_CHUNK = 2000  # physics steps per call of the compiled loop (bounds the log buffer)


def tunable_keys(tree: dict[str, Any], overrides: dict[str, Any]) -> dict[str, tuple[Any, str]]:
    """Of :data:`TUNABLE_KEYS`, those the scenario uses (setting them is accepted): key ->
    (value, unit)."""
    sc = scenario_from_dict(tree, overrides=overrides)
    keys = scenario_keys(sc, per_station=False)
    out = {}
    for key in TUNABLE_KEYS:
        if key not in keys:
            continue
        info = keys[key]
        try:
            scenario_from_dict(tree, overrides={**overrides, key: info.value})
        except ScenarioError:
            continue  # idle in this scenario (the feed-forward off, another feedback, ...)
        out[key] = (info.value, info.unit)
    return out


def _same(value: Any, start: Any) -> bool:
    """A value the importer set equals the start value it was given (written at 17 digits)."""
    if isinstance(start, float):
        return float(value) == start
    return value == start


class StationSlave(TwinSlave):
    """The air-load station of the FMU's ``resources/scenario.json`` (see the module)."""

    author = "Iron Bird digital twin"
    license = "Apache-2.0"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        spec = json.loads((Path(self.resources) / "scenario.json").read_text())
        self.tree, self.base = spec["tree"], spec["overrides"]
        sc = scenario_from_dict(self.tree, source=spec["source"], overrides=self.base)
        check_exportable(sc)
        self.sc0 = sc
        st = sc.stations[0]
        self.description = (
            f"Iron Bird twin: air-load station {st.name!r} ({st.part}) of scenario {sc.name!r}, "
            f"physics step {sc.run.physics_dt_s:g} s, control tick {sc.run.control_dt_s:g} s: "
            "a communication step of any whole number of physics steps. " + NEEDS
        )
        self.default_experiment = DefaultExperiment(0.0, sc.run.duration_s, sc.run.control_dt_s)
        self.inputs: dict[str, Any] = {}
        self.outputs: dict[str, Any] = {}
        force_mode = st.controller.mode == "force"
        moving = st.part != "load_cylinder" and not st.mechanics.dut_locked
        if not force_mode:
            self._input("valve_command_reference", "1", "added to the open-loop valve command")
        elif st.reference.type == "dut_position":
            self.inputs["load_gain_n_m"] = st.reference.force_per_dut_position_n_m
            self.add("real", "load_gain_n_m", "input", lambda: self.inputs["load_gain_n_m"],
                     lambda v: self.inputs.__setitem__("load_gain_n_m", v), "N/m",
                     "DUT-side load per DUT position, replacing the scenario's "
                     "reference.force_per_dut_position_n_m")  # fmt: skip
        else:
            self._input("force_reference_n", "N", "added to the scenario's force reference")
        if moving:
            self._input("dut_position_command_m", "m", "added to the DUT position command")
        for name, doc in (
            ("estop", "E-stop: trips the supervisor on its rising edge"),
            ("reset", "re-arms a tripped station on its rising edge"),
        ):
            self.inputs[name] = False
            self.add("boolean", name, "input", lambda n=name: self.inputs[n],
                     lambda v, n=name: self.inputs.__setitem__(n, bool(v)), "", doc)  # fmt: skip
        causes = ", ".join(f"{i} {c}" for i, c in enumerate(CAUSES))
        for name, unit, doc, _ in LIVE_OUTPUTS:
            if name == "dut_position_m" and st.part == "load_cylinder":
                continue
            self.outputs[name] = 0 if name == "supervisor_state" else 0.0
            kind = "integer" if name == "supervisor_state" else "real"
            self.add(
                kind,
                name,
                "output",
                lambda n=name: self.outputs[n],
                None,
                unit,
                doc + (f": {causes}" if kind == "integer" else " (last control tick)"),
            )
        self.params: dict[str, Any] = {}
        self.starts: dict[str, Any] = {}
        for key, (value, unit) in tunable_keys(self.tree, self.base).items():
            self.params[key] = self.starts[key] = value
            kind = "integer" if isinstance(value, int) else "real"
            self.add(kind, key, "parameter", lambda k=key: self.params[k],
                     lambda v, k=key: self.params.__setitem__(k, v), unit,
                     f"scenario key {key}")  # fmt: skip
        self.exp: Any = None
        self._edges = {"estop": False, "reset": False}

    def _input(self, name: str, unit: str, doc: str) -> None:
        self.inputs[name] = 0.0
        self.add("real", name, "input", lambda: self.inputs[name],
                 lambda v: self.inputs.__setitem__(name, float(v)), unit, doc)  # fmt: skip

    # -- FMI -----------------------------------------------------------------------------------
    def exit_initialization_mode(self) -> None:
        over = dict(self.base)
        for key, value in self.params.items():
            if not _same(value, self.starts[key]):
                over[key] = value
        try:
            sc = scenario_from_dict(self.tree, source="fmu", overrides=over)
            self.exp = exp = create_experiment(sc)
        except TwinError as e:
            self.log(str(e), Fmi2Status.error)
            raise
        self.dt = exp.dt
        self._buf = np.zeros((_CHUNK // exp.log_every + 2, len(exp.columns())))
        self._q = np.zeros((0, exp.model.nq))
        exp.prepare(self._buf)
        sens = exp.pk.sens[0]  # the sensors' state at t = 0: their outputs before a first tick
        for name, slot in (("load_cell_force_n", SEN_LC), ("dut_position_m", SEN_X),
                           ("pressure_a_pa", SEN_PA), ("pressure_b_pa", SEN_PB)):  # fmt: skip
            if name in self.outputs:
                self.outputs[name] = float(sens[slot])

    def _apply_inputs(self) -> None:
        exp, inp = self.exp, self.inputs
        force = inp.get("force_reference_n", inp.get("valve_command_reference"))
        gain = inp.get("load_gain_n_m")
        exp.set_external(0, force=force, dut_command=inp.get("dut_position_command_m"),
                         load_gain_n_m=gain)  # fmt: skip
        for name in ("estop", "reset"):
            if inp[name] and not self._edges[name]:
                exp.inject_event(name)
            self._edges[name] = inp[name]

    def do_step(self, current_time: float, step_size: float) -> bool:
        exp = self.exp
        n_real = step_size / self.dt
        n = round(n_real)
        if n < 1 or abs(n_real - n) > 1e-6 * n:
            self.log(f"communication step {step_size!r} s: must be a whole number of physics "
                     f"steps of {self.dt!r} s", Fmi2Status.error)  # fmt: skip
            return False
        if abs(current_time - exp.k * self.dt) > 1e-6 * self.dt + 1e-12 * current_time:
            self.log(f"doStep at t = {current_time!r} s: the station is at "
                     f"{exp.k * self.dt!r} s", Fmi2Status.error)  # fmt: skip
            return False
        self._apply_inputs()
        left = n
        while left > 0:
            m = min(left, _CHUNK)
            r = exp.advance_chunk(m, self._buf, self._q)
            exp.k += r.done
            left -= r.done
            if r.code != 0:
                self.log(exp.divergence(r, exp.k * self.dt), Fmi2Status.error)
                return False
        vals = exp.live_outputs(0)
        for (name, *_), v in zip(LIVE_OUTPUTS, vals, strict=True):
            if name in self.outputs:
                self.outputs[name] = int(v) if name == "supervisor_state" else v
        return True
