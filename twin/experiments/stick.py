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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jsbsim
import mujoco
import numpy as np

from twin.controllers.loader import (
    L_ARM,
    L_KTN,
    L_PK1,
    L_PK2,
    LS_E,
    LS_I,
    LS_RATE,
    LS_TD,
    LS_TDD,
    LS_TDDD,
    LS_THAT,
    LS_THPREV,
    LS_XI,
    N_LS,
    TABLE_N,
    di_step,
    pack_loader,
    stribeck_excess,
)
from twin.core.jit import njit
from twin.core.params import ParamSet, param
from twin.engine.kernel import mj_step_pointer
from twin.io.results import ResultsWriter, TripLog, load_results, write_summary
from twin.mjcf import load_model
from twin.safety.loader_supervisor import (
    ES_NEXT,
    ES_NLOG,
    EV_TICK,
    LF_OVERRUN_UNTIL,
    LF_RUNAWAY,
    LOADER_CAUSES,
    LOADER_SENSORS,
    LOG_TRIP,
    LP_ENC_Q,
    LP_GEAR,
    LV_LAST_CTRL,
    MAX_LOG,
    N_LF,
    N_LOG,
    N_LV,
    SN_F,
    SN_X,
    loader_apply_event,
    loader_sensor_out,
    loader_supervise,
    pack_loader_events,
    pack_loader_safety,
)

__all__ = ["STICK_CHANNELS", "PilotForceParams", "StickSensorParams", "StickSimulation"]

FT_M, PSF_PA, KT_MS = 0.3048, 47.880259, 0.514444
STICK_STOP_RAD = 0.35  # twin/mjcf/stick/stick.xml: stick_pitch range


@dataclass(frozen=True)
class PilotForceParams(ParamSet):
    """The pilot's push at the grip [N] (a pulse, optionally repeated)."""

    force_n: float = param(20.0, "N", "scenario: pulse amplitude (push forward > 0)")
    start_s: float = param(0.2, "s", "scenario", ge=0.0)
    duration_s: float = param(0.1, "s", "scenario: short-acting < 0.3 s, long-acting > 1 s",
                              gt=0.0)  # fmt: skip
    open_loop_current_a: float = param(0.0, "A", "identification: sine current amplitude")
    open_loop_frequency_hz: float = param(0.5, "Hz", "identification: sine frequency", gt=0.0)


@dataclass(frozen=True)
class StickSensorParams(ParamSet):
    """Grip force sensor (strain-gauge half bridge + amplifier) and LVDT."""

    force_bandwidth_hz: float = param(200.0, "Hz", "assumed: bridge amplifier low-pass", gt=0.0)
    force_noise_std_n: float = param(0.0, "N", "scenario: band-limited white noise", ge=0.0)
    lvdt_bandwidth_hz: float = param(500.0, "Hz", "assumed: LVDT demodulator", gt=0.0)
    lvdt_noise_std_rad: float = param(0.0, "rad", "scenario: band-limited white noise", ge=0.0)


@dataclass(frozen=True)
class LoaderFlightParams(ParamSet):
    """The light aircraft whose stick is followed (JSBSim c172p, trimmed)."""

    altitude_m: float = param(1000.0, "m", "assumed", ge=0.0, le=4000.0)
    airspeed_m_s: float = param(55.0, "m/s", "assumed: c172p cruise (107 kt)", gt=20.0, lt=80.0)
    rate_hz: float = param(125.0, "Hz", "assumed", ge=100.0)


STICK_CHANNELS = (
    ("theta", "rad", "stick angle"),
    ("theta_meas", "rad", "LVDT output"),
    ("theta_rate", "rad/s", "stick rate"),
    ("theta_rate_meas", "rad/s", "filtered derivative of the LVDT"),
    ("theta_model", "rad", "model stick angle theta_d"),
    ("theta_model_rate", "rad/s", "model stick rate"),
    ("error", "rad", "theta_meas - theta_d"),
    ("pilot_force", "N", "pilot's force at the grip"),
    ("pilot_force_meas", "N", "grip force sensor output"),
    ("current", "A", "motor current"),
    ("servo_torque", "N m", "K_t N i at the stick"),
    ("friction_estimate", "N m", "friction compensation torque"),
    ("constraint_torque", "N m", "MuJoCo constraint torque on the axis (Coulomb friction, stops)"),
    ("stribeck_torque", "N m", "explicit Stribeck excess of the gearbox"),
    ("elevator", "rad", "elevator deflection G theta_d"),
    ("qbar", "Pa", "dynamic pressure (JSBSim)"),
    ("alpha", "rad", "angle of attack (JSBSim)"),
    ("theta_aircraft", "rad", "aircraft pitch angle (JSBSim)"),
    ("safety_cause", "1", "loader supervisor: 0 armed, else the latched trip cause"),
    ("theta_encoder", "rad", "motor encoder angle through the gear ratio"),
)
N_SC = len(STICK_CHANNELS)
S_IACT = N_LS + 2  # stick state slot: the amplifier's current of the last tick [A]


