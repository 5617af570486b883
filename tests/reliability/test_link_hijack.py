"""Link hijack (issue 11): another local socket cannot take a connected client's link.

Real vehicle process, real loopback sockets, real time (speed-up 1, so frames per wall
second are the vehicle's telemetry rates). A pymavlink client connects and heartbeats;
a second socket sends empty datagrams, junk and valid frames of other sysids (HEARTBEAT,
COMMAND_LONG arm in MAVLink 2 and 1) while the client is alive. The client must keep
>= 90 % of its frame rate, the vehicle must not arm, the attacker must hear nothing, and
every attacking datagram must be counted in the exit line. Once the client has been silent past the
peer timeout (5 s wall), a new sender with a valid frame takes the link.
"""

from __future__ import annotations

import re
import socket
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.sitl.transport import PEER_TIMEOUT_US
from tests.integration.vehicle_process import start_vehicle

pytestmark = pytest.mark.integration

PHASE_S = 2.0  # baseline and attack windows: whole seconds, so each 1 Hz stream counts alike
ATTACK_PERIOD_S = 0.004  # ~250 datagrams/s from the attacker
ARMED = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
REPORT_RE = re.compile(r"API link: peer (\S+) \((\d+) taken\), foreign_datagrams (\d+) \((\d+) B\)")


class Client:
    """A pymavlink (v2 codec) endpoint on a plain UDP socket, counting what it hears."""

    def __init__(self, sock: socket.socket, sysid: int) -> None:
        self.sock = sock
        self.sock.setblocking(False)
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=190)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.frames = 0
        self.armed_seen = False

    def heartbeat(self) -> bytes:
        msg = mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, 8, 0, 0, 4, 3)
        return bytes(msg.pack(self.mav))

    def arm(self, mavlink1: bool = False) -> bytes:
        msg = mavlink2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        return bytes(msg.pack(self.mav, force_mavlink1=mavlink1))

    def drain(self) -> int:
        """Read every waiting datagram; frames decoded now."""
        n = 0
        while True:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                return n
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == "BAD_DATA":
                    continue
                n += 1
                if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                    self.armed_seen |= bool(m.base_mode & ARMED)
        return n


def count_for(client: Client, seconds: float, each: float, action: object) -> int:
    """Frames the client hears in ``seconds`` of wall time, calling ``action`` every
    ``each`` seconds (a heartbeat, an attack burst)."""
    frames = 0
    end = time.monotonic() + seconds
    next_act = time.monotonic()
    while (now := time.monotonic()) < end:
        if now >= next_act:
            action()  # type: ignore[operator]
            next_act += each
        frames += client.drain()
        time.sleep(0.001)
    return frames


def test_a_second_socket_cannot_steal_the_link(tmp_path: Path) -> None:
    with (
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as cs,
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as xs,
    ):
        cs.bind(("127.0.0.1", 0))
        xs.bind(("127.0.0.1", 0))
        attacker_port = xs.getsockname()[1]
        vp = start_vehicle(tmp_path, speedup="1", client_port=cs.getsockname()[1])
        try:
            vehicle = ("127.0.0.1", vp.api_local_port)
            client, attacker = Client(cs, 245), Client(xs, 77)
            cs.sendto(client.heartbeat(), vehicle)  # the client connects
            count_for(client, 0.5, 1.0, lambda: None)  # settle: streams started
            last_beat = [0.0]

            def beat() -> None:
                cs.sendto(client.heartbeat(), vehicle)
                last_beat[0] = time.monotonic()

            baseline = count_for(client, PHASE_S, 1.0, beat)
            kinds = [
                b"",
                b"\x00junk\xff" * 8,
                attacker.heartbeat(),
                attacker.arm(),
                attacker.arm(mavlink1=True),
                client.arm(),  # a valid arm carrying the client's own sysid
            ]
            sent = [0]

            def attack() -> None:
                xs.sendto(kinds[sent[0] % len(kinds)], vehicle)
                sent[0] += 1
                if time.monotonic() - last_beat[0] >= 1.0:
                    beat()

            attacked = count_for(client, PHASE_S, ATTACK_PERIOD_S, attack)
            attacker_heard = attacker.drain()
            # the client falls silent past the peer timeout; then a valid frame takes over
            silent_s = PEER_TIMEOUT_US / 1e6 + 0.3
            count_for(client, silent_s, 1.0, lambda: None)
            xs.sendto(attacker.heartbeat(), vehicle)
            taken = count_for(attacker, 0.5, 1.0, lambda: None)
            client.drain()  # what reached the client before the switch
            client_after = count_for(client, 0.3, 1.0, lambda: None)
        finally:
            rc = vp.stop()
        console = vp.console()
    assert rc == 0, console
    rate0, rate1 = baseline / PHASE_S, attacked / PHASE_S
    print(
        f"\nlink hijack: baseline {rate0:.0f} frames/s, under attack {rate1:.0f} frames/s "
        f"({100 * rate1 / rate0:.0f} %) with {sent[0]} foreign datagrams "
        f"({sent[0] / PHASE_S:.0f}/s); after {silent_s:.1f} s of silence the new peer "
        f"heard {taken / 0.5:.0f} frames/s"
    )
    assert rate0 > 50, console  # ~115 default telemetry frames/s at speed-up 1
    assert rate1 >= 0.9 * rate0, console
    assert not client.armed_seen and not attacker.armed_seen, "the vehicle armed"
    assert attacker_heard == 0  # not a single frame went to the attacker while the client lived
    assert taken > 20 and client_after == 0, console  # the link moved to the new peer
    m = REPORT_RE.search(console)
    assert m is not None, console
    foreign, foreign_bytes = int(m[3]), int(m[4])
    assert foreign == sent[0], console  # every attacking datagram counted, none parsed
    assert foreign_bytes == sum(len(kinds[i % len(kinds)]) for i in range(sent[0]))
    assert m[1] == f"127.0.0.1:{attacker_port}" and m[2] == "2", console
