"""The real-time paced mode and its packet I/O (issue 20): pacing happens, it changes nothing
of the physics, a client closes a loop through the twin over UDP, a communication loss trips
the supervisor, and every socket the run opens is on loopback.

Timing bounds hold on a loaded CI machine: the pacer cannot start a frame before its release,
so a paced run lasts at least its simulated time (a physical lower bound); nothing here asks for
a frame to be on time. The jitter figures are measured by ``scripts/realtime_jitter.py``.
"""

from __future__ import annotations

import json
import math
import time

import h5py
import numpy as np
import psutil
import pytest

import twin
from twin.config import load_scenario
from twin.config.inputs import parse_udp_address
from twin.core.errors import ScenarioError
from twin.cosim.client import run_station_client
from twin.cosim.demo import free_udp_port, twin_process
from twin.cosim.packets import mission_input, packets_markdown, station_input, station_output
from twin.experiments import create_experiment as plain_experiment
from twin.safety.supervisor import CAUSES


def test_packets_round_trip_and_their_table_is_generated():
    from pathlib import Path

    p = station_output(("ema",))
    values = [7, 3, 1, 0.0007, 1.5, -2.0, 2.0e7, 1.0e6, 0.25, 5000.0, 13]
    assert p.unpack(p.pack(values)) == tuple(values)
    assert p.size == 84 and p.unpack(b"IBSI" + bytes(80)) is None  # another layout's magic
    assert station_input(("ema",)).size == 44
    assert mission_input(("a", "b")).size == 4 + 4 + 8 + 4 + 8 * (13 + 3 + 2)
    docs = Path(__file__).resolve().parents[2] / "docs" / "packets.md"
    assert docs.read_text() == packets_markdown(), "run python -m twin.cosim.packets"


def test_addresses_are_loopback_unless_another_is_named():
    assert parse_udp_address("udp://5005") == ("127.0.0.1", 5005)
    assert parse_udp_address("udp://0.0.0.0:5005") == ("0.0.0.0", 5005)  # named explicitly
    for bad in ("udp://:5005", "udp://localhost:5005", "tcp://127.0.0.1:5", "udp://1.2.3.4:x"):
        with pytest.raises(ValueError):
            parse_udp_address(bad)
    with pytest.raises(ScenarioError, match=r"realtime\.io") as e:
        load_scenario("ema-locked-step", {"realtime.io": "udp://:5005"})
    assert "\n" not in str(e.value)


def test_a_communication_loss_is_a_fault_like_any_other(tmp_path):
    events = [{"kind": "comm_loss", "time_s": 0.02}, {"kind": "reset", "time_s": 0.03}]
    out = twin.run("ema-locked-step", {"run.duration_s": 0.04, "events": events}, tmp_path)
    trips = [t for t in out.summary["trips"] if t["event"] == "trip"]
    assert [t["cause"] for t in trips] == ["comm_loss"]
    assert trips[0]["time_s"] == pytest.approx(0.02, abs=1e-9)
    cause = np.asarray(out.results["ema.safety_cause"])
    t = out.results.time
    assert np.all(cause[(t >= 0.02) & (t < 0.03)] == CAUSES.index("comm_loss"))
    assert np.all(cause[t >= 0.0301] == 0.0)  # re-armed


def test_pacing_keeps_to_the_wall_clock_and_changes_no_result(tmp_path):
    over = {"run.duration_s": 0.3}
    plain = twin.run("ema-locked-step", over, tmp_path / "plain")
    t0 = time.perf_counter()
    paced = twin.run("ema-locked-step", {**over, "realtime.pace": True}, tmp_path / "paced")
    wall = time.perf_counter() - t0
    rt = paced.summary["realtime"]
    assert rt["frames"] == 300 and rt["frame_s"] == pytest.approx(1e-3)
    assert wall >= 0.299  # the last frame is released at 0.299 s
    assert paced.summary["wall_time_s"] >= 0.299
    assert sum(rt["jitter_s"]["histogram"]["counts"]) == 300
    assert 0 <= rt["deadline_misses"] <= 300
    with h5py.File(plain.out_dir / "results.h5") as a, h5py.File(paced.out_dir / "results.h5") as b:
        for k in a["ema"]:
            assert np.array_equal(a["ema"][k][()], b["ema"][k][()]), k


