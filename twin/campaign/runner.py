"""Running a campaign's cases in parallel with dask.distributed, resumably.

By default a local cluster: worker processes with one thread each, every server (scheduler,
nannies, workers and their HTTP endpoints) bound to 127.0.0.1 on free ports. With a scheduler
address the cases go to that cluster instead; its workers must have the twin installed and see
the campaign directory at the same path (each case writes its own results there).

Each case runs in its own directory ``cases/<case_id>/`` (``results.h5``, ``summary.json``) and
ends with a ``case.json`` record (status, error, hash of the case parameters). Running again
skips the cases whose record and summary say they completed with the same parameters, and the
failed ones unless asked to retry them. A case that fails (a value the scenario rejects, a
diverged run, an exception or a lost worker) is recorded as failed; the campaign goes on.
"""

from __future__ import annotations

import logging
import os
import shutil
import socket
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from twin.campaign.spec import Campaign, CampaignError, Case
from twin.campaign.table import (
    CASE_FILE,
    MANIFEST,
    TABLE,
    build_table,
    case_state,
    is_failed,
    write_json,
    write_table,
)

__all__ = ["CampaignRun", "Progress", "run_campaign", "run_case", "write_manifest"]


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _record(task: dict[str, Any], status: str, error: str, wall: float) -> dict[str, Any]:
    return {
        "case_id": task["case_id"],
        "index": task["index"],
        "param_hash": task["param_hash"],
        "params": task["params"],
        "overrides": task["overrides"],
        "scenario": task["scenario"],
        "status": status,
        "error": _one_line(error),
        "wall_time_s": wall,
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }


def run_case(task: dict[str, Any]) -> dict[str, Any]:
    """Run one case (in a worker): load the scenario with the case's overrides, run it into
    the case directory, write ``case.json``. Never raises for a failing case: the record says
    how it failed."""
    from twin.config import load_scenario
    from twin.core.errors import TwinError
    from twin.cosim import create_experiment  # with what [dut] fmu and [realtime] ask for

    cdir = Path(task["case_dir"])
    if cdir.exists():
        shutil.rmtree(cdir)  # leftovers of an interrupted or failed attempt
    cdir.mkdir(parents=True)
    t0 = time.perf_counter()
    status, error = "completed", ""
    try:
        sc = load_scenario(task["scenario"], dict(task["overrides"]))
        summary = create_experiment(sc).run(cdir).summary
        if summary["status"] == "interrupted":
            # Ctrl-C reaches the workers too: no record, so the case runs again on resume
            return _record(task, "interrupted", summary.get("message", ""), 0.0)
        if summary["status"] != "completed":
            # how the run ended (diverged, ...) is the case's failed status
            status = str(summary["status"]) or "error"
            error = summary.get("message", "") or status
    except TwinError as e:
        status, error = "error", f"{type(e).__name__}: {e}"
    except Exception as e:  # a failing case must never stop the campaign
        status, error = "error", f"{type(e).__name__}: {e}"
        (cdir / "traceback.txt").write_text(traceback.format_exc())
    rec = _record(task, status, error, time.perf_counter() - t0)
    write_json(cdir / CASE_FILE, rec)
    return rec


@dataclass
class CampaignRun:
    """What :func:`run_campaign` did."""

    out_dir: Path
    table_path: Path
    total: int
    executed: list[str] = field(default_factory=list)
    skipped_completed: list[str] = field(default_factory=list)
    skipped_failed: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    stale_dirs: list[str] = field(default_factory=list)
    missing_metrics: list[str] = field(default_factory=list)
    startup_s: float = 0.0
    cases_s: float = 0.0
    wall_s: float = 0.0
    workers: int = 0
    interrupted: bool = False

    @property
    def cases_per_minute(self) -> float:
        return 60.0 * len(self.executed) / self.cases_s if self.cases_s > 0 else float("nan")


