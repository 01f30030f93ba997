"""The pilot control loader ([CL], SPEC 3): the active stick in MuJoCo, the dynamic-inversion
controller at 10 kHz, the model stick coupled to JSBSim's ``c172p`` elevator (``kind =
"stick"``).

The compiled loop (:func:`twin.engine.stick_kernel.stick_ticks`) runs one flight frame (125 Hz)
at a time; between frames the model stick's elevator goes to JSBSim, which steps and returns the
dynamic pressure and angle of attack the hinge moment needs (held over the frame).
"""

from __future__ import annotations

import math
import tempfile
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from twin.config.inputs import PilotForceParams
from twin.config.scenario import Scenario
from twin.controllers.loader import (
    MODEL_STICK_TRAVEL_RAD,
    TABLE_N,
    DIControllerParams,
    pack_loader,
)
from twin.controllers.slots import DI_KTN, DIS_TD
from twin.core.errors import TwinError
from twin.engine.consistency import stick_report
from twin.engine.experiment import ChunkResult, Experiment
from twin.engine.layouts import STICK_IDS, STICK_SENSORS
from twin.engine.mujoco_step import mj_step_pointer
from twin.engine.slots import (
    N_SB,
    N_SFL,
    N_SLS,
    SCH_THETA,
    SFL_ALPHA,
    SFL_ELEVATOR,
    SFL_QBAR,
    SFL_THETA,
    STICK_CHANNELS,
)
from twin.engine.stick_kernel import stick_ticks
from twin.experiments import metrics
from twin.flight.light_aircraft import LightAircraft
from twin.mjcf import load_model
from twin.safety.loader_events import pack_loader_events
from twin.safety.loader_supervisor import (
    LOADER_CAUSES,
    LOADER_SENSORS,
    MAX_LOG,
    pack_loader_safety,
)
from twin.safety.slots import (
    EVC_NLOG,
    LOG_TRIP,
    LTL_ANGLE,
    LTL_CAUSE,
    LTL_FORCE,
    LTL_KIND,
    LTL_LIMIT,
    LTL_SENSOR,
    LTL_TICK,
    LTL_VALUE,
    N_EVC,
    N_LF,
    N_LTL,
    N_LV,
)

__all__ = ["STICK_STOP_RAD", "StickExperiment", "identify_friction_table"]

STICK_STOP_RAD = MODEL_STICK_TRAVEL_RAD  # twin/mjcf/stick/stick.xml: stick_pitch range