def test_the_realtime_mode_runs_only_through_the_cosim_layer(tmp_path):
    exp = plain_experiment(load_scenario("ema-locked-step", {"realtime.pace": True}))
    with pytest.raises(ScenarioError, match="co-simulation layer"):
        exp.run(tmp_path / "run")
    assert not (tmp_path / "run").exists()  # refused before the run directory is made
    with pytest.raises(ScenarioError, match="whole number of control ticks"):
        plain_experiment(
            load_scenario(
                "ema-locked-step", {"realtime.pace": True, "realtime.frame_s": 2.5e-4 * 1.5}
            )
        )


def _sockets(pid: int) -> list[tuple[str, int, str]]:
    try:
        return [(c.laddr.ip, c.laddr.port, "udp" if c.type == 2 else "tcp")
                for c in psutil.Process(pid).net_connections(kind="inet")]  # fmt: skip
    except psutil.Error:
        return []


@pytest.mark.slow
def test_a_client_closes_a_loop_through_the_paced_twin_and_its_silence_trips_it(tmp_path):
    """The twin in a process of its own, paced at 1 ms frames with UDP I/O on loopback; the
    client (this process) drives the load-cell force to 5 kN with an integrator on top of the
    force loop, then falls silent at 1.0 s. Checked: every socket of the twin is bound to
    127.0.0.1; the loop reaches 5 kN; the latency is counted (at least one frame: an input
    answering frame n is applied from frame n + 1); the silence trips the supervisor with
    comm_loss after the 20 ms timeout, at most a frame and the frames' lateness later (the
    lateness is the run's own jitter, loaded machine included)."""
    port = free_udp_port()
    io = f"udp://127.0.0.1:{port}"
    sets = ["run.duration_s=1.3", "run.log_rate_hz=1000.0", "reference.force_n=[0.0,0.0,0.0,0.0]"]
    proc = twin_process("ema-locked-step", tmp_path / "run",
                        ["--realtime", "--io", io, *(f"--set={s}" for s in sets)])  # fmt: skip
    try:
        seen: list = []
        deadline = time.monotonic() + 300.0  # a first run may compile the loop
        while not any(s[1] == port for s in seen) and time.monotonic() < deadline:
            assert proc.poll() is None, (tmp_path / "run.log").read_text()
            time.sleep(0.2)
            seen = _sockets(proc.pid)
        assert seen, "the twin never bound its socket"
        assert {ip for ip, _, _ in seen} == {"127.0.0.1"}, seen
        r = run_station_client(io, 5000.0, stop_after_s=1.0)
    finally:
        rc = proc.wait(timeout=120)
    assert rc == 4, (tmp_path / "run.log").read_text()  # tripped
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert r.final and r.received == s["packet_io"]["packets_out"]
    frames = np.array(r.frames)
    f = np.array(r.forces_n)
    settled = f[(frames >= 700) & (frames < 1000)]
    assert np.all(np.abs(settled - 5000.0) < 50.0), settled  # the outer loop holds 5 kN
    lat = s["packet_io"]["latency_frames"]
    assert lat["min"] >= 1 and lat["n"] > 500
    trip = s["trips"][0]
    assert trip["cause"] == "comm_loss" and len(s["trips"]) == 1
    assert trip["limit"] == pytest.approx(0.02)
    assert trip["value"] >= 0.02  # the silence it tripped on
    # the last input answered frame 999 (t = 0.999 s), or an earlier one if the client missed
    # the last outputs (a loaded machine); the trip comes when the silence passes 20 ms, judged
    # at a frame's start: at most a frame after, plus how late the frames ran
    rt = s["realtime"]
    late = rt["jitter_s"]["max"] + rt["compute_s"]["max"]
    answered = frames[frames < 1000].max()
    assert answered >= 995, answered  # a lost packet or two, not a loop that stopped early
    silent_from = (answered + 1) * 1e-3  # 1.0 s when frame 999 was answered
    assert silent_from + 0.02 - 1e-3 <= trip["time_s"] <= 1.0 + 0.02 + 1e-3 + late + 1e-3
    assert math.isclose(s["packet_io"]["comm_loss"]["time_s"], trip["time_s"])
