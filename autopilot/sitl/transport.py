"""Thin asyncio UDP adapter: one exclusive socket per MAVLink link, and whom it answers.

Like PX4 SITL, each link sends from a fixed local port to a default remote port
(14540 for the API link, 14550 for the GCS link) until a peer speaks. Unlike a naive
"reply to the last sender", the peer is kept by a :class:`PeerGate`: a sender becomes the
peer only once one of its datagrams held a valid MAVLink frame (the endpoint's codec
checks the CRC; the transport does not parse), and while that peer is alive (a valid
frame within :data:`PEER_TIMEOUT_US` of wall time) datagrams from any other address are
counted and dropped unparsed. All protocol logic lives in the sans-I/O endpoint.

The socket is bound without SO_REUSEADDR, so a second vehicle on the same port fails at
start (:class:`PortInUseError`) instead of sharing the port with the first.
"""

from __future__ import annotations

import asyncio
import errno
import socket
from collections import deque
from dataclasses import dataclass

PEER_TIMEOUT_US = 5_000_000
"""Wall time without a valid frame after which the peer is presumed gone and another
sender may take the link: 5 s, MAVSDK's connection timeout (its heartbeat timeout is 3 s,
so a MAVSDK client that stops for 5 s has already dropped the link itself), half of PX4's
data-link-loss default COM_DL_LOSS_T = 10 s. Wall time, so any speed-up is safe."""

Address = tuple[str, int]


@dataclass(frozen=True, slots=True)
class LinkAddress:
    """Where a link listens (local) and whom it talks to before a peer shows up (remote)."""

    local_host: str
    local_port: int
    remote_host: str
    remote_port: int


class PortInUseError(OSError):
    """The link's local UDP port is bound by another socket (another vehicle?)."""

    def __init__(self, host: str, port: int) -> None:
        super().__init__(errno.EADDRINUSE, f"UDP {host}:{port} is in use")
        self.host = host
        self.port = port


class PeerGate:
    """Sans-I/O peer choice of one link, on wall time in integer microseconds.

    ``admit`` says whether a datagram from ``addr`` may be parsed at all; ``confirm`` is
    called by whoever parsed it when it held a valid frame, and only then may the send
    address change. Before the first valid frame the link sends to its default address.
    """

    __slots__ = (
        "_heard_us",
        "confirmed",
        "foreign_bytes",
        "foreign_datagrams",
        "peer",
        "peer_changes",
        "timeout_us",
    )

    def __init__(self, default: Address, timeout_us: int = PEER_TIMEOUT_US) -> None:
        if timeout_us <= 0:
            raise ValueError(f"peer timeout {timeout_us} us must be > 0")
        self.peer: Address = default
        """Where frames go: the default remote until a peer is confirmed, then that peer
        (kept after it goes silent, until another valid sender takes over)."""
        self.confirmed = False
        self.timeout_us = timeout_us
        self._heard_us = 0
        self.foreign_datagrams = 0
        """Datagrams dropped unparsed because another peer was alive."""
        self.foreign_bytes = 0
        self.peer_changes = 0
        """How often the send address moved to a newly confirmed peer (the first included)."""

    def alive(self, wall_us: int) -> bool:
        """A confirmed peer heard a valid frame less than ``timeout_us`` ago."""
        return self.confirmed and wall_us - self._heard_us < self.timeout_us

    def admit(self, addr: Address, size: int, wall_us: int) -> bool:
        """May a datagram of ``size`` bytes from ``addr`` be parsed now? No (and counted)
        while a different peer is alive; yes from the peer itself and, while no peer is
        alive, from anyone (a candidate: it becomes the peer only through ``confirm``)."""
        if addr == self.peer or not self.alive(wall_us):
            return True
        self.foreign_datagrams += 1
        self.foreign_bytes += size
        return False

    def confirm(self, addr: Address, wall_us: int) -> None:
        """A datagram from ``addr`` held at least one valid MAVLink frame: it is the peer
        (again) and alive from ``wall_us``. Ignored while another peer is alive."""
        if addr != self.peer or not self.confirmed:
            if addr != self.peer and self.alive(wall_us):
                return  # not admitted; a caller that parsed it anyway gains nothing
            self.peer = addr
            self.confirmed = True
            self.peer_changes += 1
        self._heard_us = wall_us


