"""The pilot control loader's orchestrator ([CL], SPEC 3): the active stick in MuJoCo, the
dynamic-inversion controller at 10 kHz, the model stick coupled to JSBSim's ``c172p`` elevator.

The compiled loop runs one flight frame (125 Hz) at a time; between frames the model stick's
elevator goes to JSBSim, which steps and returns the dynamic pressure and angle of attack the
hinge moment needs (held over the frame).
"""

from __future__ import annotations

import math
import tempfile
import time as _time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import jsbsim
import mujoco
import numpy as np

from twin.config.scenario import PilotForceParams
from twin.controllers.loader import TABLE_N, pack_loader
from twin.controllers.slots import (
    DI_KTN,
    DIS_TD,
)
from twin.engine.layouts import STICK_IDS, STICK_SENSORS
from twin.engine.mujoco_step import mj_step_pointer
from twin.engine.slots import (
    N_SCH,
    N_SFL,
    N_SLS,
    SFL_ALPHA,
    SFL_ELEVATOR,
    SFL_QBAR,
    SFL_THETA,
    STICK_CHANNELS,
)
from twin.engine.stick_kernel import stick_ticks
from twin.io.results import ResultsWriter, TripLog, load_results, write_summary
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

__all__ = ["StickSimulation", "identify_friction_table"]

FT_M, PSF_PA, KT_MS = 0.3048, 47.880259, 0.514444
STICK_STOP_RAD = 0.35  # twin/mjcf/stick/stick.xml: stick_pitch range


