"""What can be written down: the station parts, the rigs made of them, the kinds of experiment.

A **part** is one MJCF station model (``twin/mjcf/<part>/``) with the parameter sections it
consumes and its defaults (applied over the components' own, under the scenario's). A **rig**
is a set of named stations, each a part at a place of the aircraft; a single part is a rig of one
station named after it (``ema_station`` -> ``ema``). A **kind** of experiment says which rigs or
parts it runs on, which rig-level sections it reads, which station sections it does not (the
flight model gives the mission's references) and the defaults it puts on its stations.

Precedence of a station's value, lowest first: the component's default, the part's default, the
kind's default, the scenario's shared section, its ``[stations.<name>]`` section, ``--set``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "CALIBRATED_EMA_MODEL",
    "CALIBRATED_SHA_MODEL",
    "KINDS",
    "PARTS",
    "RIGS",
    "SHA_SIDE_GAIN_1_N",
    "TUNED_FEEDFORWARD",
    "Default",
    "Kind",
    "Part",
    "Rig",
    "RigStation",
    "station_name",
]

#: twin design of the SHA side at the EMA side's margins, 60 deg phase margin
#: (tests/unit/test_linear_design.py)
SHA_SIDE_GAIN_1_N = 1.594e-5

_CAL = ("calibrated: twin calibrate --model {m} --method differential-evolution (seed 0) on the "
        "run of {m}-calibration-steps, RMS position error {rms}; scripts/calibrate_dut_models.py "
        "reproduces it (tests/physics/test_dut_calibration.py)")  # fmt: skip
#: The feed-forward's DUT models as ``twin calibrate`` fitted them on the shipped calibration
#: records ([AL] 6.1): the part defaults of every station on that part (not the plant's values).
CALIBRATED_EMA_MODEL = {
    "rotor_inertia_kg_m2": 0.00216124,
    "viscous_friction_n_m_s": 0.00891954,
    "torque_constant_n_m_a": 0.99028,
}
CALIBRATED_SHA_MODEL = {
    "position_gain_1_m": 191.14,
    "natural_frequency_rad_s": 97.8604,
    "damping_ratio": 0.635458,
    "valve_max": 1.0412,
    "valve_min": -1.00172,
}


def _calibrated(model: str, values: dict[str, float], rms: str) -> dict[str, Default]:
    src = _CAL.format(m=model, rms=rms)
    return {f"feedforward.{model}_model.{k}": Default(v, src) for k, v in values.items()}


#: The feed-forward link's gain and bias as the twin tuned them ([AL] 6.1.3, Figure 20): the
#: feedback command minimised on the slow sine of each side (scripts/feedforward_tuning.py).
TUNED_FEEDFORWARD = {"ema": (1.0006, 0.00150), "sha": (1.0611, 0.00328)}


def _tuned(side: str, fb: str) -> dict[str, Default]:
    gain, bias = TUNED_FEEDFORWARD[side]
    src = (f"tuned: [AL] 6.1.3 / Figure 20 on {side}-ff-tuning from gain 1, bias 0, the feedback "
           f"command minimised (RMS {fb} of the valve command's; twin.analysis.feedforward_study."
           "tune_feedforward, scripts/feedforward_tuning.py)")  # fmt: skip
    return {"feedforward.gain": Default(gain, src), "feedforward.bias": Default(bias, src)}


@dataclass(frozen=True)
class Default:
    """A default value put on a key (dotted, within a station) and where it comes from."""

    value: Any
    source: str


_AIR_LOAD = (
    "mechanics",
    "controller",
    "reference",
    "valve_command",
    "hydraulics.oil",
    "hydraulics.valve",
    "hydraulics.cylinder",
    "hydraulics.supply",
    "hydraulics.bypass",
    "ekf",
    "feedforward",
    "sensors.load_cell",
    "sensors.pressure_a",
    "sensors.pressure_b",
    "safety",
)
_LOADER = (
    "stick",
    "friction",
    "model_stick",
    "loader",
    "loader_safety",
    "pilot",
    "stick_sensors",
    "loader_flight",
)


@dataclass(frozen=True)
class Part:
    """A station part: its MJCF model, its actuator under test, the sections it consumes and
    its defaults."""

    name: str
    doc: str
    dut: str  # "ema", "sha", "none" (air-load stations) or "loader"
    sections: tuple[str, ...]
    defaults: dict[str, Default] = field(default_factory=dict)

    @property
    def is_loader(self) -> bool:
        return self.dut == "loader"


PARTS: dict[str, Part] = {
    p.name: p
    for p in (
        Part(
            "ema_station",
            "EMA-side air-load station of [AL]: the EMA under test and the load cylinder on a 1:1 "
            "hinge arm",
            "ema",
            (
                *_AIR_LOAD,
                "sensors.dut_position",
                "dut",
                "dut.command",
                "dut.ema",
                "feedforward.ema_model",
            ),
            {
                "hydraulics.cylinder.cross_port_relief_pa": Default(
                    165.0e5,
                    "assumed: the rig's passive force limiter, cross-port relief at 165 bar x "
                    "1.94e-3 m^2 = 32.0 kN, 80 % of the DUTs' 40 kN ([AL] 3.2) through the 1:1 "
                    "lever (the margin covers the load cell's ringing on a hard-over: +3 kN, "
                    "tests/physics/test_safety.py)",
                ),
                **_calibrated("ema", CALIBRATED_EMA_MODEL, "26 um"),
                **_tuned("ema", "1.5 %"),
            },
        ),
        Part(
            "sha_station",
            "SHA-side air-load station of [AL]: the SHA under test on a 1:2 hinge arm",
            "sha",
            (
                *_AIR_LOAD,
                "sensors.dut_position",
                "dut",
                "dut.command",
                "dut.sha",
                "dut.sha.valve",
                "dut.sha.cylinder",
                "dut.sha.supply",
                "feedforward.sha_model",
            ),
            {
                "hydraulics.cylinder.piston_area_a_m2": Default(
                    0.001159, "[AL] 3.3: SHA-side load cylinder effective piston area"
                ),
                "hydraulics.cylinder.piston_area_b_m2": Default(
                    0.001159, "[AL] 3.3: SHA-side load cylinder effective piston area"
                ),
                "hydraulics.cylinder.dead_volume_a_m3": Default(
                    8.705e-5,
                    "assumed: total volume at mid-stroke 2.9e-4 m^3 as on the EMA side ([AL] 5.2 "
                    "basic)",
                ),
                "hydraulics.cylinder.dead_volume_b_m3": Default(
                    8.705e-5,
                    "assumed: total volume at mid-stroke 2.9e-4 m^3 as on the EMA side ([AL] 5.2 "
                    "basic)",
                ),
                "controller.proportional_gain_1_n": Default(
                    SHA_SIDE_GAIN_1_N,
                    "twin design at the same margins as the EMA side (60 deg phase margin), "
                    "tests/unit/test_linear_design.py",
                ),
                "hydraulics.cylinder.cross_port_relief_pa": Default(
                    138.0e5,
                    "assumed: the force limiter at 80 % of the DUTs' 40 kN through the 1:2 lever "
                    "(20 kN on the load side): 0.8 x 20 kN / 1.159e-3 m^2 = 138 bar",
                ),
                **_calibrated("sha", CALIBRATED_SHA_MODEL, "34 um"),
                **_tuned("sha", "6.4 %"),
            },
        ),
        Part(
            "load_cylinder",
            "the load cylinder alone, its rod free or against the load cell (no DUT)",
            "none",
            _AIR_LOAD,
        ),
        Part("stick", "the pilot's active stick of the control loader ([CL])", "loader", _LOADER),
    )
}


@dataclass(frozen=True)
class RigStation:
    """A station of a rig: its name (channel group, ``[stations.<name>]``), its part, the
    aircraft surface it moves and the sign of that surface's deflection."""

    name: str
    part: str
    surface: str = ""
    sign: float = 1.0


