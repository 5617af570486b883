"""The UDP link's peer gate and exclusive ports (issue 11, items 1 and 3).

PeerGate runs on a fake wall clock (integer microseconds). The runner's drain is driven
in-process with the sans-I/O endpoint of the protocol tests and a fake datagram
transport, so the whole path "datagram -> gate -> codec -> confirm -> send address" is
exercised without sockets; one test binds real loopback sockets for the port check.
"""

from __future__ import annotations

import asyncio
import errno
import socket
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, cast

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import Codec
from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.events import CommandRequest, Event
from autopilot.mavlink.signing import MessageSigning
from autopilot.sitl.runner import LOCKSTEP_IDLE_LOOK_NS, LOCKSTEP_LOOK_NS, Runner, RunOptions
from autopilot.sitl.transport import (
    PEER_TIMEOUT_US,
    LinkAddress,
    PeerGate,
    PortInUseError,
    UdpLink,
)
from tests.protocol.fake_gcs import make_params, make_vehicle

DEFAULT = ("127.0.0.1", 14540)
A = ("127.0.0.1", 40001)
B = ("127.0.0.1", 40002)
S = 1_000_000  # us per s


def test_gate_sends_to_the_default_until_a_valid_frame_confirms_a_peer() -> None:
    g = PeerGate(DEFAULT)
    assert g.admit(B, 0, 0)  # no peer yet: anyone may be parsed...
    assert g.peer == DEFAULT and not g.confirmed  # ...but that alone moves nothing
    g.confirm(A, 10)
    assert (g.peer, g.confirmed, g.peer_changes) == (A, True, 1)


def test_gate_drops_and_counts_other_senders_while_the_peer_is_alive() -> None:
    g = PeerGate(DEFAULT)
    g.confirm(A, 0)
    assert g.admit(A, 100, 1 * S)
    for t_us in (0, 1 * S, PEER_TIMEOUT_US - 1):  # alive: heard less than 5 s ago
        assert not g.admit(B, 30, t_us)
    assert (g.foreign_datagrams, g.foreign_bytes) == (3, 90)
    g.confirm(B, 2 * S)  # even a caller that parsed B's frame cannot move the peer
    assert g.peer == A and g.peer_changes == 1


def test_each_valid_frame_keeps_the_peer_alive() -> None:
    g = PeerGate(DEFAULT)
    g.confirm(A, 0)
    g.confirm(A, 4 * S)  # heard again at 4 s: alive until 9 s
    assert not g.admit(B, 1, 8 * S)
    assert g.admit(B, 1, 9 * S)
    assert g.peer_changes == 1  # confirming the same peer is not a change


def test_after_the_timeout_a_new_valid_sender_takes_the_link() -> None:
    g = PeerGate(DEFAULT)
    g.confirm(A, 0)
    assert g.alive(PEER_TIMEOUT_US - 1) and not g.alive(PEER_TIMEOUT_US)
    assert g.admit(B, 10, PEER_TIMEOUT_US)  # a candidate: parsed, not yet the peer
    assert g.peer == A
    g.confirm(B, PEER_TIMEOUT_US)
    assert (g.peer, g.peer_changes) == (B, 2)
    assert not g.admit(A, 10, PEER_TIMEOUT_US + 1)  # now the old peer is the foreigner
    assert g.foreign_datagrams == 1


def test_gate_refuses_a_zero_timeout() -> None:
    with pytest.raises(ValueError, match="timeout"):
        PeerGate(DEFAULT, 0)


# ---- the runner's drain: gate + codec + send address, in-process ---------------------


@dataclass
class FakeDatagramTransport:
    sent: list[tuple[bytes, tuple[str, int]]] = field(default_factory=list)

    def sendto(self, data: bytes, addr: tuple[str, int]) -> None:
        self.sent.append((data, addr))

    def get_extra_info(self, name: str) -> Any:
        return ("127.0.0.1", 14580)

    def close(self) -> None:
        pass