def _hms(seconds: float) -> str:
    s = max(0, round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class Progress:
    """A progress bar on one line: cases done, failed, rate and ETA.

    On a terminal the line is redrawn in place; otherwise (logs, CI) a line is printed at most
    every ``every_s`` seconds and at the end.
    """

    def __init__(
        self,
        total: int,
        done: int,
        failed: int,
        todo: int,
        stream: TextIO | None = None,
        every_s: float = 5.0,
    ) -> None:
        self.total, self.done, self.failed, self.todo = total, done, failed, todo
        self.ran = 0
        self.stream = stream
        self.tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self.every_s = every_s
        self.t0 = time.perf_counter()
        self._last = -1e9

    def line(self) -> str:
        n = self.done + self.failed
        width = 24
        fill = round(width * n / self.total) if self.total else width
        elapsed = time.perf_counter() - self.t0
        left = self.todo - self.ran
        if not self.todo:
            eta, rate = "0:00:00", "nothing to run"
        elif self.ran:
            eta = _hms(elapsed / self.ran * left)
            rate = f"{60.0 * self.ran / elapsed:.0f} cases/min"
        else:
            eta, rate = "?", "starting"
        return (
            f"[{'#' * fill}{'-' * (width - fill)}] {n}/{self.total} cases: {self.done} done, "
            f"{self.failed} failed; {rate}, ETA {eta}"
        )

    def update(self, status: str | None = None, *, final: bool = False) -> None:
        if status is not None:
            self.ran += 1
            if status == "completed":
                self.done += 1
            else:
                self.failed += 1
        if self.stream is None:
            return
        now = time.perf_counter()
        if self.tty:
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
            self.stream.flush()
        elif final or now - self._last >= self.every_s:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self._last = now


def write_manifest(campaign: Campaign, out: Path) -> dict[str, Any]:
    """``campaign.json``: what the report and the table need, the campaign file's text."""
    man = {
        "name": campaign.name,
        "description": campaign.description,
        "campaign_file": campaign.source,
        "campaign_text": campaign.text,
        "scenario": campaign.scenario,
        "scenario_path": str(campaign.scenario_path),
        "seed": campaign.seed,
        "samples": campaign.samples,
        "fixed": campaign.fixed,
        "grid": campaign.grid,
        "montecarlo": {k: d.describe() for k, d in campaign.montecarlo.items()},
        "sources": campaign.sources,
        "links": campaign.links,
        "swept": campaign.swept,
        "parameters": campaign.parameters,
        "units": campaign.units,
        "metrics": list(campaign.metrics),
        "smaller_is_worse": list(campaign.smaller_is_worse),
        "cases": [
            {"case_id": c.case_id, "index": c.index, "param_hash": c.param_hash, "params": c.params}
            for c in campaign.cases
        ],
    }
    write_json(out / MANIFEST, man)
    return man


def _task(campaign: Campaign, case: Case, out: Path) -> dict[str, Any]:
    return {
        "case_id": case.case_id,
        "index": case.index,
        "param_hash": case.param_hash,
        "params": case.params,
        "overrides": case.overrides,
        "scenario": str(campaign.scenario_path),
        "case_dir": str((out / "cases" / case.case_id).resolve()),
    }


def _client(workers: int | None, scheduler: str | None):
    """A dask client on a new local cluster (loopback only) or on the given scheduler."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise CampaignError(f"--scheduler {scheduler!r}: cannot connect ({e})") from None
        try:
            client.wait_for_workers(1, timeout=60)
        except TimeoutError:
            client.close()
            raise CampaignError(f"--scheduler {scheduler!r}: no worker joined in 60 s") from None
        return client, None
    n = workers if workers is not None else (os.cpu_count() or 1)
    if n < 1:
        raise CampaignError(f"--workers = {n}: must be >= 1")
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,  # the twin's loop is single-threaded: one case per core
        processes=True,
        host="127.0.0.1",
        scheduler_port=0,
        # the scheduler's and workers' HTTP servers (health, metrics; the dashboard needs
        # bokeh) on loopback and a free port: None would mean the fixed port 8787
        dashboard_address="127.0.0.1:0",
        worker_dashboard_address="127.0.0.1:0",
        silence_logs=logging.WARNING,
    )
    client = Client(cluster)
    # Ctrl-C in a terminal reaches the whole process group: the driver alone handles it (it
    # cancels the cases and closes the cluster), the workers ignore it
    client.run(_ignore_sigint)
    return client, cluster


def _ignore_sigint() -> bool:
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        return True
    return False


def run_campaign(
    campaign: Campaign,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    retry_failed: bool = False,
    progress: TextIO | None = None,
) -> CampaignRun:
    """Run the cases of a campaign that are not finished yet and write the campaign table.

    Parameters
    ----------
    campaign : Campaign
        From :func:`twin.campaign.load_campaign`.
    out_dir : path
        Campaign directory: ``campaign.json``, ``campaign.csv``, ``cases/<case_id>/``.
    workers : int, optional
        Worker processes of the local cluster (default: one per core). Not with ``scheduler``.
    scheduler : str, optional
        Address of a running ``dask.distributed`` scheduler (``tcp://host:port``).
    retry_failed : bool
        Run again the cases recorded as failed (error, diverged, ...).
    progress : text stream, optional
        Where the progress line goes (``sys.stderr`` in the CLI).

    Returns
    -------
    CampaignRun
        The cases run now, skipped and failed, the timings. On Ctrl-C the running cases are
        cancelled, the table is written and ``interrupted`` is set (no exception).
    """
    if workers is not None and scheduler:
        raise CampaignError(
            "--workers sets the local cluster; with --scheduler the cluster's "
            "own workers run the cases"
        )
    if scheduler:
        from distributed.comm.addressing import parse_address, parse_host_port

        try:
            parse_host_port(parse_address(scheduler)[1])
        except ValueError as e:
            raise CampaignError(
                f"--scheduler {scheduler!r}: not an address like tcp://HOST:PORT ({e})"
            ) from None
    t_start = time.perf_counter()
    out = Path(out_dir)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    manifest = write_manifest(campaign, out)
    run = CampaignRun(out_dir=out, table_path=out / TABLE, total=len(campaign.cases))
    ids = {c.case_id for c in campaign.cases}
    run.stale_dirs = sorted(
        p.name for p in (out / "cases").iterdir() if p.is_dir() and p.name not in ids
    )
    todo: list[Case] = []
    done = failed = 0
    for case in campaign.cases:
        status, _ = case_state(out / "cases" / case.case_id, case.param_hash)
        if status == "completed":
            run.skipped_completed.append(case.case_id)
            done += 1
        elif is_failed(status) and not retry_failed:
            run.skipped_failed.append(case.case_id)
            failed += 1
        else:
            todo.append(case)
    bar = Progress(run.total, done, failed, len(todo), progress)

    def finish(rec: dict[str, Any]) -> None:
        if rec["status"] == "interrupted":
            return  # not recorded: pending, runs again on resume
        run.executed.append(rec["case_id"])
        if rec["status"] != "completed":
            run.failed.append(rec["case_id"])
        bar.update(rec["status"])

    client = cluster = None
    futures: dict[Any, dict[str, Any]] = {}
    try:
        remote = []
        for case in todo:
            task = _task(campaign, case, out)
            if case.error:
                # the scenario rejects this case's values: a failed case, nothing to run
                cdir = Path(task["case_dir"])
                shutil.rmtree(cdir, ignore_errors=True)
                cdir.mkdir(parents=True)
                rec = _record(task, "error", f"ScenarioError: {case.error}", 0.0)
                write_json(cdir / CASE_FILE, rec)
                finish(rec)
            else:
                remote.append(task)
        if remote:
            from distributed import as_completed

            t0 = time.perf_counter()
            client, cluster = _client(workers, scheduler)
            run.workers = len(client.scheduler_info(n_workers=-1)["workers"])
            run.startup_s = time.perf_counter() - t0
            bar.t0 = time.perf_counter()
            bar.update()
            for task in remote:
                # earlier cases first (higher priority runs first); pure=False: never cached
                fut = client.submit(
                    run_case,
                    task,
                    key=f"twin-case-{task['case_id']}",
                    pure=False,
                    priority=-task["index"],
                )
                futures[fut] = task
            t1 = time.perf_counter()
            for fut in as_completed(list(futures)):
                task = futures[fut]
                try:
                    rec = fut.result()
                except Exception as e:  # lost worker, cancelled, unpicklable result
                    rec = _record(task, "error", f"worker failed: {type(e).__name__}: {e}", 0.0)
                    cdir = Path(task["case_dir"])
                    cdir.mkdir(parents=True, exist_ok=True)
                    write_json(cdir / CASE_FILE, rec)
                finish(rec)
            run.cases_s = time.perf_counter() - t1
        bar.update(final=True)
    except KeyboardInterrupt:
        run.interrupted = True
        if progress is not None:
            progress.write("\n")
    finally:
        if client is not None:
            if run.interrupted:
                client.cancel(list(futures))
            client.close()
        if cluster is not None:
            cluster.close()
        rows = build_table(manifest, out)
        write_table(rows, run.table_path)
        run.wall_s = time.perf_counter() - t_start
    ok = [r for r in rows if r["status"] == "completed"]
    run.missing_metrics = [m for m in campaign.metrics if ok and all(r[m] is None for r in ok)]
    return run