@dataclass(frozen=True)
class Rig:
    """A rig of several stations in one MJCF model (each attached with the prefix
    ``<name>_``)."""

    name: str
    doc: str
    stations: tuple[RigStation, ...]


RIGS: dict[str, Rig] = {
    "iron_bird": Rig(
        "iron_bird",
        "[AL]'s Iron Bird: inner horizontals and rudder with SHAs, outer horizontals with EMAs",
        (
            RigStation("ihl", "sha_station", "elevator", 1.0),
            RigStation("ihr", "sha_station", "elevator", 1.0),
            RigStation("ohl", "ema_station", "aileron", 1.0),
            RigStation("ohr", "ema_station", "aileron", -1.0),
            RigStation("rud", "sha_station", "rudder", 1.0),
        ),
    )
}


def station_name(part: str) -> str:
    """Name of the one station of a single-part scenario: ``ema_station`` -> ``ema``."""
    return part.removesuffix("_station")


@dataclass(frozen=True)
class Kind:
    """A kind of experiment: where it runs, what it reads beyond the stations' sections."""

    name: str
    doc: str
    rigs: tuple[str, ...] = ()
    parts: tuple[str, ...] = ()
    rig_sections: tuple[str, ...] = ("run", "events")
    not_used: dict[str, str] = field(default_factory=dict)  # station section -> why
    defaults: dict[str, dict[str, Default]] = field(default_factory=dict)  # part -> defaults
    events: str = "air_load"  # the event kinds it takes: "air_load" or "loader"
    settles: bool = False  # the rig settles for flight.settle_s before the run's duration

    def runs_on(self, station: str) -> bool:
        return station in self.rigs or station in self.parts


