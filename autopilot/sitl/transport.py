"""Thin asyncio UDP adapter: one socket per MAVLink link, replies to the last sender.

Like PX4 SITL, each link sends from a fixed local port to a default remote port
(14540 for the API link, 14550 for the GCS link) until a peer speaks; from then on it
answers the address the last datagram came from. All protocol logic lives in the
sans-I/O endpoint; this class only moves bytes.
"""

from __future__ import annotations

import asyncio
import socket
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class LinkAddress:
    """Where a link listens (local) and whom it talks to before a peer shows up (remote)."""

    local_host: str
    local_port: int
    remote_host: str
    remote_port: int


class UdpLink(asyncio.DatagramProtocol):
    """Receives datagrams into a queue and sends frames to the current peer."""

    def __init__(self, address: LinkAddress) -> None:
        self.address = address
        self.peer: tuple[str, int] = (address.remote_host, address.remote_port)
        self.peer_seen = False
        self.inbox: deque[bytes] = deque()
        self.send_errors = 0
        self._transport: asyncio.DatagramTransport | None = None

    @classmethod
    async def open(cls, address: LinkAddress) -> UdpLink:
        loop = asyncio.get_running_loop()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        try:
            sock.bind((address.local_host, address.local_port))
        except OSError as exc:
            sock.close()
            raise OSError(
                f"cannot bind UDP {address.local_host}:{address.local_port}: {exc.strerror}"
            ) from None
        sock.setblocking(False)
        link = cls(address)
        await loop.create_datagram_endpoint(lambda: link, sock=sock)
        return link

    @property
    def local_port(self) -> int:
        if self._transport is None:
            return self.address.local_port
        return int(self._transport.get_extra_info("sockname")[1])

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str | object, int]) -> None:
        self.inbox.append(data)
        self.peer = (str(addr[0]), int(addr[1]))
        self.peer_seen = True

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable while no client listens: normal for an idle SITL link.
        self.send_errors += 1

    def send(self, frames: list[bytes]) -> None:
        if self._transport is None or not frames:
            return
        for frame in frames:
            try:
                self._transport.sendto(frame, self.peer)
            except OSError:
                self.send_errors += 1

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport = None