class StickSimulation:
    """One run of a ``kind = "stick"`` scenario."""

    def __init__(self, scenario: Any) -> None:
        self.scenario = sc = scenario
        self.dt = sc.run.physics_dt_s
        self.log_every = round(1.0 / (sc.run.log_rate_hz * self.dt))
        m = self.model = load_model("stick")
        m.opt.timestep = self.dt
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "stick_pitch")
        self.dof = int(m.jnt_dofadr[j])
        stick, fric = sc.stick, sc.friction
        m.dof_armature[self.dof] = stick.motor_inertia_kg_m2 * stick.gear_ratio**2
        m.dof_damping[self.dof] = (stick.damping_n_m_s_rad * sc.loader.plant_feel_factor
                                   + fric.viscous_n_m_s_rad)  # fmt: skip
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
        self.row = pack_loader(stick, sc.model_stick, sc.loader, fric, self.j_plant, self.dt)
        self.st = np.zeros(N_SLS)
        s = sc.stick_sensors
        self.sen = STICK_SENSORS.pack(SimpleNamespace(
            s=s, f_alpha=1 - math.exp(-2 * math.pi * s.force_bandwidth_hz * self.dt),
            x_alpha=1 - math.exp(-2 * math.pi * s.lvdt_bandwidth_hz * self.dt),
        ))  # fmt: skip
        self.table = sc.friction_table if sc.friction_table is not None else np.zeros((2, TABLE_N))
        if sc.loader.friction_compensation == "table" and sc.friction_table is None:
            self.table = identify_friction_table(sc)
        self.rng = np.random.default_rng(sc.run.seed)
        # the loader's supervisor: limits, state, faults, event schedule, trip log
        ls = sc.loader_safety
        self.vp = pack_loader_safety(ls, stick.gear_ratio, stick.current_limit_a,
                                     self.row[DI_KTN], self.dt)  # fmt: skip
        self.svs = np.zeros(N_LV)
        self.flt = np.zeros(N_LF)
        self.ev = pack_loader_events(sc.events, self.dt, ls, stick.current_limit_a)
        self.evs = np.zeros(N_EVC, dtype=np.int64)
        self.trips = np.zeros((MAX_LOG, N_LTL))
        self.n_total = round(sc.run.duration_s / self.dt)
        self.frame = round(1.0 / (sc.loader_flight.rate_hz * self.dt))
        self._init_aircraft()

    def _init_aircraft(self) -> None:
        from twin.flight.aircraft import _quiet_stdout

        fl = self.scenario.loader_flight
        with _quiet_stdout():
            fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        fdm.load_model("c172p")
        fdm.set_dt(1.0 / fl.rate_hz)
        fdm["ic/h-sl-ft"] = fl.altitude_m / FT_M
        fdm["ic/vc-kts"] = fl.airspeed_m_s / KT_MS
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm["simulation/do_simple_trim"] = 1
        self.fdm = fdm
        self.trim_elev_cmd = fdm["fcs/elevator-cmd-norm"]
        self.trim_alpha = fdm["aero/alpha-rad"]
        self.flight = np.zeros(N_SFL)
        self.flight[SFL_QBAR] = fdm["aero/qbar-psf"] * PSF_PA
        self.flight[SFL_ALPHA] = self.trim_alpha
        self.flight[SFL_THETA] = fdm["attitude/theta-rad"]

    def _exchange(self) -> tuple[float, float]:
        """Model stick -> elevator -> JSBSim one frame; returns qbar [Pa], alpha_t rel [rad]."""
        ms = self.scenario.model_stick
        delta = ms.gearing * self.st[DIS_TD]
        fdm = self.fdm
        fdm["fcs/elevator-cmd-norm"] = self.trim_elev_cmd + delta / ms.elevator_max_rad
        fdm.run()
        qbar = fdm["aero/qbar-psf"] * PSF_PA
        alpha = fdm["aero/alpha-rad"]
        fl = self.flight
        fl[SFL_ELEVATOR], fl[SFL_QBAR], fl[SFL_ALPHA] = delta, qbar, alpha
        fl[SFL_THETA] = fdm["attitude/theta-rad"]
        return qbar, (alpha - self.trim_alpha) * (1.0 - ms.downwash_gradient)

    def _collect_trips(self) -> None:
        """The compiled loop's new trip-log rows into :attr:`trip_log`: the air-load stations'
        entry shape, with the pilot's force and the stick angle in place of the DUT force."""

        def entry(r: np.ndarray) -> dict[str, Any]:
            trip = r[LTL_KIND] == LOG_TRIP
            sensor = int(r[LTL_SENSOR])
            return {
                "event": "trip" if trip else "reset",
                "time_s": float(r[LTL_TICK] * self.dt),
                "station": "stick",
                "cause": LOADER_CAUSES[int(r[LTL_CAUSE])] if trip else "reset",
                "sensor": LOADER_SENSORS[sensor] if sensor >= 0 else "",
                "value": float(r[LTL_VALUE]),
                "limit": float(r[LTL_LIMIT]),
                "pilot_force_n": float(r[LTL_FORCE]),
                "stick_angle_rad": float(r[LTL_ANGLE]),
            }

        self.trip_log.collect(self.trips, int(self.evs[EVC_NLOG]), entry)

    def run(self, out_dir: str | Path) -> Any:
        from twin.engine.run import RunOutcome
        from twin.experiments.metrics import scenario_metrics

        sc = self.scenario
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        p = sc.pilot
        cols = [("", "time", "s", "simulation time")]
        cols += [("stick", n, u, dsc) for n, u, dsc in STICK_CHANNELS]
        log = np.zeros((self.frame // self.log_every + 2, 1 + N_SCH))
        step = mj_step_pointer()
        m, d = self.model, self.data
        status, message = "completed", ""
        qbar, alpha_t = self.flight[SFL_QBAR], 0.0
        k = 0
        self.trip_log = TripLog(out / "trips.jsonl", station="stick")
        stick_ticks(step, m._address, d._address, d.qpos, d.qvel, d.ctrl, d.qfrc_applied,
                     d.qfrc_constraint, self.ids, self.row, self.st, self.sen, self.table,
                     np.zeros(1), np.zeros((1, 2)), np.zeros(1), qbar, alpha_t, self.dt, 0, 0,
                     self.log_every, log, self.flight, self.vp, self.svs, self.flt, self.ev,
                     self.evs, self.trips)  # fmt: skip  # load/compile first
        with ResultsWriter(out / "results.h5", cols, {"scenario": sc.name,
                                                      "stations": "stick"}) as w:  # fmt: skip
            wall0 = _time.perf_counter()
            while k < self.n_total:
                n = min(self.frame, self.n_total - k)
                t = (k + np.arange(n)) * self.dt
                force = np.where((t >= p.start_s) & (t < p.start_s + p.duration_s), p.force_n, 0.0)
                i_open = p.open_loop_current_a * np.sin(2 * np.pi * p.open_loop_frequency_hz * t)
                noise = self.rng.standard_normal((n, 2))
                code, done, rows = stick_ticks(
                    step, m._address, d._address, d.qpos, d.qvel, d.ctrl, d.qfrc_applied,
                    d.qfrc_constraint, self.ids, self.row, self.st, self.sen, self.table, force,
                    noise, i_open, qbar, alpha_t, self.dt, k, n, self.log_every, log,
                    self.flight, self.vp, self.svs, self.flt, self.ev, self.evs, self.trips,
                )  # fmt: skip
                w.append(log[:rows])
                k += done
                self._collect_trips()
                if code == 2:
                    status = "diverged"
                    message = (
                        f"diverged at t = {k * self.dt:.6g} s: motor current command "
                        "non-finite (a non-finite sensor reading reached the controller)"
                    )
                    break
                if code != 0:
                    status = "diverged"
                    message = f"diverged at t = {k * self.dt:.6g} s: stick state non-finite"
                    break
                if np.abs(self.st[DIS_TD]) > 10.0:
                    status = "diverged"
                    message = f"diverged at t = {k * self.dt:.6g} s: model stick angle "
                    message += f"{self.st[DIS_TD]:.3g} rad"
                    break
                qbar, alpha_t = self._exchange()
            wall = _time.perf_counter() - wall0
        self._collect_trips()
        tripped = self.trip_log.trips
        if status == "completed" and tripped:
            status = "tripped"
            first = tripped[0]
            message = (
                f"loader supervisor tripped {len(tripped)} time(s); first at t = "
                f"{first['time_s']:.6g} s: {first['cause']}"
                + (f" ({first['sensor']})" if first["sensor"] else "")
                + f", stick angle {first['stick_angle_rad']:.3g} rad"
            )
        summary = {"scenario": sc.name, "description": sc.description, "status": status,
                   "message": message, "sim_time_s": k * self.dt, "duration_s": sc.run.duration_s,
                   "wall_time_s": wall, "real_time_factor": k * self.dt / wall, "metrics": {},
                   "trips": self.trip_log.entries, "scenario_parameters": sc.to_dict()}  # fmt: skip
        res = load_results(out)
        summary["loader_safety"] = {
            "peak_stick_angle_rad": float(np.max(np.abs(res["stick.theta"]))),
            "stick_stop_rad": STICK_STOP_RAD,
        }
        self.trip_log.store(out / "results.h5", status)
        write_summary(out / "summary.json", summary)
        if status in ("completed", "tripped"):
            # a tripped run is judged on what came before its first trip
            until = tripped[0]["time_s"] if tripped else None
            if until is not None:
                summary["metrics_until_s"] = until
            res = load_results(out, until_s=until)
            if len(res.time) >= 2:
                summary["metrics"] = scenario_metrics(sc, res)
        write_summary(out / "summary.json", summary)
        return RunOutcome(out, summary)


def identify_friction_table(sc: Any) -> np.ndarray:
    """[CL] 1: the friction look-up table from an open-loop run of the twin: a slow sine current
    drives the stick, friction = servo torque - J theta'' - K1 theta - K2 theta^3 - C theta',
    binned against the measured rate."""
    import dataclasses

    from twin.controllers.loader import DIControllerParams

    ident = dataclasses.replace(
        sc, name=sc.name + ":friction-identification",
        loader=DIControllerParams(mode="open_loop", friction_compensation="none"),
        pilot=PilotForceParams(force_n=0.0, open_loop_current_a=0.3 * sc.stick.current_limit_a,
                               open_loop_frequency_hz=0.5),
        run=dataclasses.replace(sc.run, duration_s=6.0, log_rate_hz=1000.0),
        friction_table=np.zeros((2, TABLE_N)),
    )  # fmt: skip
    sim = StickSimulation(ident)
    with tempfile.TemporaryDirectory() as tmp:
        res = sim.run(tmp).results
    t = res.time
    th = res["stick.theta_meas"]
    w = res["stick.theta_rate_meas"]
    dt = t[1] - t[0]
    acc = np.gradient(w, dt)
    st = sc.stick
    f = (res["stick.servo_torque"] - sim.j_plant * acc - st.k1_n_m_rad * th
         - st.k2_n_m_rad3 * th**3 - st.damping_n_m_s_rad * w)  # fmt: skip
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
