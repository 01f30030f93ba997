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
from dataclasses import dataclass, field

from twin.config.inputs import parse_udp_address
from twin.cosim.packets import station_input, station_output
from twin.cosim.udp import receive_from_twin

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

    def hello() -> None:  # until the twin answers
        nonlocal seq
        sock.sendto(inp.pack([seq, -1, 0, 0.0, 0.0, nan]), (host, port))
        res.sent += 1
        seq += 1

    try:
        for values in receive_from_twin(sock, out, address, timeout_s, hello):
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
