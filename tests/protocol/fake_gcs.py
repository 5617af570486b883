"""Test doubles for the protocol tests: parameters, telemetry, a lossy link and a tiny GCS
that speaks the mission protocol the way MAVSDK's MavlinkMissionTransferClient does
(timeout 0.5 s; upload resends only MISSION_COUNT; download re-requests on timeout; a
repeated MISSION_COUNT restarts the download at seq 0 without clearing what it has).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import Codec, MAVLinkMessage
from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.events import Event
from autopilot.mavlink.mission_store import MissionStore
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.mission_validation import validate_item, validate_plan
from autopilot.params.registry import ParamDef, ParamStore

VEHICLE = (1, 1)
GCS = (245, 190)  # MAVSDK's own ids


def make_params(extra: int = 0) -> ParamStore:
    defs = [
        ParamDef("MIS_TAKEOFF_ALT", 2.5, 0.0, 100.0, "m", "takeoff altitude"),
        ParamDef("RTL_RETURN_ALT", 60.0, 0.0, 500.0, "m", "return altitude"),
        ParamDef("SYS_FAILURE_EN", 0, 0, 1, "", "failure injection", is_int=True),
        ParamDef("NAV_DLL_ACT", 2, 0, 7, "", "data link loss action", is_int=True),
        ParamDef("TST_NEG", -1, -100, 100, "", "negative int", is_int=True),
    ]
    defs += [ParamDef(f"TST_P{i:04d}", 0.0, -1.0, 1.0, "", "filler") for i in range(extra)]
    return ParamStore(defs)


class FakeTelemetry:
    """Builds a few telemetry messages; everything else is "not available"."""

    def __init__(self) -> None:
        self.home = True

    def supported(self) -> frozenset[int]:
        return frozenset(
            {
                mavlink2.MAVLINK_MSG_ID_HEARTBEAT,
                mavlink2.MAVLINK_MSG_ID_ATTITUDE,
                mavlink2.MAVLINK_MSG_ID_HOME_POSITION,
                mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
            }
        )

    def build(self, msg_id: int, sim_us: int) -> MAVLinkMessage | None:
        ms = sim_us // 1000
        if msg_id == mavlink2.MAVLINK_MSG_ID_HEARTBEAT:
            return mavlink2.MAVLink_heartbeat_message(13, 12, 1, 0, 3, 3)
        if msg_id == mavlink2.MAVLINK_MSG_ID_ATTITUDE:
            return mavlink2.MAVLink_attitude_message(ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if msg_id == mavlink2.MAVLINK_MSG_ID_HOME_POSITION and self.home:
            return mavlink2.MAVLink_home_position_message(
                450000000, 76000000, 250000, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0
            )
        if msg_id == mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            caps = 4 | 8 | 8192 | 16384 | 32768 | 2 | 128 | 256
            return mavlink2.MAVLink_autopilot_version_message(
                caps, 0x01000000, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 42
            )
        return None


@dataclass
class Vehicle:
    endpoint: LinkEndpoint
    store: MissionStore
    params: ParamStore
    telemetry: FakeTelemetry
    events: list[Event] = field(default_factory=list)


def make_vehicle(
    extra_params: int = 0,
    validate_item: Callable[[MissionItem], int] = validate_item,
    validate_plan: Callable[[int, tuple[MissionItem, ...]], tuple[int, str]] = validate_plan,
    frame_sink: Callable[[bytes], None] | None = None,
) -> Vehicle:
    store = MissionStore()
    params = make_params(extra_params)
    tel = FakeTelemetry()
    ep = LinkEndpoint(1, 1, params, store, tel, validate_item, validate_plan, frame_sink)
    return Vehicle(ep, store, params, tel)


def waypoint(
    seq: int, mission_type: int = 0, lat_e7: int = 450000000, alt_m: float = 10.0
) -> MissionItem:
    cmd = {0: 16, 1: 5003, 2: 5100}[mission_type]
    frame = 6 if mission_type == 0 else 5
    p1 = 0.5 if mission_type == 0 else (20.0 if mission_type == 1 else 0.0)
    return MissionItem(
        seq, frame, cmd, int(seq == 0), 1, p1, 1.0, 0.0, math.nan, lat_e7 + 1000 * seq,
        76000000 + 1000 * seq, alt_m, mission_type,
    )  # fmt: skip


class LossyLink:
    """Drops each frame with probability ``loss`` (seeded numpy Generator)."""

    def __init__(self, loss: float, rng: np.random.Generator) -> None:
        self.loss = loss
        self.rng = rng
        self.lost = 0
        self.passed = 0

    def carry(self, frames: list[bytes]) -> list[bytes]:
        out = []
        for f in frames:
            if self.loss > 0 and self.rng.random() < self.loss:
                self.lost += 1
            else:
                self.passed += 1
                out.append(f)
        return out


class Gcs:
    """Client side: a pymavlink codec plus optional MAVSDK-like transfer state machines."""

    def __init__(self, timeout_us: int = 500_000, retries: int | None = None) -> None:
        self.codec = Codec(*GCS)
        self.out: list[bytes] = []
        self.received: list[MAVLinkMessage] = []
        self.timeout_us = timeout_us
        self.retries = retries  # MAVSDK: 5; None: never give up (until the test deadline)
        self.transfer: _Transfer | None = None

    def send(self, msg: MAVLinkMessage) -> None:
        self.out.append(self.codec.encode(msg))

    def take(self) -> list[bytes]:
        out, self.out = self.out, []
        return out

    def on_frame(self, frame: bytes, now_us: int) -> None:
        for m in self.codec.feed(frame):
            self.received.append(m)
            if self.transfer is not None and not self.transfer.done:
                self.transfer.on_message(m, now_us)

    def tick(self, now_us: int) -> None:
        if self.transfer is not None and not self.transfer.done:
            self.transfer.on_tick(now_us)

    def of_type(self, name: str) -> list[MAVLinkMessage]:
        return [m for m in self.received if m.get_type() == name]

    def upload(self, items: list[MissionItem], mission_type: int, now_us: int = 0) -> Upload:
        t = Upload(self, items, mission_type)
        self.transfer = t
        t.start(now_us)
        return t

    def download(self, mission_type: int, now_us: int = 0) -> Download:
        t = Download(self, mission_type)
        self.transfer = t
        t.start(now_us)
        return t


class _Transfer:
    def __init__(self, gcs: Gcs, mission_type: int) -> None:
        self.gcs = gcs
        self.mission_type = mission_type
        self.done = False
        self.result: int | str | None = None
        self.deadline_us = 0
        self.tries = 0

    def _arm(self, now_us: int) -> None:
        self.deadline_us = now_us + self.gcs.timeout_us

    def _finish(self, result: int | str) -> None:
        self.done = True
        self.result = result

    def _retry_allowed(self) -> bool:
        return self.gcs.retries is None or self.tries < self.gcs.retries

    def start(self, now_us: int) -> None:
        raise NotImplementedError

    def on_message(self, m: MAVLinkMessage, now_us: int) -> None:
        raise NotImplementedError

    def on_tick(self, now_us: int) -> None:
        raise NotImplementedError


class Upload(_Transfer):
    """MAVSDK UploadWorkItem: COUNT (resent until the first request), answer requests."""

    def __init__(self, gcs: Gcs, items: list[MissionItem], mission_type: int) -> None:
        super().__init__(gcs, mission_type)
        self.items = items
        self.requested_any = False
        self.next_seq = 0
        self.stop_after: int | None = None  # simulate a client that goes away mid-upload
        self.resend_last_item = True  # recover a lost final ACK (MAVSDK would time out)

    def _send_count(self) -> None:
        self.gcs.send(
            mavlink2.MAVLink_mission_count_message(*VEHICLE, len(self.items), self.mission_type)
        )
        self.tries += 1

    def start(self, now_us: int) -> None:
        self._arm(now_us)
        self._send_count()

    def _send_item(self, seq: int) -> None:
        it = self.items[seq]
        self.gcs.send(
            mavlink2.MAVLink_mission_item_int_message(
                *VEHICLE, it.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type,
            )
        )  # fmt: skip
        self.tries += 1

    def on_message(self, m: MAVLinkMessage, now_us: int) -> None:
        t = m.get_type()
        if t == "MISSION_REQUEST_INT" and m.mission_type == self.mission_type:
            if self.stop_after is not None and m.seq >= self.stop_after:
                return
            self.requested_any = True
            if m.seq > self.next_seq:
                return  # MAVSDK: "sequence incorrect", ignored
            if m.seq < self.next_seq:
                if not self._retry_allowed():
                    self._finish("timeout")
                    return
            else:
                self.tries = 0
            self._arm(now_us)
            self.next_seq = m.seq + 1
            self._send_item(m.seq)
        elif t == "MISSION_ACK" and m.mission_type == self.mission_type:
            self._finish(m.type)

    def on_tick(self, now_us: int) -> None:
        if now_us < self.deadline_us:
            return
        if not self._retry_allowed():
            self._finish("timeout")
            return
        self._arm(now_us)
        if not self.requested_any:
            self._send_count()
        elif self.resend_last_item and self.next_seq == len(self.items):
            self._send_item(len(self.items) - 1)
        else:
            self.tries += 1


class Download(_Transfer):
    """MAVSDK DownloadWorkItem, including its restart-on-COUNT behaviour."""

    def __init__(self, gcs: Gcs, mission_type: int) -> None:
        super().__init__(gcs, mission_type)
        self.items: list[MissionItem] = []
        self.expected: int | None = None
        self.next_seq = 0

    def _request_list(self) -> None:
        self.gcs.send(mavlink2.MAVLink_mission_request_list_message(*VEHICLE, self.mission_type))
        self.tries += 1

    def _request_item(self) -> None:
        self.gcs.send(
            mavlink2.MAVLink_mission_request_int_message(*VEHICLE, self.next_seq, self.mission_type)
        )
        self.tries += 1

    def _ack(self) -> None:
        self.gcs.send(mavlink2.MAVLink_mission_ack_message(*VEHICLE, 0, self.mission_type))

    def start(self, now_us: int) -> None:
        self._arm(now_us)
        self._request_list()

    def on_message(self, m: MAVLinkMessage, now_us: int) -> None:
        t = m.get_type()
        if t == "MISSION_COUNT" and m.mission_type == self.mission_type:
            if m.count == 0:
                self._ack()
                self._finish(0)
                return
            self._arm(now_us)
            self.next_seq = 0  # as MAVSDK: restart, but keep what was received
            self.tries = 0
            self.expected = m.count
            self._request_item()
        elif t == "MISSION_ITEM_INT" and m.mission_type == self.mission_type:
            self._arm(now_us)
            if m.seq != self.next_seq or self.expected is None:
                return
            self.items.append(
                MissionItem(
                    m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2,
                    m.param3, m.param4, m.x, m.y, m.z, m.mission_type,
                )
            )  # fmt: skip
            if m.seq + 1 == self.expected:
                self._ack()
                self._finish(0)
            else:
                self.next_seq += 1
                self.tries = 0
                self._request_item()

    def on_tick(self, now_us: int) -> None:
        if now_us < self.deadline_us:
            return
        if not self._retry_allowed():
            self._finish("timeout")
            return
        self._arm(now_us)
        if self.expected is None:
            self._request_list()
        else:
            self._request_item()


def run(
    vehicle: Vehicle,
    gcs: Gcs,
    start_us: int,
    duration_us: int,
    up: LossyLink | None = None,
    down: LossyLink | None = None,
    dt_us: int = 10_000,
    sim_per_wall: int = 1,
    until: Callable[[], bool] | None = None,
) -> int:
    """Step both sides on virtual time; returns the wall time reached.

    Sim time runs ``sim_per_wall`` times faster than wall time (a speed-up).
    """
    ep = vehicle.endpoint
    wall = start_us
    end = start_us + duration_us
    while wall < end:
        wall += dt_us
        sim = wall * sim_per_wall
        gcs.tick(wall)
        frames = gcs.take()
        for f in up.carry(frames) if up else frames:
            vehicle.events.extend(ep.receive(f, sim, wall))
        frames = ep.outgoing(sim, wall)
        for f in down.carry(frames) if down else frames:
            gcs.on_frame(f, wall)
        if until is not None and until():
            break
    return wall
