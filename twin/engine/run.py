"""The orchestrator: builds a run from a scenario and owns its clock.

It loads the MJCF, sets the rig parameters onto the model (single source: the scenario's
parameter sets), packs the flat arrays the compiled loop reads, then runs the loop in chunks:
each chunk is one call of :func:`twin.engine.kernel.run_ticks` (no Python per tick), after which the
logged rows stream to ``results.h5`` and the run is checked for divergence and MuJoCo warnings.
"""

from __future__ import annotations

import platform
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import mujoco
import numpy as np

from twin.config.scenario import Scenario
from twin.core.errors import ScenarioError
from twin.engine.build import build_station, stack_stations, station_events
from twin.engine.kernel import run_ticks
from twin.engine.mujoco_step import mj_step_pointer
from twin.engine.slots import (
    CH_FORCE_MEAS,
    CH_FORCE_REF,
    CH_SAFETY_CAUSE,
    CH_VALVE_CMD,
    ID_DUT_QPOS,
    ID_ROD_DOF,
    ID_ROD_QPOS,
    N_CH,
    STATION_CHANNELS,
)
from twin.hydraulics.slots import HS_PA, HS_PB, HS_PS
from twin.io.results import ResultsWriter, TripLog, load_results, write_summary
from twin.mjcf import load_model
from twin.safety.event_kinds import SENSOR_NAMES
from twin.safety.slots import (
    EVC_NLOG,
    LOG_TRIP,
    TL_CAUSE,
    TL_DUT_FORCE,
    TL_KIND,
    TL_LIMIT,
    TL_SENSOR,
    TL_STATION,
    TL_TICK,
    TL_VALUE,
)
from twin.safety.supervisor import CAUSES
from twin.sensors.slots import M_FLC

__all__ = ["RunOutcome", "Simulation", "create_simulation", "reference_signal"]


def create_simulation(scenario: Scenario):
    """The right orchestrator for a scenario: the full rig with the flight model for
    ``kind = "mission"``, a single station otherwise."""
    if scenario.kind == "mission":
        from twin.experiments.mission import MissionSimulation

        return MissionSimulation(scenario)
    if scenario.kind == "stick":
        from twin.experiments.stick import StickSimulation

        return StickSimulation(scenario)
    return Simulation(scenario)


_MJ_STEP = None
_N_WARN = int(mujoco.mjtWarning.mjNWARNING)


def _step_fn():
    global _MJ_STEP
    if _MJ_STEP is None:
        _MJ_STEP = mj_step_pointer()
    return _MJ_STEP


def _profile(kind, times, levels, amplitude, offset, freq, start, t):
    if kind == "steps":
        idx = np.searchsorted(np.asarray(times), t, side="right") - 1
        lv = np.asarray(levels)
        return np.where(idx >= 0, lv[np.clip(idx, 0, None)], 0.0)
    if kind == "table":
        return np.interp(t, times, levels)
    on = t >= start
    return offset + on * amplitude * np.sin(2 * np.pi * freq * (t - start))


def dut_command_signal(sc: Scenario, t: np.ndarray) -> np.ndarray:
    """The DUT's position command [m] at times ``t`` [s]."""
    c = sc.dut_command
    return _profile(c.type, c.times_s, c.position_m, c.amplitude_m, c.offset_m, c.frequency_hz,
                    c.start_s, t)  # fmt: skip


def reference_signal(sc: Scenario, t: np.ndarray) -> np.ndarray:
    """The scenario's reference at times ``t`` [s]: force [N], or valve command [1] in open
    loop."""
    if sc.controller.mode == "open_loop":
        vc = sc.valve_command
        on = t >= vc.start_s
        return vc.offset + on * vc.amplitude * np.sin(
            2 * np.pi * vc.frequency_hz * (t - vc.start_s)
        )
    r = sc.reference
    if r.type == "dut_position":
        return np.zeros_like(t)  # computed in the loop from the measured DUT position
    return _profile(r.type, r.times_s, r.force_n, r.amplitude_n, r.offset_n, r.frequency_hz,
                    r.start_s, t)  # fmt: skip


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, required: bool = True) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0 and required:
        raise ScenarioError(f"model {model.names[:20]!r}... has no element {name!r}")
    return i