class UdpLink(asyncio.DatagramProtocol):
    """Receives datagrams, tagged with their source, into a queue and sends frames to
    the gate's peer. The runner drains ``inbox`` through :meth:`admit` and
    :meth:`confirm`; this class never parses."""

    def __init__(self, address: LinkAddress, peer_timeout_us: int = PEER_TIMEOUT_US) -> None:
        self.address = address
        self.gate = PeerGate((address.remote_host, address.remote_port), peer_timeout_us)
        self.inbox: deque[tuple[bytes, Address]] = deque()
        self.send_errors = 0
        self._transport: asyncio.DatagramTransport | None = None

    @classmethod
    async def open(cls, address: LinkAddress, peer_timeout_us: int = PEER_TIMEOUT_US) -> UdpLink:
        """Bind the link's socket exclusively (no SO_REUSEADDR); :class:`PortInUseError`
        when the port is taken, OSError naming the address for any other bind failure."""
        loop = asyncio.get_running_loop()
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        try:
            sock.bind((address.local_host, address.local_port))
        except OSError as exc:
            sock.close()
            if exc.errno == errno.EADDRINUSE:
                raise PortInUseError(address.local_host, address.local_port) from None
            raise OSError(
                exc.errno,
                f"cannot bind UDP {address.local_host}:{address.local_port}: {exc.strerror}",
            ) from None
        sock.setblocking(False)
        link = cls(address, peer_timeout_us)
        await loop.create_datagram_endpoint(lambda: link, sock=sock)
        return link

    @property
    def peer(self) -> Address:
        return self.gate.peer

    @property
    def peer_seen(self) -> bool:
        return self.gate.confirmed

    @property
    def foreign_datagrams(self) -> int:
        return self.gate.foreign_datagrams

    @property
    def foreign_bytes(self) -> int:
        return self.gate.foreign_bytes

    @property
    def local_port(self) -> int:
        if self._transport is None:
            return self.address.local_port
        return int(self._transport.get_extra_info("sockname")[1])

    @property
    def bound_host(self) -> str:
        """The address the socket listens on (its sockname), as the kernel reports it."""
        if self._transport is None:
            return self.address.local_host
        return str(self._transport.get_extra_info("sockname")[0])

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = transport  # type: ignore[assignment]

    def datagram_received(self, data: bytes, addr: tuple[str | object, int]) -> None:
        self.inbox.append((data, (str(addr[0]), int(addr[1]))))

    def admit(self, data: bytes, addr: Address, wall_us: int) -> bool:
        """See :meth:`PeerGate.admit`."""
        return self.gate.admit(addr, len(data), wall_us)

    def confirm(self, addr: Address, wall_us: int) -> None:
        """See :meth:`PeerGate.confirm`."""
        self.gate.confirm(addr, wall_us)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable while no client listens: normal for an idle SITL link.
        self.send_errors += 1

    def send(self, frames: list[bytes]) -> None:
        if self._transport is None or not frames:
            return
        peer = self.gate.peer
        for frame in frames:
            try:
                self._transport.sendto(frame, peer)
            except OSError:
                self.send_errors += 1

    def stats(self) -> dict[str, object]:
        """Counters for the exit line and run logs."""
        g = self.gate
        return {
            "peer": f"{g.peer[0]}:{g.peer[1]}" if g.confirmed else None,
            "peer_changes": g.peer_changes,
            "foreign_datagrams": g.foreign_datagrams,
            "foreign_bytes": g.foreign_bytes,
            "send_errors": self.send_errors,
        }

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport = None
