"""The run engine: one clock, chunks, results, replay, trips, divergence and the summary.

:class:`Run` drives any :class:`~twin.engine.experiment.Experiment`: chunk after chunk it calls
the experiment's compiled loop (no Python per tick), streams the logged rows to ``results.h5``
(and MuJoCo's state to ``replay.h5``), collects the supervisors' trips, stops on a divergence
(the kernel's status, a MuJoCo warning or the experiment's own check) or an interruption, and
writes ``summary.json`` whatever the ending.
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

from twin.engine.experiment import Experiment
from twin.engine.hooks import frame_chunk
from twin.io.results import ResultsWriter, load_results
from twin.io.summary import write_summary
from twin.io.triplog import TripLog

__all__ = ["Run", "RunOutcome"]

_N_WARN = int(mujoco.mjtWarning.mjNWARNING)


@dataclass
class RunOutcome:
    """What :meth:`Run.run` returns: the run directory, summary and channels."""

    out_dir: Path
    summary: dict[str, Any]

    @property
    def results(self):
        return load_results(self.out_dir)


class _Replay:
    """MuJoCo qpos at the replay rate into ``replay.h5`` (SWMR), written every 100 frames."""

    def __init__(self, path: Path, model: mujoco.MjModel, part: str, stations: str) -> None:
        self.nq = model.nq
        f = self.f = h5py.File(path, "w", libver="latest")
        f.create_dataset("time", shape=(0,), maxshape=(None,), chunks=(256,), dtype="f8")
        f.create_dataset("qpos", shape=(0, self.nq), maxshape=(None, self.nq),
                         chunks=(256, self.nq), dtype="f8")  # fmt: skip
        f.attrs["model"] = part
        f.attrs["stations"] = stations
        f.swmr_mode = True
        self.times: list[np.ndarray] = []
        self.qpos: list[np.ndarray] = []

    def append(self, times: np.ndarray, qpos: np.ndarray, flush: bool = False) -> None:
        self.times.append(np.asarray(times, dtype=float))
        self.qpos.append(np.asarray(qpos, dtype=float))
        if sum(len(x) for x in self.times) < 100 and not flush:
            return
        times = np.concatenate(self.times)
        qpos = np.concatenate(self.qpos) if self.qpos else np.zeros((0, self.nq))
        self.times.clear()
        self.qpos.clear()
        if len(times) == 0:
            return
        f = self.f
        n = f["time"].shape[0]
        f["time"].resize((n + len(times),))
        f["time"][n:] = times
        f["qpos"].resize((n + len(times), self.nq))
        f["qpos"][n:] = qpos
        f.flush()

    def close(self) -> None:
        self.append(np.zeros(0), np.zeros((0, self.nq)), flush=True)
        self.f.close()


class Run:
    """One run of an experiment into a results directory.

    Parameters
    ----------
    experiment : Experiment
        Built experiment (:func:`twin.experiments.create_experiment`).
    view : optional
        A live view (:class:`twin.viz.meshcat_view.LiveView`) updated after chunks.
    """

    def __init__(self, experiment: Experiment, view: Any = None) -> None:
        self.exp = experiment
        self.view = view

    def _mujoco_warning(self) -> str:
        data = self.exp.data
        counts = [data.warning[i].number for i in range(_N_WARN)]
        if not any(counts):
            return ""
        for name, w in mujoco.mjtWarning.__members__.items():
            i = int(w)
            if name != "mjNWARNING" and counts[i] > 0:
                return f"warning {name} (x{counts[i]})"
        return ""

    def _collect_trips(self) -> None:
        rows, n = self.exp.trip_rows()
        self.trip_log.collect(rows, n, self.exp.trip_entry)

    def run(self, out_dir: str | Path) -> RunOutcome:
        """Run to the end (or until it diverges or is interrupted).

        Writes ``results.h5`` while running and ``summary.json`` at the end, whatever the
        ending. Raises nothing for a divergence: the summary says how it ended.
        """
        exp = self.exp
        sc = exp.scenario
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        hooks = tuple(exp.hooks)  # pacing, packet I/O (twin.engine.hooks)
        chunk = frame_chunk(exp.chunk_steps(), hooks)
        cols = exp.columns()
        max_rows = chunk // exp.log_every + 2
        log_buf = np.zeros((max_rows, len(cols)))
        attrs = {
            "scenario": sc.name,
            "kind": sc.kind,
            "physics_dt_s": exp.dt,
            "control_dt_s": sc.run.control_dt_s,
            "log_rate_hz": sc.run.log_rate_hz,
            "seed": sc.run.seed,
            "stations": ",".join(exp.station_names),
            **exp.attrs(),
        }
        status, message = "completed", ""
        self.trip_log = TripLog(out / "trips.jsonl", station=exp.trip_station)
        exp.prepare(log_buf)  # load (or compile) the compiled loop before the clock starts
        t_reached = exp.k * exp.dt
        replay = None
        qlog = np.zeros((0, exp.model.nq))
        if exp.replay_model:
            replay = _Replay(out / "replay.h5", exp.model, exp.replay_model,
                             ",".join(exp.station_names))  # fmt: skip
            qlog = np.zeros((max_rows, exp.model.nq))
        replay_every = exp.replay_every  # logged rows per frame
        with ResultsWriter(out / "results.h5", cols, attrs) as w:
            wall0 = _time.perf_counter()  # the clock of the real-time factor: stepping + logging
            try:
                for h in hooks:
                    h.start(exp)
                wall0 = _time.perf_counter()  # after the hooks' start (a peer's first packet)
                while exp.k < exp.n_total:
                    n = min(chunk, exp.n_total - exp.k)
                    for h in hooks:
                        h.before_chunk(exp, n)
                    r = exp.advance_chunk(n, log_buf, qlog)
                    rows = log_buf[: r.rows]
                    exp.after_chunk(rows)
                    w.append(rows)
                    exp.k += r.done
                    for h in reversed(hooks):
                        h.after_chunk(exp, rows)
                    t_reached = exp.k * exp.dt
                    if replay is not None:
                        steps = np.round(rows[:, 0] / exp.dt).astype(np.int64)
                        sel = np.flatnonzero(steps % (exp.log_every * replay_every) == 0)
                        replay.append(rows[sel, 0], qlog[sel])
                    if self.view is not None:
                        self.view.maybe_update(t_reached, exp.data, exp.live_loads())
                    self._collect_trips()
                    if r.code != 0:
                        status, message = "diverged", exp.divergence(r, t_reached)
                        break
                    warn = self._mujoco_warning()
                    if warn:
                        status = "diverged"
                        message = f"MuJoCo reported {warn} by t = {t_reached:.6g} s"
                        break
                    lost = exp.check(rows, t_reached)
                    if lost:
                        status, message = "diverged", lost
                        break
            except KeyboardInterrupt:
                status = "interrupted"
                message = f"interrupted by the user at t = {t_reached:.6g} s"
            finally:
                for h in hooks:
                    h.finish(exp, status)
        self._collect_trips()
        tripped = self.trip_log.trips
        if status == "completed" and tripped:
            status, message = "tripped", exp.trip_message(tripped)
        if replay is not None:
            replay.close()
        wall = _time.perf_counter() - wall0
        summary: dict[str, Any] = {
            "scenario": sc.name,
            "description": sc.description,
            "kind": sc.kind,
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
        summary.update(exp.summary_extras(load_results(out, lazy=True)))
        for h in hooks:
            summary.update(h.summary())
        self.trip_log.store(out / "results.h5", status)  # the results file is self-contained
        write_summary(out / "summary.json", summary)
        if status in ("completed", "tripped"):
            # a tripped run is judged on what came before its first trip
            until = tripped[0]["time_s"] if tripped else None
            if until is not None:
                summary["metrics_until_s"] = until
            res = load_results(out, lazy=True, until_s=until)
            if len(res.time) >= 2:
                summary["metrics"] = exp.metrics(res)
            write_summary(out / "summary.json", summary)
        return RunOutcome(out, summary)