@dataclass
class FakeVehicle:
    """What Runner._service_links uses of a Vehicle, around the protocol tests' endpoint."""

    endpoint: LinkEndpoint
    events: list[Event] = field(default_factory=list)
    now_us: int = 0
    signing: MessageSigning = field(default_factory=lambda: MessageSigning(make_params()))
    ulog: None = None
    config: Any = field(default_factory=lambda: SimpleNamespace(seed=1))
    log: Any = field(default_factory=lambda: SimpleNamespace(retain_rows=0, flush=lambda: None))

    @property
    def links(self) -> list[LinkEndpoint]:
        return [self.endpoint]

    def set_wall_time(self, wall_us: int) -> None:
        pass

    def receive(self, link_index: int, data: bytes, wall_us: int) -> None:
        self.events.extend(self.endpoint.receive(data, self.now_us, wall_us))


def make_link(timeout_us: int = PEER_TIMEOUT_US) -> tuple[Runner, UdpLink, FakeVehicle, Any]:
    veh = FakeVehicle(make_vehicle().endpoint)
    runner = Runner(cast(Any, veh), RunOptions(gcs_link=False, quiet=True))
    link = UdpLink(LinkAddress("127.0.0.1", 14580, *DEFAULT), timeout_us)
    transport = FakeDatagramTransport()
    link.connection_made(cast(Any, transport))
    runner.links.append(link)
    return runner, link, veh, transport


def frame(msg: mavlink2.MAVLink_message, sysid: int = 245) -> bytes:
    return Codec(sysid, 190).encode(msg)


def arm(sysid: int = 245) -> bytes:
    return frame(mavlink2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0), sysid)


def heartbeat(sysid: int = 245) -> bytes:
    return frame(mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3), sysid)


def arms(veh: FakeVehicle) -> int:
    return sum(isinstance(e, CommandRequest) and e.command == 400 for e in veh.events)


def test_junk_and_empty_datagrams_take_no_peer() -> None:
    runner, link, _veh, tr = make_link()
    for junk in (b"", b"\x00" * 10, b"\xfd\x09\x00\x00\x00" + b"\x01" * 12):
        link.datagram_received(junk, B)
    runner._service_links()
    assert link.peer == DEFAULT and not link.peer_seen
    assert tr.sent and all(addr == DEFAULT for _, addr in tr.sent)  # heartbeat to 14540


def test_a_valid_frame_confirms_the_peer_and_others_are_dropped_unparsed() -> None:
    runner, link, veh, tr = make_link()
    link.datagram_received(heartbeat(), A)
    runner._service_links()
    assert link.peer == A
    tr.sent.clear()
    # the hijack of issue 11: empty, junk, a HEARTBEAT and an arm from other sysids
    for data in (b"", b"junk", heartbeat(sysid=77), arm(sysid=77), arm(sysid=245)):
        link.datagram_received(data, B)
    frames_in = veh.endpoint.frames_in
    runner._service_links()
    assert arms(veh) == 0 and veh.endpoint.frames_in == frames_in  # never parsed
    assert link.foreign_datagrams == 5
    assert link.foreign_bytes == 4 + len(heartbeat(77)) + 2 * len(arm())
    assert link.peer == A and all(addr == A for _, addr in tr.sent)
    link.datagram_received(arm(), A)  # the peer itself is still served
    runner._service_links()
    assert arms(veh) == 1


def test_a_silent_peer_is_replaced_by_the_next_valid_sender() -> None:
    runner, link, veh, _tr = make_link(timeout_us=1)  # any wall-clock gap is past it
    link.datagram_received(heartbeat(), A)
    runner._service_links()
    link.datagram_received(b"junk", B)  # A is gone, but junk does not take the link
    runner._service_links()
    assert link.peer == A
    link.datagram_received(arm(sysid=77), B)
    runner._service_links()
    assert link.peer == B and arms(veh) == 1 and link.gate.peer_changes == 2


def test_lockstep_looks_often_only_while_a_peer_is_alive() -> None:
    runner, link, _veh, _tr = make_link()
    assert runner.look_period_ns(0) == LOCKSTEP_IDLE_LOOK_NS  # nobody there: 2 ms looks
    link.datagram_received(heartbeat(), A)
    wall = runner._service_links()
    assert runner.look_period_ns(wall) == LOCKSTEP_LOOK_NS < LOCKSTEP_IDLE_LOOK_NS
    assert runner.look_period_ns(wall + PEER_TIMEOUT_US) == LOCKSTEP_IDLE_LOOK_NS  # gone


