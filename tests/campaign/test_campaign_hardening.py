"""Campaign hardening (issue 15): the local cluster admits only holders of the campaign's own
credentials; ``--scheduler`` is TLS, or plain TCP only when asked; one campaign per directory;
SIGTERM and a full disk end a campaign cleanly with its table."""

from __future__ import annotations

import json
import os
import signal
import socket
import ssl
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from twin.campaign import read_table
from twin.campaign.runner import _client, scheduler_security
from twin.campaign.spec import CampaignError

CAMPAIGN = """
[campaign]
name = "hard"
scenario = "ema-locked-step"
metrics = ["metrics.rms_force_error_n"]

[set]
"run.duration_s" = {duration}

[grid]
"run.seed" = {seeds}
"""


def _write(tmp_path: Path, duration: float, n: int) -> Path:
    f = tmp_path / "hard.toml"
    f.write_text(CAMPAIGN.format(duration=duration, seeds=list(range(n))))
    return f


@pytest.fixture(scope="module")
def local_cluster():
    client, cluster = _client(1, None)
    yield client, cluster
    client.close()
    cluster.close()


def test_the_local_cluster_speaks_tls_and_its_own_client_runs_cases(local_cluster):
    client, cluster = local_cluster
    assert cluster.scheduler_address.startswith("tls://127.0.0.1:")
    assert all(w.startswith("tls://127.0.0.1:") for w in client.scheduler_info()["workers"])
    assert next(iter(client.run(os.getpid).values())) != os.getpid()


ATTACKER = """
import sys
from distributed import Client
from distributed.security import Security
addr, how = sys.argv[1], sys.argv[2]
kw = {"security": Security.temporary()} if how == "other-ca" else {}
if how == "tcp":
    addr = addr.replace("tls://", "tcp://")
try:
    c = Client(addr, timeout="5s", **kw)
    print("CONNECTED", c.run(lambda: 1))
except BaseException as e:
    print("refused:", type(e).__name__)
"""


@pytest.mark.parametrize("how", ["no-credentials", "tcp", "other-ca"])
def test_a_local_client_without_the_campaigns_credentials_is_refused(local_cluster, how):
    """What the adversarial pass did, ``Client(addr).run(fn)`` from another local process:
    without the campaign's credentials, with plain TCP, or with another CA's certificate, the
    scheduler never runs its code. (A refused client may also wait until it is stopped.)"""
    _, cluster = local_cluster
    try:
        p = subprocess.run([sys.executable, "-c", ATTACKER, cluster.scheduler_address, how],
                           capture_output=True, text=True, timeout=120)  # fmt: skip
        out = p.stdout
    except subprocess.TimeoutExpired as e:
        out = (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
    assert "CONNECTED" not in out, out


def _tls_talk(addr: str, ctx: ssl.SSLContext) -> bytes:
    host, port = addr.removeprefix("tls://").rsplit(":", 1)
    with socket.create_connection((host, int(port)), timeout=10) as raw:
        with ctx.wrap_socket(raw) as tls:
            tls.sendall(b"\0" * 64)  # not a Dask message: the server drops it after reading
            return tls.recv(16)


def test_a_hand_made_tls_client_without_a_certificate_is_refused(local_cluster, tmp_path):
    """A TLS client that trusts anything but has no certificate of the campaign's CA fails the
    handshake; the same client with the campaign's certificate gets through it (the control)."""
    _, cluster = local_cluster
    ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    ctx.check_hostname = False
    ctx.verify_mode = ssl.CERT_NONE
    with pytest.raises((ssl.SSLError, ConnectionError)):
        _tls_talk(cluster.scheduler_address, ctx)
    sec = cluster.security
    (tmp_path / "cert.pem").write_text(sec.tls_client_cert)
    (tmp_path / "key.pem").write_text(sec.tls_client_key)
    ok = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
    ok.check_hostname = False
    ok.verify_mode = ssl.CERT_NONE
    ok.load_cert_chain(tmp_path / "cert.pem", tmp_path / "key.pem")
    try:
        _tls_talk(cluster.scheduler_address, ok)  # the handshake passes
    except (ConnectionError, TimeoutError, ssl.SSLEOFError):
        pass  # after the handshake the server may drop the junk message
    except ssl.SSLError as e:
        pytest.fail(f"the campaign's own certificate was refused: {e}")


def test_the_clusters_http_servers_serve_nothing(local_cluster):
    client, _ = local_cluster
    port = client.scheduler_info()["services"]["dashboard"]
    for path in ("/info/main/workers.html", "/json/identity.json", "/metrics", "/health"):
        with pytest.raises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=10)
        e.value.close()
        assert e.value.code == 404, path


