"""Packet exchange with an external peer every frame (:mod:`twin.cosim.packets` over UDP).

At the start of frame ``n`` the twin exchanges with the peer (the sender of the latest valid
input) its outputs (``frame = n``, the state at ``n T``) and its inputs, held over the frame:

* **paced** (``realtime.pace``): it takes the latest input that has arrived, without waiting
  (frames with no new input hold the last one), then sends its outputs; an answer to them counts
  from frame ``n + 1``. No input for ``realtime.input_timeout_s`` is a communication loss: a
  ``comm_loss`` event trips every station's supervisor at once (a fault like any other), with
  the silence and the timeout in its trip-log entry.
* **lock-step** (no pacing): it sends its outputs, then waits for the input that answers frame
  ``n - realtime.input_delay_frames`` (``reply_to``; 0 is a sequential co-simulation, 1 what a
  paced run does when the peer keeps up); waiting longer than ``realtime.input_timeout_s`` is a
  communication loss, after which it no longer waits.

Before the clock starts the twin waits up to ``realtime.connect_timeout_s`` for the peer's first
packet. ``summary.json`` gets ``packet_io``: the address, packets in, out and rejected, the
loop's latency in frames (the frame an input was applied at less the frame it answered) and the
communication loss, if any.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from twin.core.errors import TwinError
from twin.cosim.packets import (
    FLAG_ESTOP,
    FLAG_FINAL,
    FLAG_RESET,
    SURFACE_ORDER,
    mission_input,
    mission_output,
    station_input,
    station_output,
)
from twin.cosim.udp import UdpEndpoint
from twin.engine.hooks import FrameHook
from twin.experiments.mission import PEER_FLIGHT_VALUES, ExternalFlightFrame
from twin.safety.slots import VS_CAUSE
from twin.sensors.slots import M_X

__all__ = ["MissionCodec", "PacketIO", "StationCodec"]


class StationCodec:
    """Inputs and outputs of air-load stations (``IBSI`` / ``IBSO``)."""

    def __init__(self, stations: tuple[str, ...]) -> None:
        self.stations = stations
        self.input = station_input(stations)
        self.output = station_output(stations)

    def outputs(self, exp: Any) -> list:
        out: list = []
        for i in range(len(self.stations)):
            *vals, cause = exp.live_outputs(i)
            out += [*vals, int(cause)]
        return out

    def apply(self, exp: Any, values: tuple) -> None:
        for i in range(len(self.stations)):
            force, dut, gain = values[3 + 3 * i : 6 + 3 * i]
            exp.set_external(i, force=force, dut_command=dut,
                             load_gain_n_m=None if math.isnan(gain) else gain)  # fmt: skip


class MissionCodec:
    """Inputs and outputs of the mission with an external flight simulator (``IBFI`` /
    ``IBFO``); the mission reads the latest frame through :meth:`flight_frame`."""

    def __init__(self, stations: tuple[str, ...]) -> None:
        self.stations = stations
        self.input = mission_input(stations)
        self.output = mission_output(stations)
        self.latest: ExternalFlightFrame | None = None

    def outputs(self, exp: Any) -> list:
        k = exp.k
        settle = exp.settle_steps
        # as the built-in exchange forms them (twin.experiments.mission)
        tf = (k - settle) * exp.dt if k >= settle else -(settle - k) * exp.dt
        positions = exp.pk.meas[:, M_X].copy()
        defl = exp.measured_deflections()
        out: list = [tf, *(defl[s] for s in SURFACE_ORDER)]
        for i in range(len(self.stations)):
            out += [float(positions[i]), float(positions[i] / exp.dut_arm[i]),
                    int(exp.pk.svs[i, VS_CAUSE])]  # fmt: skip
        return out

    def apply(self, exp: Any, values: tuple) -> None:
        n = len(PEER_FLIGHT_VALUES)
        flight = np.array(values[3 : 3 + n], dtype=float)
        cmds = values[3 + n : 6 + n]
        moments = np.array(values[6 + n : 6 + n + len(self.stations)], dtype=float)
        self.latest = ExternalFlightFrame(dict(zip(SURFACE_ORDER, cmds, strict=True)), moments,
                                          flight)  # fmt: skip

    def flight_frame(self) -> ExternalFlightFrame | None:
        return self.latest


class PacketIO(FrameHook):
    """The exchange hook (see the module).

    Parameters
    ----------
    codec : StationCodec or MissionCodec
    endpoint : UdpEndpoint
        Bound socket.
    frame_steps : int
        Physics steps per frame.
    dt : float
        Physics step [s].
    paced : bool
        The run is paced (take the latest input) or lock-step (wait for the answer).
    timeout_s, connect_timeout_s : float
        ``realtime.input_timeout_s`` and ``realtime.connect_timeout_s`` [s].
    delay_frames : int
        ``realtime.input_delay_frames`` (lock-step).
    notify : callable, optional
        Called with a line of progress (waiting for the peer, communication loss).
    """

    realtime = True

    def __init__(self, codec: Any, endpoint: UdpEndpoint, frame_steps: int, dt: float,
                 paced: bool, timeout_s: float, connect_timeout_s: float, delay_frames: int,
                 notify: Callable[[str], None] | None = None) -> None:  # fmt: skip
        self.codec = codec
        self.ep = endpoint
        self.frame_steps = frame_steps
        self.dt = dt
        self.paced = paced
        self.timeout_s = timeout_s
        self.connect_timeout_s = connect_timeout_s
        self.delay = delay_frames
        self.notify = notify or (lambda line: None)
        self.peer: tuple[str, int] | None = None
        self.seq = -1  # of the latest valid input
        self.reply_to = -1
        self.applied_seq = -1
        self.flags = 0
        self.pending: tuple | None = None  # the latest input not applied yet
        self.answers: dict[int, tuple] = {}  # lock-step: the latest input answering each frame
        self.last_rx = 0.0
        self.lost_at_s: float | None = None
        self.lost_silence_s = 0.0
        self.n_in = self.n_out = self.n_bad = 0
        self.latency: Counter[int] = Counter()  # frames -> inputs applied with that latency
        self.frame = 0

    # -- receiving ---------------------------------------------------------------------------
    def _take(self, data: bytes, sender: tuple[str, int]) -> None:
        values = self.codec.input.unpack(data)
        if values is None:
            self.n_bad += 1
            return
        self.n_in += 1
        seq = values[0]
        if self.seq >= 0 and seq <= self.seq:
            return  # late or repeated: the latest one counts
        self.seq, self.reply_to = seq, values[1]
        self.pending = values
        if not self.paced and self.lost_at_s is None:
            self.answers[values[1]] = values
        self.peer = sender
        self.last_rx = time.perf_counter()

    def _drain(self) -> None:
        while (got := self.ep.receive()) is not None:
            self._take(*got)

    def _wait(self, until: Callable[[], bool], timeout_s: float) -> bool:
        end = time.perf_counter() + timeout_s
        self._drain()
        while not until():
            left = end - time.perf_counter()
            if left <= 0.0:
                return False
            got = self.ep.receive(left)
            if got is not None:
                self._take(*got)
                self._drain()
        return True

    # -- the hook ----------------------------------------------------------------------------
    def start(self, exp: Any) -> None:
        self.notify(f"packet I/O on {self.ep.address}: waiting for the peer's first packet "
                    f"(up to {self.connect_timeout_s:g} s)")  # fmt: skip
        if not self._wait(lambda: self.pending is not None, self.connect_timeout_s):
            raise TwinError(
                f"no packet from a peer on {self.ep.address} within {self.connect_timeout_s:g} s "
                "(realtime.connect_timeout_s)"
            )

    def _send(self, exp: Any, flags: int = 0) -> None:
        if self.peer is None:
            return
        head = [self.frame, self.applied_seq, flags, exp.k * self.dt]
        self.ep.send(self.codec.output.pack(head + self.codec.outputs(exp)), self.peer)
        self.n_out += 1

    def _apply(self, exp: Any) -> None:
        values, self.pending = self.pending, None
        if values is None:
            return
        self.applied_seq = values[0]
        if values[1] >= 0:
            self.latency[self.frame - values[1]] += 1
        flags = values[2]
        if flags & FLAG_ESTOP and not self.flags & FLAG_ESTOP:
            exp.inject_event("estop")
        if flags & FLAG_RESET and not self.flags & FLAG_RESET:
            exp.inject_event("reset")
        self.flags = flags
        self.codec.apply(exp, values)

    def _lost(self, exp: Any, silence_s: float) -> None:
        self.lost_at_s = exp.k * self.dt
        self.lost_silence_s = silence_s
        exp.inject_event("comm_loss", -1, silence_s, self.timeout_s)
        self.notify(f"communication loss at t = {self.lost_at_s:.6g} s: no input for "
                    f"{silence_s * 1e3:.1f} ms")  # fmt: skip

    def before_chunk(self, exp: Any, n: int) -> None:
        self.frame = exp.k // self.frame_steps
        if self.paced or self.lost_at_s is not None:
            # a real-time frame: read the inputs, then write the outputs (the state at the
            # frame's start); an answer to this frame's outputs counts from the next frame
            self._drain()
            silence = time.perf_counter() - self.last_rx
            if self.lost_at_s is None and self.pending is None and silence > self.timeout_s:
                self._lost(exp, silence)
            self._apply(exp)
            self._send(exp)
            return
        self._send(exp)
        need = max(self.frame - self.delay, -1)  # frame 0 with a delay: the peer's first packet
        if self._wait(lambda: need in self.answers, self.timeout_s):
            self.pending = self.answers[need]  # exactly the answer to frame n - delay
            self.answers = {r: v for r, v in self.answers.items() if r > need}
        else:
            self.pending = None
            self._lost(exp, time.perf_counter() - self.last_rx)
        self._apply(exp)

    def finish(self, exp: Any, status: str) -> None:
        try:
            self.frame = exp.k // self.frame_steps
            self._send(exp, FLAG_FINAL)
        finally:
            self.ep.close()

    def summary(self) -> dict[str, Any]:
        lat = self.latency
        n = sum(lat.values())
        values = sorted(lat)
        cum = np.cumsum([lat[v] for v in values]) if n else np.zeros(0)

        def pct(q: float) -> int | None:
            return int(values[int(np.searchsorted(cum, q / 100.0 * n))]) if n else None

        out: dict[str, Any] = {
            "address": self.ep.address,
            "mode": "paced" if self.paced else f"lock-step, input delay {self.delay} frame(s)",
            "packets_in": self.n_in,
            "packets_out": self.n_out,
            "packets_rejected": self.n_bad,
            "latency_frames": {
                "n": n,
                "min": int(values[0]) if n else None,
                "p50": pct(50.0),
                "p99": pct(99.0),
                "max": int(values[-1]) if n else None,
                "histogram": {str(v): lat[v] for v in values},
            },
            "comm_loss": None,
        }
        if self.lost_at_s is not None:
            out["comm_loss"] = {"time_s": self.lost_at_s, "silence_s": self.lost_silence_s,
                                "timeout_s": self.timeout_s}  # fmt: skip
        return {"packet_io": out}
