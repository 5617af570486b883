"""A pymavlink ground station on a plain UDP socket for the mission reliability tests.

It uploads and downloads with its own wall-time retries and no retry limit (the test's
deadline is the limit), so it survives a lossy link where MAVSDK's five tries would make a
test flaky; it remembers every message it received, to assert on ACKs and STATUSTEXTs.
"""

from __future__ import annotations

import math
import socket
import time
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

VEHICLE = (1, 1)
# Near PX4 SITL's default home (47.397742 N, 8.545594 E): a short, valid plan.
HOME_LAT_E7, HOME_LON_E7 = 473977420, 85455940


def plan_items(n: int, offset_e7: int = 0) -> list[tuple[Any, ...]]:
    """``n`` waypoints (frame 6, MAV_CMD_NAV_WAYPOINT) as MISSION_ITEM_INT fields after
    the target ids: values exact in float32 so a round trip compares equal."""
    return [
        (i, 6, 16, int(i == 0), 1, 0.5, 1.0, 0.0, math.nan,
         HOME_LAT_E7 + offset_e7 + 200 * i, HOME_LON_E7 + 300 * i, 10.0 + i, 0)
        for i in range(n)
    ]  # fmt: skip


def item_key(m: Any) -> tuple[Any, ...]:
    """The fields that define a stored item (NaN as a string, so equal to itself)."""
    vals = (m.seq, m.frame, m.command, m.autocontinue, m.param1, m.param2, m.param3,
            m.param4, m.x, m.y, m.z, m.mission_type)  # fmt: skip
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in vals)


class Peer:
    """One ground station: binds ``port``, talks to whoever sends it the vehicle's frames."""

    def __init__(self, port: int, sysid: int, compid: int = 190) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.02)
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.sysid = sysid
        self.vehicle_addr: tuple[str, int] | None = None
        self.received: list[Any] = []

    def close(self) -> None:
        self.sock.close()

    def send(self, msg: Any) -> None:
        assert self.vehicle_addr is not None, "no frame heard from the vehicle yet"
        self.sock.sendto(msg.pack(self.mav), self.vehicle_addr)

    def poll(self, timeout_s: float = 0.02) -> list[Any]:
        """Messages for us (or broadcast) that arrived within ``timeout_s``."""
        out: list[Any] = []
        end = time.monotonic() + timeout_s
        while True:
            try:
                data, addr = self.sock.recvfrom(65536)
            except TimeoutError:
                data = b""
            if data:
                self.vehicle_addr = addr
                for m in self.mav.parse_buffer(data) or []:
                    if getattr(m, "target_system", 0) in (0, self.sysid):
                        out.append(m)
            if time.monotonic() >= end:
                break
        self.received.extend(out)
        return out

    def wait_heartbeat(self, timeout_s: float = 10.0) -> None:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if any(m.get_type() == "HEARTBEAT" for m in self.poll(0.1)):
                return
        raise AssertionError("no HEARTBEAT from the vehicle")

    def of_type(self, name: str) -> list[Any]:
        return [m for m in self.received if m.get_type() == name]

    # ---- transfers -----------------------------------------------------------------------

    def start_upload(self, items: list[tuple[Any, ...]]) -> None:
        self.send(mavlink2.MAVLink_mission_count_message(*VEHICLE, len(items), 0))

    def answer(self, items: list[tuple[Any, ...]], msgs: list[Any], upto: int | None) -> int:
        """Send the items requested in ``msgs`` (below ``upto``); the ACK type, or -1."""
        for m in msgs:
            t = m.get_type()
            if t == "MISSION_REQUEST_INT" and m.mission_type == 0 and m.seq < len(items):
                if upto is None or m.seq < upto:
                    self.send(mavlink2.MAVLink_mission_item_int_message(*VEHICLE, *items[m.seq]))
            elif t == "MISSION_ACK" and m.mission_type == 0:
                return int(m.type)
        return -1

    def upload(self, items: list[tuple[Any, ...]], timeout_s: float = 15.0) -> int:
        """A full upload with retries: COUNT again while no request came, the last item
        again while no ACK came (the vehicle re-requests the others itself)."""
        end = time.monotonic() + timeout_s
        self.start_upload(items)
        requested = False
        last_send = time.monotonic()
        while time.monotonic() < end:
            msgs = self.poll(0.05)
            if any(m.get_type() == "MISSION_REQUEST_INT" for m in msgs):
                requested = True
                last_send = time.monotonic()
            result = self.answer(items, msgs, None)
            if result >= 0:
                return result
            if time.monotonic() - last_send > 0.5:
                last_send = time.monotonic()
                if not requested:
                    self.start_upload(items)
                else:
                    self.send(mavlink2.MAVLink_mission_item_int_message(*VEHICLE, *items[-1]))
        raise AssertionError(f"upload of {len(items)} items: no ACK within {timeout_s} s")

    def download(self, timeout_s: float = 15.0) -> list[Any]:
        """MISSION_REQUEST_LIST, then each item, re-asking after 0.3 s without an answer."""
        end = time.monotonic() + timeout_s
        count: int | None = None
        got: dict[int, Any] = {}
        asked = 0.0
        while time.monotonic() < end:
            if count is not None and len(got) == count:
                self.send(mavlink2.MAVLink_mission_ack_message(*VEHICLE, 0, 0))
                return [got[i] for i in range(count)]
            if time.monotonic() - asked > 0.3:
                asked = time.monotonic()
                if count is None:
                    self.send(mavlink2.MAVLink_mission_request_list_message(*VEHICLE, 0))
                else:
                    seq = min(set(range(count)) - set(got))
                    self.send(mavlink2.MAVLink_mission_request_int_message(*VEHICLE, seq, 0))
            for m in self.poll(0.02):
                t = m.get_type()
                if t == "MISSION_COUNT" and m.mission_type == 0 and count is None:
                    count = m.count
                    asked = 0.0  # ask for item 0 at once
                elif t == "MISSION_ITEM_INT" and m.mission_type == 0 and count is not None:
                    got.setdefault(m.seq, m)
                    asked = 0.0
                elif t == "MISSION_ACK" and m.mission_type == 0:
                    raise AssertionError(f"download refused: MISSION_ACK {m.type}")
        raise AssertionError(f"download: {len(got)} of {count} items within {timeout_s} s")