class StickExperiment(Experiment):
    """One run of a ``kind = "stick"`` scenario.

    Parameters
    ----------
    scenario : Scenario
    friction_table : ndarray (2, TABLE_N), optional
        Friction look-up table (speeds, torques); identified by an open-loop run
        (:func:`identify_friction_table`) when the scenario compensates by table and none is
        given.
    """

    trip_station = "stick"

    def __init__(self, scenario: Scenario, friction_table: np.ndarray | None = None) -> None:
        self.scenario = sc = scenario
        st = self.station = sc.stations[0]
        self.station_names = (st.name,)
        self.dt = sc.run.physics_dt_s
        self.log_every = round(1.0 / (sc.run.log_rate_hz * self.dt))
        self.k = 0
        m = self.model = load_model(sc.station)
        m.opt.timestep = self.dt
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "stick_pitch")
        self.dof = int(m.jnt_dofadr[j])
        stick, fric = st.stick, st.friction
        m.dof_armature[self.dof] = stick.motor_inertia_kg_m2 * stick.gear_ratio**2
        m.dof_damping[self.dof] = stick.damping_n_m_s_rad + fric.viscous_n_m_s_rad
        m.dof_frictionloss[self.dof] = fric.coulomb_n_m
        self.data = d = mujoco.MjData(m)
        # MuJoCo 4.0.1 caches a configuration-independent mass matrix at compile time: a
        # run-time armature needs mj_setConst to take effect (measured: ignored otherwise)
        mujoco.mj_setConst(m, d)
        mujoco.mj_forward(m, d)
        self.j_plant = float(m.dof_M0[self.dof])
        self.ids = STICK_IDS.pack(SimpleNamespace(
            qpos=m.jnt_qposadr[j], dof=self.dof,
            motor=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "stick_motor"),
            pilot=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "pilot_force"),
        ))  # fmt: skip
        self.row = pack_loader(stick, st.model_stick, st.loader, fric, self.j_plant, self.dt)
        self.st = np.zeros(N_SLS)
        s = st.stick_sensors
        self.sen = STICK_SENSORS.pack(SimpleNamespace(
            s=s, f_alpha=1 - math.exp(-2 * math.pi * s.force_bandwidth_hz * self.dt),
            x_alpha=1 - math.exp(-2 * math.pi * s.lvdt_bandwidth_hz * self.dt),
        ))  # fmt: skip
        if friction_table is None:
            friction_table = (identify_friction_table(sc) if st.loader.friction_compensation
                              == "table" else np.zeros((2, TABLE_N)))  # fmt: skip
        self.table = friction_table
        self.rng = np.random.default_rng(sc.run.seed)
        # the loader's supervisor: limits, state, faults, event schedule, trip log
        ls = st.loader_safety
        self.vp = pack_loader_safety(ls, stick.gear_ratio, stick.current_limit_a,
                                     self.row[DI_KTN], self.dt)  # fmt: skip
        self.svs = np.zeros(N_LV)
        self.flt = np.zeros(N_LF)
        self.ev = pack_loader_events(sc.events, self.dt, ls, stick.current_limit_a)
        self.evs = np.zeros(N_EVC, dtype=np.int64)
        self.trips = np.zeros((MAX_LOG, N_LTL))
        self.sb = np.zeros(N_SB)  # energy balance (twin.engine.consistency)
        self.n_total = round(sc.run.duration_s / self.dt)
        self.compression = sc.run.compression
        self.strict_consistency = sc.run.strict_consistency
        # the replay (replay.h5): the stick's one coordinate, which each logged row holds
        if m.nq != 1:
            raise TwinError(f"stick model: {m.nq} coordinates, the replay records one")
        self.replay_model = sc.station
        rate = min(sc.run.replay_rate_hz, sc.run.log_rate_hz)
        self.replay_every = max(1, round(sc.run.log_rate_hz / rate))
        self._theta_col = 1 + SCH_THETA
        self.frame = round(1.0 / (st.loader_flight.rate_hz * self.dt))
        fl = st.loader_flight
        self.aircraft = LightAircraft(fl.altitude_m, fl.airspeed_m_s, fl.rate_hz)
        self.flight = np.zeros(N_SFL)
        self.flight[SFL_QBAR] = self.aircraft.qbar_pa
        self.flight[SFL_ALPHA] = self.aircraft.trim_alpha_rad
        self.flight[SFL_THETA] = self.aircraft.theta_rad
        self.qbar, self.alpha_t = self.flight[SFL_QBAR], 0.0
        ms = st.model_stick
        # the model stick -> elevator -> JSBSim exchange: gearing, travel, downwash gradient
        self.elevator = (ms.gearing, ms.elevator_max_rad, ms.downwash_gradient)

    def _exchange(self) -> None:
        """Model stick -> elevator -> JSBSim one frame; holds qbar [Pa] and the tail's angle
        of attack relative to the trim [rad] for the next frame."""
        gearing, travel, downwash = self.elevator
        delta = gearing * self.st[DIS_TD]
        ac = self.aircraft
        ac.step(delta, travel)
        fl = self.flight
        fl[SFL_ELEVATOR], fl[SFL_QBAR], fl[SFL_ALPHA] = delta, ac.qbar_pa, ac.alpha_rad
        fl[SFL_THETA] = ac.theta_rad
        self.qbar = ac.qbar_pa
        self.alpha_t = (ac.alpha_rad - ac.trim_alpha_rad) * (1.0 - downwash)

    def preview(self) -> dict[str, np.ndarray]:
        """The pilot's force and the open-loop current at every step of the run."""
        p = self.station.pilot
        t = np.arange(self.n_total) * self.dt
        return {
            "pilot_force": np.where((t >= p.start_s) & (t < p.start_s + p.duration_s),
                                    p.force_n, 0.0),
            "open_loop_current": p.open_loop_current_a
            * np.sin(2 * np.pi * p.open_loop_frequency_hz * t),
        }  # fmt: skip

    # -- Experiment ------------------------------------------------------------------------
    def chunk_steps(self) -> int:
        return self.frame

    def columns(self) -> list[tuple[str, str, str, str]]:
        return [("", "time", "s", "simulation time"),
                *((self.station.name, n, u, dsc) for n, u, dsc in STICK_CHANNELS)]  # fmt: skip

    def _ticks(self, force, noise, i_open, n, log_buf):
        m, d = self.model, self.data
        return stick_ticks(
            mj_step_pointer(), m._address, d._address, d.qpos, d.qvel, d.ctrl, d.qfrc_applied,
            d.qfrc_constraint, self.ids, self.row, self.st, self.sen, self.table, force, noise,
            i_open, self.qbar, self.alpha_t, self.dt, self.k, n, self.log_every, log_buf,
            self.flight, self.vp, self.svs, self.flt, self.ev, self.evs, self.trips,
            d.qfrc_actuator, d.qfrc_passive, d.qfrc_bias, self.j_plant,
            float(m.dof_damping[self.dof]), self.sb,
        )  # fmt: skip

    def prepare(self, log_buf: np.ndarray) -> None:
        self._ticks(np.zeros(1), np.zeros((1, 2)), np.zeros(1), 0, log_buf)

    def advance_chunk(self, n: int, log_buf: np.ndarray, qlog: np.ndarray) -> ChunkResult:
        p = self.station.pilot
        t = (self.k + np.arange(n)) * self.dt
        force = np.where((t >= p.start_s) & (t < p.start_s + p.duration_s), p.force_n, 0.0)
        i_open = p.open_loop_current_a * np.sin(2 * np.pi * p.open_loop_frequency_hz * t)
        noise = self.rng.standard_normal((n, 2))
        code, done, rows = self._ticks(force, noise, i_open, n, log_buf)
        if qlog.shape[0] >= rows:
            # the logged stick angle is qpos at the row's tick, before its mj_step (exact copy)
            qlog[:rows, 0] = log_buf[:rows, self._theta_col]
        if code == 0 and abs(self.st[DIS_TD]) <= 10.0:
            self._exchange()
        return ChunkResult(code, done, rows)

    def divergence(self, result: ChunkResult, t: float) -> str:
        if result.code == 2:
            return (f"diverged at t = {t:.6g} s: motor current command non-finite (a non-finite "
                    "sensor reading reached the controller)")  # fmt: skip
        return f"diverged at t = {t:.6g} s: stick state non-finite"

    def check(self, rows: np.ndarray, t: float) -> str:
        if np.abs(self.st[DIS_TD]) > 10.0:
            return f"diverged at t = {t:.6g} s: model stick angle {self.st[DIS_TD]:.3g} rad"
        return ""

    def trip_rows(self) -> tuple[np.ndarray, int]:
        return self.trips, int(self.evs[EVC_NLOG])

    def trip_entry(self, r: np.ndarray) -> dict[str, Any]:
        """The air-load stations' entry shape, with the pilot's force and the stick angle in
        place of the DUT force."""
        trip = r[LTL_KIND] == LOG_TRIP
        sensor = int(r[LTL_SENSOR])
        return {
            "event": "trip" if trip else "reset",
            "time_s": float(r[LTL_TICK] * self.dt),
            "station": self.station.name,
            "cause": LOADER_CAUSES[int(r[LTL_CAUSE])] if trip else "reset",
            "sensor": LOADER_SENSORS[sensor] if sensor >= 0 else "",
            "value": float(r[LTL_VALUE]),
            "limit": float(r[LTL_LIMIT]),
            "pilot_force_n": float(r[LTL_FORCE]),
            "stick_angle_rad": float(r[LTL_ANGLE]),
        }

    def trip_message(self, trips: list[dict[str, Any]]) -> str:
        first = trips[0]
        return (
            f"loader supervisor tripped {len(trips)} time(s); first at t = "
            f"{first['time_s']:.6g} s: {first['cause']}"
            + (f" ({first['sensor']})" if first["sensor"] else "")
            + f", stick angle {first['stick_angle_rad']:.3g} rad"
        )

    def consistency(self) -> dict[str, dict[str, dict[str, Any]]]:
        """The stick axis's kinetic-energy balance and the passive feel's dissipation against
        their bounds."""
        return {self.station.name: {"stick_axis": stick_report(self.sb)}}

    def summary_extras(self, res: Any) -> dict[str, Any]:
        th = np.asarray(res[f"{self.station.name}.theta"])
        return {"loader_safety": {
            "peak_stick_angle_rad": float(np.max(np.abs(th))) if th.size else 0.0,
            "stick_stop_rad": STICK_STOP_RAD,
        }}  # fmt: skip

    def metrics(self, res: Any) -> dict[str, Any]:
        return metrics.stick_metrics(self.scenario, res)

    def run(self, out_dir: Any, view: Any = None, overwrite: bool = False):
        """Run this experiment with the engine (:class:`twin.engine.run.Run`) into
        ``out_dir`` (``overwrite``: replace a run it holds)."""
        from twin.engine.run import Run

        return Run(self, view=view).run(out_dir, overwrite=overwrite)