@dataclass
class RunOutcome:
    """What :meth:`Simulation.run` returns: the run directory, summary and channels."""

    out_dir: Path
    summary: dict[str, Any]

    @property
    def results(self):
        return load_results(self.out_dir)


class Simulation:
    """One run of a scenario: the MuJoCo model and data plus the packed twin state.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario (:func:`twin.config.scenario.load_scenario`).
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = sc = scenario
        run = sc.run
        self.dt = run.physics_dt_s
        self.ctrl_every = round(run.control_dt_s / run.physics_dt_s)
        self.log_every = round(1.0 / (run.log_rate_hz * run.physics_dt_s))
        m = self.model = load_model(sc.station)
        m.opt.timestep = self.dt
        if not sc.mechanics.gravity_on:
            m.opt.gravity[:] = 0.0
        self.data = mujoco.MjData(m)
        layout, rows = build_station(sc, m, self.data)
        self.layouts = [layout]
        self.station_names = tuple(lay.name for lay in self.layouts)
        self.pk = stack_stations([rows], station_events(sc, self.station_names, [sc.hydraulics]))
        self.k = 0
        self.n_total = round(run.duration_s / self.dt)
        self.rng = np.random.default_rng(run.seed)

    def references(self, t: np.ndarray) -> np.ndarray:
        """Inputs of the compiled loop at times ``t``: (n, stations, 2) = force reference
        profile and DUT position command."""
        ref = np.zeros((len(t), len(self.station_names), 6))
        ref[:, :, 0] = reference_signal(self.scenario, t)[:, None]
        ref[:, :, 1] = dut_command_signal(self.scenario, t)[:, None]
        # sensor noise: one seeded stream, drawn chunk after chunk (same seed, same bits)
        ref[:, :, 2:6] = self.rng.standard_normal((len(t), len(self.station_names), 4))
        return ref

    view = None  # a twin.viz.meshcat_view.LiveView, set by the caller for a live view

    def _replay_open(self, path: Path):

        f = h5py.File(path, "w", libver="latest")
        f.create_dataset("time", shape=(0,), maxshape=(None,), chunks=(256,), dtype="f8")
        nq = self.model.nq
        f.create_dataset("qpos", shape=(0, nq), maxshape=(None, nq), chunks=(256, nq), dtype="f8")
        f.attrs["model"] = self.scenario.station if self.scenario.kind != "mission" else "iron_bird"
        f.attrs["stations"] = ",".join(self.station_names)
        f.swmr_mode = True
        return f

    def _replay_append(self, f, times: np.ndarray, qpos: np.ndarray, flush: bool = False) -> None:
        """Append replay frames (MuJoCo qpos at ``replay_rate_hz``), written every 100 frames."""
        buf = self.__dict__.setdefault("_replay_buf", ([], []))
        buf[0].append(np.asarray(times, dtype=float))
        buf[1].append(np.asarray(qpos, dtype=float))
        if sum(len(x) for x in buf[0]) < 100 and not flush:
            return
        times = np.concatenate(buf[0])
        qpos = np.concatenate(buf[1]) if buf[1] else np.zeros((0, self.model.nq))
        buf[0].clear()
        buf[1].clear()
        if len(times) == 0:
            return
        n = f["time"].shape[0]
        f["time"].resize((n + len(times),))
        f["time"][n:] = times
        f["qpos"].resize((n + len(times), self.model.nq))
        f["qpos"][n:] = qpos
        f.flush()

    def chunk_steps(self) -> int:
        """Physics steps per call of the compiled loop."""
        # a chunk longer than the run is one chunk of the run's length (no larger buffers)
        return max(1, min(round(self.scenario.run.chunk_s / self.dt), self.n_total))

    def extra_columns(self) -> list[tuple[str, str, str, str]]:
        """Columns logged besides the stations' (filled by :meth:`after_chunk`)."""
        return []

    def after_chunk(self, rows: np.ndarray) -> None:
        """Hook after each chunk (fills extra columns of the logged rows)."""

    # -- columns ---------------------------------------------------------------------------
    def columns(self) -> list[tuple[str, str, str, str]]:
        cols = [("", "time", "s", "simulation time")]
        for st in self.station_names:
            cols += [(st, n, u, desc) for n, u, desc in STATION_CHANNELS]
        return cols + self.extra_columns()

    # -- the run ---------------------------------------------------------------------------
    def advance(self, ref: np.ndarray, n: int, log_buf: np.ndarray, log_every: int | None = None):
        """Run ``n`` physics steps in the compiled loop from the current step.

        ``ref`` (n, stations, 2) holds the force reference and DUT command at each step; rows
        of the log go to ``log_buf``.
        Returns (code, steps done, rows logged, failing station); the step counter is not moved.
        """
        m, d = self.model, self.data
        qlog = self._qlog if getattr(self, "_qlog", None) is not None else np.zeros((0, m.nq))
        code, done, rows, bad, which = run_ticks(
            _step_fn(), m._address, d._address, d.qpos, d.qvel, d.ctrl, self.pk, ref, self.k, n,
            self.log_every if log_every is None else log_every, log_buf, self.dt,
            self.ctrl_every, qlog,
        )  # fmt: skip
        self._which = which
        return code, done, rows, bad

    def run(self, out_dir: str | Path, *, quiet: bool = True) -> RunOutcome:
        """Run the scenario to its end (or until it diverges or is interrupted).

        Writes ``out_dir/results.h5`` while running and ``out_dir/summary.json`` at the end,
        whatever the ending. Raises nothing for a divergence: the summary says how it ended.
        """
        from twin.experiments.metrics import scenario_metrics

        sc = self.scenario
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        chunk = self.chunk_steps()
        max_rows = chunk // self.log_every + 2
        ncol = 1 + N_CH * len(self.station_names) + len(self.extra_columns())
        log_buf = np.zeros((max_rows, ncol))
        attrs = {
            "scenario": sc.name,
            "physics_dt_s": self.dt,
            "control_dt_s": sc.run.control_dt_s,
            "log_rate_hz": sc.run.log_rate_hz,
            "seed": sc.run.seed,
            "stations": ",".join(self.station_names),
        }
        status = "completed"
        message = ""
        self.trip_log = TripLog(out / "trips.jsonl")
        # load (or compile) the kernel before the clock starts: zero ticks
        self.advance(np.zeros((1, len(self.station_names), 6)), 0, log_buf)
        t_reached = 0.0
        history: list[np.ndarray] = []
        replay = self._replay_open(out / "replay.h5")
        self._qlog = np.zeros((max_rows, self.model.nq))
        rate = min(sc.run.replay_rate_hz, sc.run.log_rate_hz)
        replay_every = max(1, round(sc.run.log_rate_hz / rate))  # logged rows per frame
        with ResultsWriter(out / "results.h5", self.columns(), attrs) as w:
            wall0 = _time.perf_counter()  # the clock of the real-time factor: stepping + logging
            try:
                while self.k < self.n_total:
                    n = min(chunk, self.n_total - self.k)
                    t = (self.k + np.arange(n)) * self.dt
                    ref = self.references(t)
                    code, done, rows, bad = self.advance(ref, n, log_buf)
                    self.after_chunk(log_buf[:rows])
                    w.append(log_buf[:rows])
                    self.k += done
                    t_reached = self.k * self.dt
                    sel = np.flatnonzero(np.round(log_buf[:rows, 0] / self.dt).astype(np.int64)
                                         % (self.log_every * replay_every) == 0)  # fmt: skip
                    self._replay_append(replay, log_buf[sel, 0], self._qlog[sel])
                    if self.view is not None:
                        loads = {st: float(self.pk.meas[i, M_FLC] / self.layouts[i].force_ratio)
                                 for i, st in enumerate(self.station_names)}  # fmt: skip
                        self.view.maybe_update(t_reached, self.data, loads)
                    if code != 0:
                        status = "diverged"
                        message = self._divergence_message(code, bad, t_reached)
                        break
                    warn = self._mujoco_warning()
                    if warn:
                        status = "diverged"
                        message = f"MuJoCo reported {warn} by t = {t_reached:.6g} s"
                        break
                    self._collect_trips()
                    lost = self._force_loop_check(log_buf[:rows], history)
                    if lost:
                        status = "diverged"
                        message = lost
                        break
            except KeyboardInterrupt:
                status = "interrupted"
                message = f"interrupted by the user at t = {t_reached:.6g} s"
        self._collect_trips()
        tripped = self.trip_log.trips
        if status == "completed" and tripped:
            status = "tripped"
            first = tripped[0]
            message = (
                f"rig supervisor tripped {len(tripped)} time(s); first at t = "
                f"{first['time_s']:.6g} s: station {first['station']!r}, {first['cause']}"
                + (f" ({first['sensor']})" if first["sensor"] else "")
                + f", DUT force {first['dut_force_n'] / 1e3:.3g} kN"
            )
        self._replay_append(replay, np.zeros(0), np.zeros((0, self.model.nq)), flush=True)
        wall = _time.perf_counter() - wall0
        replay.close()
        summary: dict[str, Any] = {
            "scenario": sc.name,
            "description": sc.description,
            "status": status,
            "message": message,
            "sim_time_s": t_reached,
            "duration_s": sc.run.duration_s,
            "wall_time_s": wall,
            "real_time_factor": t_reached / wall if wall > 0 else float("nan"),
            "metrics": {},
            "trips": self.trip_log.entries,
            "versions": {
                "mujoco": mujoco.__version__,
                "numpy": np.__version__,
                "python": platform.python_version(),
            },
            "scenario_parameters": sc.to_dict(),
        }
        summary["safety"] = self._dut_force_summary(out)
        self.trip_log.store(out / "results.h5", status)  # the results file is self-contained
        write_summary(out / "summary.json", summary)
        if status in ("completed", "tripped"):
            # a tripped run is judged on what came before its first trip
            until = tripped[0]["time_s"] if tripped else None
            if until is not None:
                summary["metrics_until_s"] = until
            res = load_results(out, lazy=True, until_s=until)
            if len(res.time) >= 2:
                summary["metrics"] = scenario_metrics(sc, res)
                summary["metrics"].update(self.run_metrics())
            write_summary(out / "summary.json", summary)
        return RunOutcome(out, summary)

    def _dut_force_summary(self, out: Path) -> dict[str, Any]:
        """Peak force on each actuator under test over the logged run, against the limit."""
        res = load_results(out, lazy=True)
        peaks = {}
        for st in self.station_names:
            f = np.asarray(res[f"{st}.dut_load"])
            peaks[st] = float(np.max(np.abs(f))) if f.size else 0.0
        lim = self.scenario.safety.dut_force_limit_n
        return {
            "peak_dut_force_n": peaks,
            "dut_force_limit_n": lim,
            "limit_exceeded": any(v >= lim for v in peaks.values()),
        }

    def _collect_trips(self) -> None:
        """The compiled loop's new trip-log rows into :attr:`trip_log`."""

        def entry(r: np.ndarray) -> dict[str, Any]:
            trip = r[TL_KIND] == LOG_TRIP
            sensor = int(r[TL_SENSOR])
            return {
                "event": "trip" if trip else "reset",
                "time_s": float(r[TL_TICK] * self.dt),
                "station": self.station_names[int(r[TL_STATION])],
                "cause": CAUSES[int(r[TL_CAUSE])] if trip else "reset",
                "sensor": SENSOR_NAMES[sensor] if sensor >= 0 else "",
                "dut_force_n": float(r[TL_DUT_FORCE]),
                "value": float(r[TL_VALUE]),
                "limit": float(r[TL_LIMIT]),
            }

        self.trip_log.collect(self.pk.trips, int(self.pk.evs[EVC_NLOG]), entry)

    def run_metrics(self) -> dict[str, Any]:
        """Metrics only the simulation object knows (not in the logged channels); none here."""
        return {}

    def _force_loop_check(self, rows: np.ndarray, history: list[np.ndarray]) -> str:
        """Instability monitor: the force error beyond ``run.force_error_limit_n`` means the
        force loop has lost control. Returns a diagnostic (when it crossed the limit, the
        oscillation's frequency and growth over the last 50 ms) or ''."""
        sc = self.scenario
        if sc.controller.mode != "force" or rows.shape[0] == 0:
            return ""
        history.append(rows.copy())
        if len(history) > 2:
            history.pop(0)
        limit = sc.run.force_error_limit_n
        ulim = sc.controller.command_limit
        for i, st in enumerate(self.station_names):
            c0 = 1 + i * N_CH
            if np.any(rows[:, c0 + CH_SAFETY_CAUSE] != 0.0):
                continue  # tripped: the supervisor has taken the load off; no loop to judge
            # cheap test on this chunk's rows first
            u_now = rows[:, c0 + CH_VALVE_CMD]
            e_now = rows[:, c0 + CH_FORCE_REF] - rows[:, c0 + CH_FORCE_MEAS]
            if np.max(np.abs(e_now)) <= limit and np.max(np.abs(u_now)) < 0.999 * ulim:
                continue
            block = np.concatenate(history)
            t = block[:, 0]
            e = block[:, c0 + CH_FORCE_REF] - block[:, c0 + CH_FORCE_MEAS]
            u = block[:, c0 + CH_VALVE_CMD]
            # lost control: error beyond the limit, or a limit cycle with the valve command
            # saturating alternately (>= 3 periods)
            over = np.flatnonzero(np.abs(e) > limit)
            sat = np.flatnonzero(np.abs(u) >= 0.999 * ulim)
            flips = (
                sat[1:][np.sign(u[sat[1:]]) != np.sign(u[sat[:-1]])] if sat.size > 1 else sat[:0]
            )
            if over.size:
                k = over[0]
                why = (f"force error {abs(e[k]) / 1e3:.3g} kN beyond the run.force_error_limit_n "
                       f"of {limit / 1e3:.3g} kN")  # fmt: skip
            elif flips.size >= 6:
                k = flips[5]
                why = "valve command saturating in alternate directions (limit cycle)"
            else:
                continue
            t_cross = float(t[k])
            win = (t > t_cross - 0.05) & (t <= t_cross)
            tw, ew = t[win], e[win] - np.mean(e[win])
            zc = np.flatnonzero(np.diff(np.sign(ew)) != 0)
            freq = (len(zc) - 1) / 2.0 / (tw[zc[-1]] - tw[zc[0]]) if len(zc) > 2 else float("nan")
            third = max(1, len(ew) // 3)
            a0 = float(np.max(np.abs(ew[:third])))
            a1 = float(np.max(np.abs(ew[-third:])))
            return (
                f"diverged at t = {t_cross:.6g} s: station {st!r} force loop unstable, {why}; "
                f"oscillation at {freq:.0f} Hz, amplitude {a0 / 1e3:.3g} kN -> {a1 / 1e3:.3g} kN "
                "over the last 50 ms"
            )
        return ""

    def _mujoco_warning(self) -> str:
        counts = [self.data.warning[i].number for i in range(_N_WARN)]
        if not any(counts):
            return ""
        for name, w in mujoco.mjtWarning.__members__.items():
            i = int(w)
            if name != "mjNWARNING" and counts[i] > 0:
                return f"warning {name} (x{counts[i]})"
        return ""

    def _divergence_message(self, code: int, station: int, t: float) -> str:
        st = self.station_names[station]
        which = "SHA (actuator under test)" if getattr(self, "_which", 0) == 1 else "load"
        s = (self.pk.dhs if which.startswith("SHA") else self.pk.hs)[station]
        ids = self.pk.ids
        if code == 1:
            q = ids[station, ID_DUT_QPOS] if which.startswith("SHA") else ids[station, ID_ROD_QPOS]
            x = self.data.qpos[q]
            return (
                f"diverged at t = {t:.6g} s: station {st!r} {which} cylinder chamber volume not "
                f"positive, rod displacement {x:.6g} m beyond the end stops"
            )
        if code == 2:
            return (
                f"diverged at t = {t:.6g} s: station {st!r} {which} pressure non-finite "
                f"(p_a = {s[HS_PA]!r} Pa, p_b = {s[HS_PB]!r} Pa, p_s = {s[HS_PS]!r} Pa)"
            )
        v = self.data.qvel[ids[station, ID_ROD_DOF]]
        return f"diverged at t = {t:.6g} s: station {st!r} MuJoCo state non-finite (v_rod = {v!r})"