@njit
def _stick_ticks(step, m_addr, d_addr, qpos, qvel, ctrl, qfrc, qfrc_con, ids, row, st, sen,
                 table, force, noise, i_open, qbar, alpha_t, dt, k0, n, log_every, log,
                 flight, vp, svs, flt, ev, evs, trips):  # fmt: skip
    q, dof, a_m, a_p = ids[0], ids[1], ids[2], ids[3]
    gear, qe = vp[LP_GEAR], vp[LP_ENC_Q]
    rows = 0
    for j in range(n):
        k = k0 + j
        th = qpos[q]
        w = qvel[dof]
        # sensors: first-order low-passes with white noise (sen: alpha_f, std_f, alpha_x, std_x)
        st[N_LS] += sen[0] * (force[j] + sen[1] * noise[j, 0] - st[N_LS])
        st[N_LS + 1] += sen[2] * (th + sen[3] * noise[j, 1] - st[N_LS + 1])
        while evs[ES_NEXT] < ev.shape[0] and ev[evs[ES_NEXT], EV_TICK] <= k:
            loader_apply_event(ev[evs[ES_NEXT]], flt, svs, trips, evs, k, st[N_LS],
                               st[N_LS + 1], force[j], th)  # fmt: skip
            evs[ES_NEXT] += 1
        f_m = loader_sensor_out(flt, SN_F, st[N_LS])
        th_m = loader_sensor_out(flt, SN_X, st[N_LS + 1])
        # motor encoder through the (rigid) gearbox, quantised, read at the stick
        th_enc = math.floor(gear * th / qe + 0.5) * qe / gear
        cause = loader_supervise(vp, svs, trips, evs, k, dt, f_m, th_m, th_enc, st[S_IACT],
                                 force[j], th)  # fmt: skip
        if cause != 0:
            # power stage off; the controller held in reset, its model stick at the stick
            if math.isfinite(th_m):
                st[LS_TD] = th_m
                st[LS_THPREV] = th_m
            st[LS_TDD] = st[LS_TDDD] = st[LS_RATE] = st[LS_XI] = st[LS_THAT] = 0.0
            st[LS_I] = st[LS_E] = 0.0
            i = 0.0
        else:
            if k >= flt[LF_OVERRUN_UNTIL]:
                di_step(row, st, table, th_m, f_m * row[L_ARM], qbar, alpha_t, i_open[j], dt)
                svs[LV_LAST_CTRL] = k
            i = st[LS_I]  # held through an overrun
            if flt[LF_RUNAWAY] != 0.0:
                i = flt[LF_RUNAWAY]  # the amplifier drives its limit, whatever the command
        if not math.isfinite(i):
            return 2, j, rows  # a non-finite reading reached the controller (supervisor off)
        st[S_IACT] = i
        ctrl[a_m] = row[L_KTN] * i
        ctrl[a_p] = force[j]
        strib = stribeck_excess(row, w)
        qfrc[dof] = -row[L_PK1] * th - row[L_PK2] * th**3 - strib
        if k % log_every == 0:
            r = log[rows]
            r[0] = k * dt
            r[1], r[2], r[3], r[4] = th, th_m, w, st[LS_RATE]
            r[5], r[6], r[7] = st[LS_TD], st[LS_TDD], st[LS_E]
            r[8], r[9], r[10], r[11] = force[j], f_m, i, row[L_KTN] * i
            r[12], r[13], r[14] = st[LS_THAT], qfrc_con[dof], strib
            r[15] = flight[0]
            r[16], r[17], r[18] = flight[1], flight[2], flight[3]
            r[19], r[20] = cause, th_enc
            rows += 1
        step(m_addr, d_addr)
        if not (math.isfinite(qpos[q]) and math.isfinite(qvel[dof])):
            return 1, j + 1, rows
    return 0, n, rows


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
        self.ids = np.array([m.jnt_qposadr[j], self.dof,
                             mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "stick_motor"),
                             mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "pilot_force")],
                            dtype=np.int64)  # fmt: skip
        self.row = pack_loader(stick, sc.model_stick, sc.loader, fric, self.j_plant, self.dt)
        self.st = np.zeros(N_LS + 3)
        s = sc.stick_sensors
        self.sen = np.array([1 - math.exp(-2 * math.pi * s.force_bandwidth_hz * self.dt),
                             s.force_noise_std_n,
                             1 - math.exp(-2 * math.pi * s.lvdt_bandwidth_hz * self.dt),
                             s.lvdt_noise_std_rad])  # fmt: skip
        self.table = sc.friction_table if sc.friction_table is not None else np.zeros((2, TABLE_N))
        if sc.loader.friction_compensation == "table" and sc.friction_table is None:
            self.table = identify_friction_table(sc)
        self.rng = np.random.default_rng(sc.run.seed)
        # the loader's supervisor: limits, state, faults, event schedule, trip log
        ls = sc.loader_safety
        self.vp = pack_loader_safety(ls, stick.gear_ratio, stick.current_limit_a,
                                     self.row[L_KTN], self.dt)  # fmt: skip
        self.svs = np.zeros(N_LV)
        self.flt = np.zeros(N_LF)
        self.ev = pack_loader_events(sc.events, self.dt, ls, stick.current_limit_a)
        self.evs = np.zeros(2, dtype=np.int64)
        self.trips = np.zeros((MAX_LOG, N_LOG))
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
        self.flight = np.array([0.0, fdm["aero/qbar-psf"] * PSF_PA, self.trim_alpha,
                                fdm["attitude/theta-rad"]])  # fmt: skip

    def _exchange(self) -> tuple[float, float]:
        """Model stick -> elevator -> JSBSim one frame; returns qbar [Pa], alpha_t rel [rad]."""
        ms = self.scenario.model_stick
        delta = ms.gearing * self.st[LS_TD]
        fdm = self.fdm
        fdm["fcs/elevator-cmd-norm"] = self.trim_elev_cmd + delta / ms.elevator_max_rad
        fdm.run()
        qbar = fdm["aero/qbar-psf"] * PSF_PA
        alpha = fdm["aero/alpha-rad"]
        self.flight[:] = (delta, qbar, alpha, fdm["attitude/theta-rad"])
        return qbar, (alpha - self.trim_alpha) * (1.0 - ms.downwash_gradient)

    def _collect_trips(self) -> None:
        """The compiled loop's new trip-log rows into :attr:`trip_log`: the air-load stations'
        entry shape, with the pilot's force and the stick angle in place of the DUT force."""

        def entry(r: np.ndarray) -> dict[str, Any]:
            trip = r[4] == LOG_TRIP
            sensor = int(r[5])
            return {
                "event": "trip" if trip else "reset",
                "time_s": float(r[0] * self.dt),
                "station": "stick",
                "cause": LOADER_CAUSES[int(r[1])] if trip else "reset",
                "sensor": LOADER_SENSORS[sensor] if sensor >= 0 else "",
                "value": float(r[2]),
                "limit": float(r[3]),
                "pilot_force_n": float(r[6]),
                "stick_angle_rad": float(r[7]),
            }

        self.trip_log.collect(self.trips, int(self.evs[ES_NLOG]), entry)

    def run(self, out_dir: str | Path) -> Any:
        from twin.engine.run import RunOutcome
        from twin.experiments.metrics import scenario_metrics

        sc = self.scenario
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        p = sc.pilot
        cols = [("", "time", "s", "simulation time")]
        cols += [("stick", n, u, dsc) for n, u, dsc in STICK_CHANNELS]
        log = np.zeros((self.frame // self.log_every + 2, 1 + N_SC))
        step = mj_step_pointer()
        m, d = self.model, self.data
        status, message = "completed", ""
        qbar, alpha_t = self.flight[1], 0.0
        k = 0
        self.trip_log = TripLog(out / "trips.jsonl", station="stick")
        _stick_ticks(step, m._address, d._address, d.qpos, d.qvel, d.ctrl, d.qfrc_applied,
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
                code, done, rows = _stick_ticks(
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
                if np.abs(self.st[LS_TD]) > 10.0:
                    status = "diverged"
                    message = f"diverged at t = {k * self.dt:.6g} s: model stick angle "
                    message += f"{self.st[LS_TD]:.3g} rad"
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
