"""Campaigns on Dask: interrupted and resumed, on a separate scheduler, failed cases, the table.

Real runs of the locked EMA step, 50 ms each, on two local worker processes.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from campaign_cases import BASE

from twin.campaign import load_campaign, read_table, report_campaign, run_campaign, run_case
from twin.campaign.runner import _task
from twin.campaign.table import case_state, metric_value

N_CASES = 24
KILL_AFTER = 6  # cases finished when the first run is killed
TIMEOUT_S = 240.0


def _completed(camp, out: Path) -> dict[str, int]:
    """case_id -> mtime of its case.json, for the cases completed on disk."""
    done = {}
    for c in camp.cases:
        cdir = out / "cases" / c.case_id
        if case_state(cdir, c.param_hash)[0] == "completed":
            done[c.case_id] = (cdir / "case.json").stat().st_mtime_ns
    return done


def _stop_group(proc: subprocess.Popen) -> None:
    """End a process started in its own session, and every process of its group."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@pytest.fixture(scope="module")
def resumed(tmp_path_factory):
    """A 24-case campaign killed (SIGKILL to the CLI and its workers) after a few cases, then
    resumed: (campaign, directory, cases done before the resume, the resumed run)."""
    tmp = tmp_path_factory.mktemp("resume")
    f = tmp / "campaign.toml"
    f.write_text(BASE)
    out = tmp / "out"
    camp = load_campaign(f)
    assert len(camp.cases) == N_CASES
    log = open(tmp / "first-run.log", "w")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "twin",
            "campaign",
            "run",
            str(f),
            "--workers",
            "2",
            "--out",
            str(out),
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    listening = set()
    try:
        t0 = time.monotonic()
        while len(list(out.glob("cases/*/case.json"))) < KILL_AFTER:
            listening |= _listening(proc.pid)
            assert proc.poll() is None, (tmp / "first-run.log").read_text()
            assert time.monotonic() - t0 < TIMEOUT_S, "first run too slow"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI, its scheduler and worker processes
        proc.wait()
    finally:
        if proc.poll() is None:
            _stop_group(proc)
        log.close()
    before = _completed(camp, out)
    run = run_campaign(camp, out, workers=2)
    return camp, out, before, run, listening


def _listening(pid: int) -> set[tuple[str, int]]:
    """Listening TCP sockets of a process and its children."""
    found = set()
    try:
        top = psutil.Process(pid)
        for p in [top, *top.children(recursive=True)]:
            for c in p.net_connections(kind="inet"):
                if c.status == psutil.CONN_LISTEN:
                    found.add((c.laddr.ip, c.laddr.port))
    except psutil.Error:
        pass  # a process ended while being looked at
    return found


def test_local_cluster_listens_on_loopback_only(resumed):
    listening = resumed[4]
    # scheduler, its HTTP server, and per worker: nanny, worker, worker HTTP server
    assert len(listening) >= 6, listening
    assert {ip for ip, _ in listening} == {"127.0.0.1"}
    assert 8787 not in {port for _, port in listening}


def test_interrupted_campaign_resumes_with_the_remaining_cases(resumed):
    camp, out, before, run, _ = resumed
    ids = [c.case_id for c in camp.cases]
    assert KILL_AFTER <= len(before) < N_CASES, "the kill came after the last case"
    assert sorted(run.skipped_completed) == sorted(before)
    assert sorted(run.executed) == sorted(set(ids) - set(before))
    assert not run.failed and not run.interrupted
    assert run.workers == 2
    # the finished cases were not run again
    assert _completed(camp, out).items() >= before.items()
    rows = read_table(run.table_path)
    assert [r["case_id"] for r in rows] == ids
    assert all(r["status"] == "completed" for r in rows)