def identify_friction_table(sc: Scenario) -> np.ndarray:
    """[CL] 1: the friction look-up table from an open-loop run of the twin: a slow sine current
    drives the stick, friction = servo torque - J theta'' - K1 theta - K2 theta^3 - C theta',
    binned against the measured rate."""
    import dataclasses

    st = sc.stations[0]
    ident = dataclasses.replace(
        sc.with_station(
            loader=DIControllerParams(mode="open_loop", friction_compensation="none"),
            pilot=PilotForceParams(force_n=0.0, open_loop_current_a=0.3 * st.stick.current_limit_a,
                                   open_loop_frequency_hz=0.5),
        ),
        name=sc.name + ":friction-identification",
        run=dataclasses.replace(sc.run, duration_s=6.0, log_rate_hz=1000.0),
    )  # fmt: skip
    exp = StickExperiment(ident, friction_table=np.zeros((2, TABLE_N)))
    with tempfile.TemporaryDirectory() as tmp:
        res = exp.run(tmp).results
    t = res.time
    name = st.name
    th = res[f"{name}.theta_meas"]
    w = res[f"{name}.theta_rate_meas"]
    dt = t[1] - t[0]
    acc = np.gradient(w, dt)
    k = st.stick
    f = (res[f"{name}.servo_torque"] - exp.j_plant * acc - k.k1_n_m_rad * th
         - k.k2_n_m_rad3 * th**3 - k.damping_n_m_s_rad * w)  # fmt: skip
    sel = t > 1.0
    wmax = np.max(np.abs(w[sel]))
    edges = np.linspace(-wmax, wmax, TABLE_N + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    table = np.zeros((2, TABLE_N))
    table[0] = centres
    for b in range(TABLE_N):
        inb = sel & (w >= edges[b]) & (w < edges[b + 1])
        table[1, b] = np.median(f[inb]) if np.any(inb) else np.nan
    good = np.isfinite(table[1])
    table[1] = np.interp(centres, centres[good], table[1, good])
    return table
