"""A UDP endpoint on a named bind address (loopback unless another address is named)."""

from __future__ import annotations

import select
import socket

from twin.config.inputs import parse_udp_address
from twin.core.errors import TwinError

__all__ = ["UdpEndpoint"]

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