def test_table_holds_parameters_status_and_the_summary_metrics(resumed):
    camp, out, _, run, _ = resumed
    rows = read_table(run.table_path)
    assert list(rows[0]) == [
        "case_id",
        "index",
        "status",
        "error",
        *camp.parameters,
        *camp.metrics,
        "wall_time_s",
    ]
    for case, row in zip(camp.cases, rows, strict=True):
        summary = json.loads((out / "cases" / case.case_id / "summary.json").read_text())
        assert row["index"] == case.index and row["error"] == ""
        for k, v in case.params.items():
            assert row[k] == v  # bit-identical through the CSV
        for m in camp.metrics:
            assert row[m] == metric_value(summary, m)
            assert math.isfinite(row[m])
        assert (
            summary["scenario_parameters"]["stations"]["ema"]["hydraulics"]["oil"][
                "bulk_modulus_pa"
            ]
            == (case.params["hydraulics.oil.bulk_modulus_pa"])
        )
        assert row["wall_time_s"] > 0
    # a stiffer oil gives a faster force step: the metrics come from the right cases
    rise = {
        bm: [
            r["metrics.steps.0.rise_time_s"]
            for r in rows
            if r["hydraulics.oil.bulk_modulus_pa"] == bm
        ]
        for bm in (1.2e9, 1.6e9)
    }
    assert max(rise[1.6e9]) < min(rise[1.2e9])


def _pem_files(tmp_path: Path) -> tuple[str, str, str]:
    """A CA, certificate and key for a TLS scheduler, its workers and its client (PEM files)."""
    from distributed.security import Security

    sec = Security.temporary()
    files = []
    for name, text in (("ca.pem", sec.tls_ca_file), ("cert.pem", sec.tls_scheduler_cert),
                       ("key.pem", sec.tls_scheduler_key)):  # fmt: skip
        (tmp_path / name).write_text(text)
        (tmp_path / name).chmod(0o600)
        files.append(str(tmp_path / name))
    return files[0], files[1], files[2]


def test_tls_scheduler_on_loopback_gives_identical_metrics(resumed, tmp_path):
    """An existing scheduler and its workers with the user's certificates (tls://): the same
    metrics as the local cluster; a client without the certificates is refused."""
    from distributed import Client
    from distributed.security import Security

    camp, _, _, local, _ = resumed
    ca, cert, key = _pem_files(tmp_path)
    tls = ["--tls-ca-file", ca, "--tls-cert", cert, "--tls-key", key]
    sf = tmp_path / "scheduler.json"
    sched = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", "0", "--protocol", "tls", "--no-dashboard", "--scheduler-file", str(sf),
         *tls],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip
    workers = None
    try:
        t0 = time.monotonic()
        while not sf.exists():
            assert sched.poll() is None and time.monotonic() - t0 < 60, "scheduler did not start"
            time.sleep(0.05)
        time.sleep(0.1)  # the file is written whole, but give it the moment
        address = json.loads(sf.read_text())["address"]
        assert address.startswith("tls://127.0.0.1:")
        workers = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file", str(sf),
             "--nworkers", "2", "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard",
             *tls],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )  # fmt: skip
        sec = Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key,
                       require_encryption=True)  # fmt: skip
        with Client(address, timeout="20s", security=sec) as c:
            c.wait_for_workers(2, timeout=120)
            assert all(w.startswith("tls://127.0.0.1:") for w in c.scheduler_info()["workers"])
        # a client without the certificates, in its own process (a refused Dask client left
        # to the garbage collector can deadlock a later client's start in the same process)
        attempt = ("import sys\nfrom distributed import Client\n"
                   "try:\n    Client(sys.argv[1], timeout='5s').run(lambda: 1)\n"
                   "    print('CONNECTED')\nexcept BaseException as e:\n"
                   "    print('refused', type(e).__name__)\n")  # fmt: skip
        try:
            probe = subprocess.run([sys.executable, "-c", attempt, address], capture_output=True,
                                   text=True, timeout=120).stdout  # fmt: skip
        except subprocess.TimeoutExpired:
            probe = "refused (it waited)"
        assert "CONNECTED" not in probe, probe
        run = run_campaign(camp, tmp_path / "out", scheduler=address, tls_ca_file=ca,
                           tls_cert=cert, tls_key=key)  # fmt: skip
    finally:
        if workers is not None:
            _stop_group(workers)
        _stop_group(sched)
    assert run.workers == 2 and len(run.executed) == N_CASES and not run.failed
    a, b = read_table(local.table_path), read_table(run.table_path)
    for ra, rb in zip(a, b, strict=True):
        assert ra["case_id"] == rb["case_id"]
        for m in camp.metrics:
            assert ra[m] == rb[m], (ra["case_id"], m)


