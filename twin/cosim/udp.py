"""A UDP endpoint on a named bind address (loopback unless another address is named)."""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Callable, Iterator
from typing import Any

from twin.config.inputs import parse_udp_address
from twin.core.errors import TwinError

__all__ = ["START_TIMEOUT_S", "UdpEndpoint", "receive_from_twin"]

#: how long a peer waits for the twin's first packet [s] (a first run compiles its loop)
START_TIMEOUT_S = 300.0

MAX_PACKET = 65507  # the largest UDP payload over IPv4


class UdpEndpoint:
    """A bound, non-blocking UDP socket.

    Parameters
    ----------
    address : str
        ``udp://HOST:PORT`` (HOST an IPv4 address; PORT 0 picks a free port) or ``udp://PORT``
        for 127.0.0.1 (:func:`twin.config.inputs.parse_udp_address`).
    """

    def __init__(self, address: str) -> None:
        try:
            host, port = parse_udp_address(address)
        except ValueError as e:
            raise TwinError(f"{address!r}: {e}") from None
        self.sock = sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((host, port))
        except OSError as e:
            sock.close()
            raise TwinError(f"cannot bind {address}: {e.strerror or e}") from None
        sock.setblocking(False)
        self.host, self.port = sock.getsockname()
        self.address = f"udp://{self.host}:{self.port}"

    def receive(self, timeout_s: float = 0.0) -> tuple[bytes, tuple[str, int]] | None:
        """The next datagram and its sender, waiting at most ``timeout_s`` [s] (None if none)."""
        if timeout_s > 0.0:
            ready, _, _ = select.select([self.sock], [], [], timeout_s)
            if not ready:
                return None
        try:
            return self.sock.recvfrom(MAX_PACKET)
        except (BlockingIOError, InterruptedError):
            return None
        except ConnectionRefusedError:  # an ICMP port-unreachable of an earlier send
            return None

    def send(self, data: bytes, to: tuple[str, int]) -> None:
        try:
            self.sock.sendto(data, to)
        except (BlockingIOError, ConnectionRefusedError):
            pass  # a full buffer or a peer gone: UDP drops it, as the network would

    def close(self) -> None:
        self.sock.close()


def receive_from_twin(sock: socket.socket, layout: Any, address: str, timeout_s: float,
                      hello: Callable[[], None]) -> Iterator[list]:  # fmt: skip
    """The twin's packets of ``layout`` as they arrive on ``sock`` (a socket with a short
    timeout), unpacked; packets of another layout are skipped. Until the first one arrives
    ``hello()`` is called before each wait (the peer announces itself) and the wait may last
    :data:`START_TIMEOUT_S` (the twin may still be loading or compiling its loop); after it,
    ``timeout_s`` [s] of silence ends the exchange with :class:`TwinError`."""
    last = time.monotonic()
    got_any = False
    while True:
        if not got_any:
            hello()
        try:
            data, _ = sock.recvfrom(65507)
        except TimeoutError:
            wait = timeout_s if got_any else max(timeout_s, START_TIMEOUT_S)
            if time.monotonic() - last > wait:
                msg = f"no packet from the twin on {address} for {timeout_s:g} s"
                raise TwinError(msg) from None
            continue
        values = layout.unpack(data)
        if values is None:
            continue
        last = time.monotonic()
        got_any = True
        yield values