def test_mavlink1_frames_claim_an_idle_link_but_are_not_executed() -> None:
    # pymavlink sends MAVLink 1 until it hears v2: such a client must get our telemetry
    runner, link, veh, _tr = make_link()
    v1 = mavlink2.MAVLink(None, srcSystem=245, srcComponent=190)
    msg = mavlink2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    link.datagram_received(bytes(msg.pack(v1, force_mavlink1=True)), A)
    runner._service_links()
    assert link.peer == A and arms(veh) == 0 and veh.endpoint.codec.v1_frames == 1


def test_link_report_names_the_counters() -> None:
    runner, link, _veh, _tr = make_link()
    link.datagram_received(heartbeat(), A)
    link.datagram_received(b"xx", B)
    runner._service_links()
    (line,) = runner.link_report()
    assert line == (
        "hexsitl: API link: peer 127.0.0.1:40001 (1 taken), foreign_datagrams 1 (2 B) "
        "dropped, bad_frames 0, mavlink1_frames 0 dropped"
    )


def test_link_stats_for_links_json() -> None:
    runner, link, _veh, _tr = make_link()
    link.datagram_received(heartbeat(), A)
    link.datagram_received(b"xyz", B)
    runner._service_links()
    (stats,) = runner.link_stats()
    assert stats == {
        "link": "API",
        "local_port": 14580,  # what the (fake) socket reports
        "peer": "127.0.0.1:40001",
        "peer_changes": 1,
        "foreign_datagrams": 1,
        "foreign_bytes": 3,
        "send_errors": 0,
        "frames_in": 1,
        "bad_frames": 0,
        "unknown_frames": 0,
        "mavlink1_frames": 0,
    }


# ---- exclusive ports (real loopback sockets) -------------------------------------------


def test_a_taken_port_raises_port_in_use_naming_it() -> None:
    async def bind_twice() -> tuple[int, PortInUseError]:
        first = await UdpLink.open(LinkAddress("127.0.0.1", 0, *DEFAULT))
        port = first.local_port
        try:
            with pytest.raises(PortInUseError) as err:
                await UdpLink.open(LinkAddress("127.0.0.1", port, *DEFAULT))
        finally:
            first.close()
        return port, err.value

    port, exc = asyncio.run(bind_twice())
    assert (exc.host, exc.port) == ("127.0.0.1", port)
    assert exc.errno == errno.EADDRINUSE
    assert exc.strerror == f"UDP 127.0.0.1:{port} is in use"


def test_the_link_socket_does_not_share_its_port() -> None:
    # SO_REUSEADDR on both sides would let a second socket bind; ours sets it on neither
    async def bound_port() -> int:
        link = await UdpLink.open(LinkAddress("127.0.0.1", 0, *DEFAULT))
        port = link.local_port
        try:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                with pytest.raises(OSError):
                    s.bind(("127.0.0.1", port))
        finally:
            link.close()
        return port

    assert asyncio.run(bound_port()) > 0


def test_links_listen_on_loopback_unless_told_otherwise() -> None:
    """Only this host reaches a default vehicle; ``--bind`` picks another local address."""
    assert RunOptions().bind_host == "127.0.0.1"

    async def bound(options: RunOptions) -> list[str]:
        runner = Runner(cast(Any, FakeVehicle(make_vehicle().endpoint)), options)
        await runner.open_links()
        try:
            return [link.bound_host for link in runner.links]
        finally:
            for link in runner.links:
                link.close()

    opts = RunOptions(api_local_port=0, gcs_local_port=0, quiet=True)
    assert asyncio.run(bound(opts)) == ["127.0.0.1", "127.0.0.1"]
    other = RunOptions(api_local_port=0, gcs_link=False, bind_host="127.0.0.2", quiet=True)
    assert asyncio.run(bound(other)) == ["127.0.0.2"]