def test_scheduler_addresses_are_tls_or_explicitly_insecure(tmp_path, capsys):
    with pytest.raises(CampaignError, match=r"plain TCP has no authentication.*--insecure"):
        scheduler_security("tcp://127.0.0.1:8786")
    assert scheduler_security("tcp://127.0.0.1:8786", insecure=True) is None
    assert "without authentication" in capsys.readouterr().err
    with pytest.raises(CampaignError, match="needs --tls-ca-file, --tls-cert, --tls-key"):
        scheduler_security("tls://127.0.0.1:8786")
    with pytest.raises(CampaignError, match="no such file"):
        missing = {k: str(tmp_path / f"{k}.pem") for k in ("tls_ca_file", "tls_cert", "tls_key")}
        scheduler_security("tls://127.0.0.1:8786", **missing)
    with pytest.raises(CampaignError, match="scheme 'ws'"):
        scheduler_security("ws://127.0.0.1:8786")
    p = subprocess.run([sys.executable, "-m", "twin", "campaign", "run",
                        "ema-force-loop-tolerances", "--scheduler", "tcp://127.0.0.1:1"],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)  # fmt: skip
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "--insecure" in p.stderr


def _campaign_proc(f: Path, out: Path, log: Path) -> subprocess.Popen:
    with open(log, "w") as fh:
        return subprocess.Popen([sys.executable, "-m", "twin", "campaign", "run", str(f),
                                 "--workers", "2", "--out", str(out)], stdout=fh,
                                stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip


def test_one_campaign_per_directory_and_sigterm_ends_it_with_its_table(tmp_path):
    f = _write(tmp_path, 0.5, 40)
    out = tmp_path / "out"
    first = _campaign_proc(f, out, tmp_path / "first.log")
    try:
        t0 = time.monotonic()
        while len(list(out.glob("cases/*/case.json"))) < 2:
            assert first.poll() is None, (tmp_path / "first.log").read_text()
            assert time.monotonic() - t0 < 300
            time.sleep(0.05)
        second = subprocess.run([sys.executable, "-m", "twin", "campaign", "run", str(f),
                                 "--out", str(out)], capture_output=True, text=True,
                                timeout=300)  # fmt: skip
        assert second.returncode == 2, second.stderr
        assert f"in use by another campaign (pid {first.pid})" in second.stderr
        first.send_signal(signal.SIGTERM)
        first.wait(timeout=300)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
            first.wait()
    log = (tmp_path / "first.log").read_text()
    assert first.returncode == 143, log
    assert "interrupted by SIGTERM: run the same command again to resume" in log
    assert "Traceback" not in log
    rows = read_table(out / "campaign.csv")
    done = [r for r in rows if r["status"] == "completed"]
    assert len(rows) == 40 and 2 <= len(done) < 40
    assert {r["status"] for r in rows} <= {"completed", "pending"}


@pytest.fixture
def small_fs(tmp_path):
    fs = tmp_path / "fs"
    fs.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(fs)],
                       capture_output=True)  # fmt: skip
    if r.returncode != 0:
        pytest.skip("cannot mount a tmpfs here (not root)")
    yield fs
    subprocess.run(["umount", "-l", str(fs)], check=False)


def test_a_campaign_on_a_disk_that_fills_stops_cleanly_with_its_table(small_fs, tmp_path):
    f = _write(tmp_path, 0.05, 30)
    out = small_fs / "out"
    p = _campaign_proc(f, out, tmp_path / "log")
    p.wait(timeout=600)
    log = (tmp_path / "log").read_text()
    assert p.returncode == 5, log
    assert "stopped: no space left on device (case " in log
    assert "Traceback" not in log
    rows = read_table(out / "campaign.csv")
    assert len(rows) == 30
    statuses = {r["status"] for r in rows}
    assert "completed" in statuses and "pending" in statuses, statuses
    # the case the disk stopped is not recorded as failed: it runs again on resume
    assert "failed" not in statuses
    for r in rows:
        if r["status"] == "completed":
            summ = json.loads((out / "cases" / r["case_id"] / "summary.json").read_text())
            assert summ["status"] == "completed"
