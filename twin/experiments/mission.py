"""The Iron Bird mission: JSBSim commands the five rig surfaces, the actuators under test move
them, the hinge moments of the measured positions load them ([AL] 2, 6.4; SPEC 1, 2.7 item 6).

Loop, once per flight frame (``flight.rate_hz``, a whole number of physics steps):
  1. the rig's measured DUT positions become surface deflections (through each DUT's arm) and
     JSBSim's surface positions (elevator = mean of the inner horizontals, aileron = half the
     difference of the outer horizontals, rudder);
  2. the pilot's manoeuvre inputs at the frame's time go to JSBSim, which steps one frame;
  3. its FCS outputs become the DUTs' position commands; the hinge moments at the measured
     deflections and JSBSim's dynamic pressure and local angles of attack become the load
     cylinders' force references ([AL] eq. 28), held over the frame.
The commands and references ramp linearly from one frame's value to the next over the frame
(a first-order hold, one frame of delay), as an HIL interface would. Before the flight starts
the rig settles for ``flight.settle_s`` on the trim commands and
loads with the aircraft frozen (the DUTs start at zero, the trim is not).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco
import numpy as np

from twin.core.errors import ScenarioError
from twin.engine.build import build_station, stack_stations, station_events
from twin.engine.run import Simulation
from twin.engine.slots import N_CH
from twin.flight.aircraft import JSBSimAircraft
from twin.flight.hinge_moments import hinge_moment, load_reference
from twin.mjcf import load_model
from twin.sensors.slots import M_X

__all__ = ["RIG_STATIONS", "MissionSimulation"]

#: (prefix, station part, F-16 surface, sign of the deflection) of the five rig stations
RIG_STATIONS = (
    ("ihl", "sha_station", "elevator", 1.0),
    ("ihr", "sha_station", "elevator", 1.0),
    ("ohl", "ema_station", "aileron", 1.0),
    ("ohr", "ema_station", "aileron", -1.0),
    ("rud", "sha_station", "rudder", 1.0),
)


_FLIGHT_COLUMNS = (
    ("flight_time", "s", "flight time (0 at the end of the rig's settling)"),
    ("qbar", "Pa", "dynamic pressure"),
    ("alpha", "rad", "angle of attack"),
    ("beta", "rad", "sideslip angle"),
    ("mach", "1", "Mach number"),
    ("altitude", "m", "altitude above sea level"),
    ("phi", "rad", "roll angle"),
    ("theta", "rad", "pitch angle"),
    ("p", "rad/s", "roll rate"),
    ("q", "rad/s", "pitch rate"),
    ("r", "rad/s", "yaw rate"),
    ("pilot_elevator", "1", "pitch stick input"),
    ("pilot_aileron", "1", "roll stick input"),
    ("cmd_elevator", "rad", "FCS elevator command"),
    ("cmd_aileron", "rad", "FCS aileron command"),
    ("cmd_rudder", "rad", "FCS rudder command"),
    ("meas_elevator", "rad", "elevator from the rig's measured positions"),
    ("meas_aileron", "rad", "aileron from the rig's measured positions"),
    ("meas_rudder", "rad", "rudder from the rig's measured positions"),
)


def mission_station_scenarios(sc: Any) -> list[tuple[str, Any]]:
    """One validated single-station scenario per rig station (station defaults under the
    mission's shared sections)."""
    from twin.config.scenario import scenario_from_dict

    base = sc.to_dict()
    out = []
    for prefix, part, _, _ in RIG_STATIONS:
        d: dict[str, Any] = {
            "name": f"{sc.name}:{prefix}",
            "description": sc.description,
            "station": part,
            "kind": "dut_step",
            "run": base["run"],
            "mechanics": {**base["mechanics"], "dut_locked": False},
            "feedforward": {
                k: v for k, v in base["feedforward"].items() if k not in ("ema_model", "sha_model")
            },
            "sensors": base["sensors"],
            "ekf": base["ekf"],
            "safety": base["safety"],
            "dut": {"ema": base["dut"]["ema"]},
        }
        if part == "sha_station":
            sha = base["dut"]["sha"]
            d["dut"]["sha"] = {k: v for k, v in sha.items() if k in ("position_gain_1_m",
                                                                     "command_limit")}  # fmt: skip
        if part == "sha_station":
            d["feedforward"]["command_delay_s"] = sc.feedforward.command_delay_s or 0.005
        out.append((prefix, scenario_from_dict(d, source=sc.source)))
    return out


def build_rig(sim: Any) -> None:
    """Set up a mission Simulation: the five stations, the aircraft, the hinge models."""
    sc = sim.scenario
    fl = sc.flight
    steps = 1.0 / (fl.rate_hz * sim.dt)
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise ScenarioError(
            f"flight.rate_hz = {fl.rate_hz!r} Hz: must divide the physics rate 1/physics_dt_s"
        )
    sim.frame_steps = round(steps)
    m = sim.model = load_model("iron_bird")
    m.opt.timestep = sim.dt
    sim.data = mujoco.MjData(m)
    sim.station_scenarios = mission_station_scenarios(sc)
    layouts, rows = [], []
    for prefix, ssc in sim.station_scenarios:
        lay, r = build_station(ssc, m, sim.data, prefix=prefix + "_")
        layouts.append(dataclasses.replace(lay, name=prefix))
        rows.append(r)
    sim.layouts = layouts
    sim.station_names = tuple(lay.name for lay in layouts)
    sim.pk = stack_stations(
        rows,
        station_events(sc, sim.station_names, [ssc.hydraulics for _, ssc in sim.station_scenarios]),
    )
    # DUT arms (surface deflection = DUT position / arm, small angles)
    sim.dut_arm = np.array([_dut_arm(m, sim.data, p + "_") for p, *_ in RIG_STATIONS])
    sim.aircraft = JSBSimAircraft(fl.altitude_m, fl.mach, fl.rate_hz)
    sim.surfaces = sc.surfaces
    sim.flight_row = np.zeros(len(_FLIGHT_COLUMNS))
    sim.settle_steps = round(fl.settle_s / sim.dt)
    sim.engaged = False
    state = sim.aircraft.step_frozen_state()
    sim.last_state = state
    sim.current_ref = np.zeros((len(RIG_STATIONS), 2))
    sim.load_ratio = np.array([lay.force_ratio for lay in layouts])
    sim.dut_positions = np.zeros(len(RIG_STATIONS))
    sim.clipped = np.zeros(len(RIG_STATIONS), dtype=int)
    _commands_and_loads(sim, state, trim=True)
    sim.previous_ref = sim.current_ref.copy()


def _dut_arm(m, d, prefix: str) -> float:
    mujoco.mj_forward(m, d)
    h = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, prefix + "hinge_axis")]
    pin = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, prefix + "arm_dut_pin")]
    return float(np.linalg.norm(pin - h))


