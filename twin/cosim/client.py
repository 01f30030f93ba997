"""A peer that drives an air-load station over UDP and closes a loop through the twin: force
references in, load-cell force out (``scripts/udp_station_client.py``).

The outer loop is an integrator on the force error, once per frame, ``F_cmd += g (F_target -
F_meas)``: on top of the twin's own 10 kHz force loop it takes the station to ``F_target``
whatever the force loop's steady-state error. With the default ``g = 0.1`` its time constant is
about ten frames, slower than the force loop (a rise of about 3.5 ms, [AL] Fig. 12a) and the
loop's latency of one or two frames. Every input answers the latest output (``reply_to``), so
the twin counts the loop's latency in frames.
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass, field

from twin.config.inputs import parse_udp_address
from twin.core.errors import TwinError
from twin.cosim.packets import station_input, station_output

#: how long a peer waits for the twin's first packet [s] (a first run compiles its loop)
START_TIMEOUT_S = 300.0

__all__ = ["ClientResult", "run_station_client"]


@dataclass
class ClientResult:
    """What the client saw: outputs received, inputs sent, the last measured force [N] and
    the frame of each output with its load-cell force [N]."""

    received: int = 0
    sent: int = 0
    last_force_n: float = 0.0
    frames: list[int] = field(default_factory=list)
    forces_n: list[float] = field(default_factory=list)
    final: bool = False


def run_station_client(address: str, target_n: float, gain: float = 0.1,
                       stop_after_s: float | None = None, station: str = "ema",
                       timeout_s: float = 30.0) -> ClientResult:  # fmt: skip
    """Drive the station ``station`` of a twin listening on ``address`` (``udp://HOST:PORT``)
    towards ``target_n`` [N] until its final packet (or ``timeout_s`` [s] of silence); with
    ``stop_after_s`` [s of simulated time] the client falls silent from then on (a
    communication loss, for the twin to detect) and only listens."""
    host, port = parse_udp_address(address)
    inp, out = station_input((station,)), station_output((station,))
    f_idx = out.index[f"{station}.load_cell_force_n"] - 1  # unpack drops the magic
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.1)
    res = ClientResult()
    seq = 0
    f_cmd = 0.0
    nan = float("nan")
    try:
        last = time.monotonic()
        got_any = False
        while True:
            if res.received == 0:  # hello until the twin answers
                sock.sendto(inp.pack([seq, -1, 0, 0.0, 0.0, nan]), (host, port))
                res.sent += 1
                seq += 1
            try:
                data, _ = sock.recvfrom(65507)
            except TimeoutError:
                # the twin may still be starting (loading or compiling its loop): longer
                wait = timeout_s if got_any else max(timeout_s, START_TIMEOUT_S)
                if time.monotonic() - last > wait:
                    msg = f"no packet from the twin on {address} for {timeout_s:g} s"
                    raise TwinError(msg) from None
                continue
            values = out.unpack(data)
            if values is None:
                continue
            last = time.monotonic()
            got_any = True
            frame, _, flags, t = values[:4]
            f_meas = values[f_idx]
            res.received += 1
            res.frames.append(frame)
            res.forces_n.append(f_meas)
            res.last_force_n = f_meas
            if flags & 1:
                res.final = True
                return res
            if stop_after_s is not None and t >= stop_after_s:
                continue  # silent: the twin must notice
            f_cmd += gain * (target_n - f_meas)
            sock.sendto(inp.pack([seq, frame, 0, f_cmd, 0.0, nan]), (host, port))
            res.sent += 1
            seq += 1
    finally:
        sock.close()