_STATION_KINDS = ("ema_station", "sha_station", "load_cylinder")
_FLIGHT_GIVES = "the flight model gives the mission's DUT commands and force references"
#: rig sections of the air-load kinds: real-time pacing and packet I/O (twin.cosim) included
_STATION_RIG = ("run", "events", "realtime")

KINDS: dict[str, Kind] = {
    k.name: k
    for k in (
        Kind(
            "locked_step",
            "force steps on a locked (or moving) DUT",
            parts=_STATION_KINDS,
            rig_sections=_STATION_RIG,
        ),
        Kind(
            "open_loop", "open-loop valve commands", parts=_STATION_KINDS, rig_sections=_STATION_RIG
        ),
        Kind(
            "dut_step",
            "DUT position steps under a position-proportional load",
            parts=_STATION_KINDS,
            rig_sections=_STATION_RIG,
        ),
        Kind(
            "dut_sine",
            "DUT position sines under a position-proportional load",
            parts=_STATION_KINDS,
            rig_sections=_STATION_RIG,
        ),
        Kind(
            "mission",
            "JSBSim flies the rig's surfaces; the hinge moments load the DUTs ([AL] 6.4)",
            rigs=("iron_bird",),
            rig_sections=("run", "events", "flight", "manoeuvre", "surfaces", "realtime"),
            settles=True,
            not_used={
                "reference": _FLIGHT_GIVES,
                "dut.command": _FLIGHT_GIVES,
                "valve_command": _FLIGHT_GIVES,
                "dut": "a DUT from an FMU steps one control tick at a time through Python; the "
                "mission steps a flight frame at a time",
            },
            defaults={
                "ema_station": {
                    "mechanics.dut_locked": Default(False, "mission: the DUTs move the surfaces"),
                },
                "sha_station": {
                    "mechanics.dut_locked": Default(False, "mission: the DUTs move the surfaces"),
                    "feedforward.command_delay_s": Default(
                        0.005, "[AL] 6.1: the SHA model's command delayed by 5 ms"
                    ),
                },
            },
        ),
        Kind(
            "stick",
            "the control loader following the c172p's stick ([CL])",
            parts=("stick",),
            events="loader",
        ),
    )
}