def _commands_and_loads(sim, state, trim: bool = False) -> None:
    """DUT position commands and load references of every station from a flight state."""
    fl = sim.scenario.flight
    for i, (_, _, surf, sign) in enumerate(RIG_STATIONS):
        delta_cmd = sign * (sim.aircraft.trim[surf] if trim else state.commands_rad[surf])
        lim = fl.deflection_limit_rad
        if abs(delta_cmd) > lim:
            sim.clipped[i] += 1
        x_cmd = float(np.clip(delta_cmd, -lim, lim) * sim.dut_arm[i])
        delta_meas = sim.dut_positions[i] / sim.dut_arm[i]
        sp = sim.surfaces[surf]
        m_h = hinge_moment(sp, state.qbar_pa, state.alpha_rad, state.beta_rad, delta_meas)
        sim.current_ref[i, 0] = load_reference(m_h, sp, fl.dut_max_load_n, sim.load_ratio[i])
        sim.current_ref[i, 1] = x_cmd


def mission_references(sim, t: np.ndarray) -> np.ndarray:
    """Flight-model exchange for the coming frame; its references held over the frame."""
    sim.dut_positions = sim.pk.meas[:, M_X].copy()  # measured DUT positions
    k = sim.k
    if k >= sim.settle_steps:
        ac = sim.aircraft
        deflection = {
            "elevator": 0.5 * (sim.dut_positions[0] / sim.dut_arm[0]
                               + sim.dut_positions[1] / sim.dut_arm[1]),
            "aileron": 0.5 * (sim.dut_positions[2] / sim.dut_arm[2]
                              - sim.dut_positions[3] / sim.dut_arm[3]),
            "rudder": sim.dut_positions[4] / sim.dut_arm[4],
        }  # fmt: skip
        if not sim.engaged:
            ac.engage_rig(deflection)
            sim.engaged = True
        ac.set_measured(deflection)
        tf = (k - sim.settle_steps) * sim.dt
        man = sim.scenario.manoeuvre
        pe = float(np.interp(tf, man.times_s, man.elevator))
        pa = float(np.interp(tf, man.times_s, man.aileron))
        pr = float(np.interp(tf, man.times_s, man.rudder))
        ac.pilot(pe, pa, pr)
        state = ac.step()
        sim.last_state = state
        _commands_and_loads(sim, state)
        row = [tf, state.qbar_pa, state.alpha_rad, state.beta_rad, state.mach, state.altitude_m,
               state.phi_rad, state.theta_rad, state.p_rad_s, state.q_rad_s, state.r_rad_s,
               pe, pa, state.commands_rad["elevator"], state.commands_rad["aileron"],
               state.commands_rad["rudder"], deflection["elevator"], deflection["aileron"],
               deflection["rudder"]]  # fmt: skip
        sim.flight_row[:] = row
    else:
        st = sim.last_state
        sim.flight_row[:] = [-(sim.settle_steps - k) * sim.dt, st.qbar_pa, st.alpha_rad,
                             st.beta_rad, st.mach, st.altitude_m, st.phi_rad, st.theta_rad,
                             st.p_rad_s, st.q_rad_s, st.r_rad_s, 0.0, 0.0,
                             *[sim.aircraft.trim[s] for s in ("elevator", "aileron", "rudder")],
                             0.0, 0.0, 0.0]  # fmt: skip
    n = len(t)
    ref = np.zeros((n, len(RIG_STATIONS), 6))
    # ramp from the previous frame's values to this frame's over the frame (first-order hold,
    # one frame of delay) so that the 125 Hz staircase does not jerk the actuators
    w = (np.arange(1, n + 1) / n)[:, None]
    for c in (0, 1):
        ref[:, :, c] = sim.previous_ref[:, c] + w * (sim.current_ref[:, c] - sim.previous_ref[:, c])
    sim.previous_ref = sim.current_ref.copy()
    ref[:, :, 2:6] = sim.rng.standard_normal((n, len(RIG_STATIONS), 4))
    return ref