FAILING = """
[campaign]
name = "failing"
scenario = "ema-locked-step"
metrics = ["metrics.rms_force_error_n", "metrics.steps.0.rise_time_s", "sim_time_s", "scenario"]

[set]
"run.duration_s" = 0.05

[grid]
# 1 kN: the 5 kN step is beyond the force-error limit, the run stops as diverged (the start-up
# error of the valve's null bias, about 0.4 kN, is not)
"run.force_error_limit_n" = [35000.0, 1000.0]
# -1 Pa: the scenario rejects it, those cases fail without running
"hydraulics.oil.bulk_modulus_pa" = [1.4e9, -1.0]
"""


def test_failed_cases_are_recorded_and_retried_on_request(tmp_path):
    f = tmp_path / "failing.toml"
    f.write_text(FAILING)
    out = tmp_path / "out"
    camp = load_campaign(f)
    first = run_campaign(camp, out, workers=2)
    ids = [c.case_id for c in camp.cases]
    assert sorted(first.executed) == sorted(ids)
    rows = {r["case_id"]: r for r in read_table(first.table_path)}
    status = [rows[i]["status"] for i in ids]
    assert status == ["completed", "error", "diverged", "error"]
    ok, rejected, diverged = rows[ids[0]], rows[ids[1]], rows[ids[2]]
    assert ok["error"] == "" and ok["metrics.rms_force_error_n"] > 0
    assert ok["scenario"] == "ema-locked-step" and ok["sim_time_s"] == pytest.approx(0.05)
    assert rejected["error"].startswith(
        "ScenarioError: hydraulics.oil.bulk_modulus_pa = -1.0 Pa: must be > 1e+07"
    )
    assert rejected["metrics.rms_force_error_n"] is None
    assert re.search(r"force error [0-9.]+ kN beyond the run.force_error_limit_n of 1 kN",
                     diverged["error"])  # fmt: skip
    assert diverged["metrics.rms_force_error_n"] is None  # a diverged run has no metrics...
    assert diverged["sim_time_s"] > 0  # ... but a summary
    assert "\n" not in diverged["error"]

    again = run_campaign(camp, out, workers=2)  # nothing to do: no cluster is started
    assert again.executed == [] and again.workers == 0
    assert sorted(again.skipped_failed) == sorted(ids[1:])

    retry = run_campaign(camp, out, workers=2, retry_failed=True)
    assert sorted(retry.executed) == sorted(ids[1:])
    assert sorted(retry.failed) == sorted(ids[1:])  # deterministic: they fail again

    rep = report_campaign(out)
    assert "1 completed, 1 diverged, 2 error, 0 pending" in rep.text
    assert f"{ids[2]} diverged: diverged at t = 0.01 s" in rep.text
    # one per numeric metric ("scenario" is text)
    assert [p.name for p in rep.plots] == [
        "sensitivity-metrics.rms_force_error_n.png",
        "sensitivity-metrics.steps.0.rise_time_s.png",
        "sensitivity-sim_time_s.png",
    ]
    for p in rep.plots:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000

    # a changed campaign file: only the changed cases run; the old directories are left out
    f.write_text(FAILING.replace("[1.4e9, -1.0]", "[1.5e9, -1.0]"))
    changed = load_campaign(f)
    new = run_campaign(changed, out, workers=2)
    new_ids = [c.case_id for c in changed.cases]
    assert sorted(new.executed) == sorted([new_ids[0], new_ids[2]])
    assert sorted(new.stale_dirs) == sorted([ids[0], ids[2]])
    rows = read_table(new.table_path)
    assert [r["case_id"] for r in rows] == new_ids
    assert [r["hydraulics.oil.bulk_modulus_pa"] for r in rows] == [1.5e9, -1.0, 1.5e9, -1.0]


def test_exception_in_a_case_is_recorded(tmp_path, monkeypatch):
    import twin.experiments

    def boom(sc):
        raise RuntimeError("kernel exploded\nsecond line")

    monkeypatch.setattr(twin.experiments, "create_experiment", boom)
    f = tmp_path / "c.toml"
    f.write_text(BASE)
    camp = load_campaign(f)
    case = camp.cases[3]
    rec = run_case(_task(camp, case, tmp_path))
    cdir = tmp_path / "cases" / case.case_id
    assert rec["status"] == "error"
    assert rec["error"] == "RuntimeError: kernel exploded second line"
    assert "Traceback" in (cdir / "traceback.txt").read_text()
    assert case_state(cdir, case.param_hash) == ("error", rec)
    assert case_state(cdir, "another hash")[0] == "pending"
