"""The mission with an external flight simulator (issue 20): JSBSim in a second process
(``scripts/flight_peer.py``) replaces the built-in loop through the packet interface.

Lock-step with no exchange delay (``realtime.input_delay_frames = 0``: the twin waits for the
answer to its frame's outputs) the external mission is the built-in one bit for bit: the
packets carry everything the built-in exchange uses. With the one-frame delay of a concurrent
peer (the default, what a paced run sees when the peer keeps up) it differs by what that delay
does: the FCS commands reach the rig one frame later, so the surfaces reach the aircraft one
frame later, and the flight state the twin logs at a frame is the answer to the previous one.
Stated bound: the logged roll angle is then at most two frames behind the built-in's, so it
differs by at most twice the peak roll rate times the frame; and the difference is first order
in the frame: halving the frame (125 Hz -> 250 Hz) halves it (0.5 +- 0.2, the rest higher
orders), for the flight angles and every station's DUT position.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import twin
from twin.cosim.demo import child_env, free_udp_port

PEER = Path(__file__).resolve().parents[2] / "scripts" / "flight_peer.py"
SIGNALS = ("flight.phi", "flight.p", "flight.beta", "ihl.dut_x", "ihr.dut_x", "ohl.dut_x",
           "ohr.dut_x", "rud.dut_x")  # fmt: skip


def _external(tmp_path: Path, over: dict, name: str):
    io = f"udp://127.0.0.1:{free_udp_port()}"
    sets = [f"--set={k}={v}" for k, v in over.items() if not k.startswith("realtime.")]
    peer = subprocess.Popen([sys.executable, str(PEER), "mission-roll-pitch", "--io", io, *sets],
                            env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)  # fmt: skip
    try:
        out = twin.run("mission-roll-pitch", {**over, "realtime.io": io}, tmp_path / name)
    finally:
        log = peer.communicate(timeout=120)[0]
    assert peer.returncode == 0, log
    assert "twin finished: True" in log
    return out


@pytest.mark.slow
def test_without_exchange_delay_the_external_peer_is_the_built_in_mission(tmp_path):
    over = {"run.duration_s": 1.5, "realtime.input_delay_frames": 0}
    ext = _external(tmp_path, over, "ext")
    built = twin.run("mission-roll-pitch", {"run.duration_s": 1.5}, tmp_path / "built")
    assert ext.summary["status"] == built.summary["status"] == "completed"
    io = ext.summary["packet_io"]
    assert io["latency_frames"]["min"] == io["latency_frames"]["max"] == 0
    a, b = built.results.as_dict(), ext.results.as_dict()
    assert a.keys() == b.keys()
    differ = [k for k in a if not np.array_equal(a[k], b[k])]
    assert not differ, differ
    assert np.ptp(a["flight.phi"]) > 0.05  # the roll manoeuvre had begun


@pytest.mark.slow
def test_a_one_frame_exchange_delay_explains_what_differs(tmp_path):
    diff = {}
    for rate in (125.0, 250.0):
        over = {"run.duration_s": 2.0, "flight.rate_hz": rate}
        ext = _external(tmp_path, over, f"ext{rate:g}")
        assert ext.summary["packet_io"]["latency_frames"]["max"] == 1
        assert ext.summary["packet_io"]["latency_frames"]["min"] == 1
        built = twin.run("mission-roll-pitch", over, tmp_path / f"built{rate:g}")
        a, b = built.results, ext.results
        diff[rate] = {k: np.max(np.abs(np.asarray(a[k]) - np.asarray(b[k]))) for k in SIGNALS}
        if rate == 125.0:
            p_peak = np.max(np.abs(np.asarray(a["flight.p"])))
            assert 0.0 < diff[rate]["flight.phi"] <= 2.0 * p_peak / rate
    for k in SIGNALS:
        ratio = diff[250.0][k] / diff[125.0][k]
        assert 0.3 <= ratio <= 0.7, (k, ratio, diff[125.0][k], diff[250.0][k])