def flight_columns():
    return [("flight", n, u, d) for n, u, d in _FLIGHT_COLUMNS]


def fill_flight_columns(sim, rows: np.ndarray) -> None:
    c0 = 1 + N_CH * len(sim.station_names)
    rows[:, c0 : c0 + len(_FLIGHT_COLUMNS)] = sim.flight_row


class MissionSimulation(Simulation):
    """The full rig with the flight model in the loop (``kind = "mission"``)."""

    def __init__(self, scenario: Any) -> None:
        self.scenario = sc = scenario
        run = sc.run
        self.dt = run.physics_dt_s
        self.ctrl_every = round(run.control_dt_s / run.physics_dt_s)
        self.log_every = round(1.0 / (run.log_rate_hz * run.physics_dt_s))
        self.k = 0
        self.n_total = round((run.duration_s + sc.flight.settle_s) / self.dt)
        self.rng = np.random.default_rng(run.seed)
        build_rig(self)

    def chunk_steps(self) -> int:
        return self.frame_steps

    def references(self, t: np.ndarray) -> np.ndarray:
        return mission_references(self, t)

    def extra_columns(self):
        return flight_columns()

    def after_chunk(self, rows: np.ndarray) -> None:
        fill_flight_columns(self, rows)

    def run_metrics(self) -> dict[str, Any]:
        # flight frames whose surface command exceeded flight.deflection_limit_rad, per station
        return {
            "clipped_command_frames": dict(
                zip(self.station_names, self.clipped.tolist(), strict=True)
            )
        }
