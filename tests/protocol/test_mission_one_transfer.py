"""One mission transfer at a time per vehicle, across peers and links (as PX4).

Two MAVSDK-like clients drive the real LinkEndpoints on virtual wall time: while one
uploads or downloads, the other's MISSION_COUNT / MISSION_REQUEST_LIST / MISSION_CLEAR_ALL
gets MISSION_ACK DENIED and a STATUSTEXT, the first transfer completes untouched, and a
peer that goes silent frees the vehicle after the 5 s protocol timeout.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import Codec
from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.mission_store import MissionStore, TransferLock
from autopilot.mavlink.mission_transfer import BUSY_RESULT
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.mission_validation import validate_item, validate_plan
from tests.protocol.fake_gcs import VEHICLE, Gcs, Vehicle, make_vehicle, waypoint

ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
DENIED = mavlink2.MAV_MISSION_DENIED


class PeerGcs(Gcs):
    """A client with its own system id that, like a real one, reads only what is for it."""

    def __init__(self, sysid: int) -> None:
        super().__init__()
        self.codec = Codec(sysid, 190)
        self.sysid = sysid

    def on_frame(self, frame: bytes, now_us: int) -> None:
        for m in self.codec.feed(frame):
            if getattr(m, "target_system", 0) not in (0, self.sysid):
                continue
            self.received.append(m)
            if self.transfer is not None and not self.transfer.done:
                self.transfer.on_message(m, now_us)


def plan(n: int, lat_e7: int) -> list[MissionItem]:
    return [waypoint(i, 0, lat_e7) for i in range(n)]


def same(a: object, b: object) -> bool:
    return repr(a) == repr(b)  # NaN yaw params compare equal by repr


def second_link(a: Vehicle) -> Vehicle:
    ep = LinkEndpoint(1, 1, a.params, a.store, a.telemetry, validate_item, validate_plan)
    return Vehicle(ep, a.store, a.params, a.telemetry)


def step(pairs: list[tuple[Vehicle, list[Gcs]]], start_us: int, duration_us: int) -> int:
    """Advance every link and its clients together on one wall clock (10 ms steps)."""
    wall = start_us
    while wall < start_us + duration_us:
        wall += 10_000
        for veh, clients in pairs:
            for g in clients:
                g.tick(wall)
                for f in g.take():
                    veh.events.extend(veh.endpoint.receive(f, wall, wall))
            for f in veh.endpoint.outgoing(wall, wall):
                for g in clients:
                    g.on_frame(f, wall)
    return wall


def acks(g: Gcs) -> list[int]:
    return [m.type for m in g.of_type("MISSION_ACK")]


def busy_texts(g: Gcs) -> list[str]:
    return [m.text for m in g.of_type("STATUSTEXT") if "refused: busy" in m.text]


def test_second_link_upload_is_denied_and_the_first_completes() -> None:
    a = make_vehicle()
    b = second_link(a)
    ga, gb = PeerGcs(245), PeerGcs(246)
    first, second = plan(30, 450000000), plan(3, 460000000)
    ta = ga.upload(first, 0, 0)
    end = step([(a, [ga]), (b, [gb])], 0, 50_000)  # A's upload is under way
    assert a.endpoint.missions.uploading and not ta.done
    tb = gb.upload(second, 0, end)
    end = step([(a, [ga]), (b, [gb])], end, 5_000_000)
    assert tb.result == DENIED
    assert ta.result == ACCEPTED
    assert same(a.store.get(0), tuple(first))  # the refused upload changed nothing
    assert len(busy_texts(gb)) == 1 and "246/190" in busy_texts(gb)[0]
    assert b.endpoint.missions.refused_busy == 1
    # after A's transfer ended, B may upload
    tb = gb.upload(second, 0, end)
    step([(a, [ga]), (b, [gb])], end, 5_000_000)
    assert tb.result == ACCEPTED
    assert same(a.store.get(0), tuple(second))


def test_second_peer_on_the_same_link_is_denied_upload_download_and_clear() -> None:
    veh = make_vehicle()
    ga, gb = PeerGcs(245), PeerGcs(246)
    first = plan(20, 450000000)
    ta = ga.upload(first, 0, 0)
    end = step([(veh, [ga, gb])], 0, 50_000)
    gb.upload(plan(2, 460000000), 0, end)
    end = step([(veh, [ga, gb])], end, 20_000)
    gb.download(0, end)
    end = step([(veh, [ga, gb])], end, 20_000)
    gb.transfer = None  # the fake download does not read ACKs: stop its retries
    gb.send(mavlink2.MAVLink_mission_clear_all_message(*VEHICLE, 0))
    end = step([(veh, [ga, gb])], end, 5_000_000)
    assert acks(gb) == [DENIED, DENIED, DENIED]  # COUNT, REQUEST_LIST, CLEAR_ALL
    assert len(busy_texts(gb)) == 3
    assert ta.result == ACCEPTED and acks(ga) == [ACCEPTED]
    assert same(veh.store.get(0), tuple(first))


def test_upload_during_another_peers_download_is_denied() -> None:
    veh = make_vehicle()
    ga, gb = PeerGcs(245), PeerGcs(246)
    stored = plan(20, 450000000)
    ta = ga.upload(stored, 0, 0)
    end = step([(veh, [ga, gb])], 0, 5_000_000)
    assert ta.result == ACCEPTED
    d = ga.download(0, end)
    end = step([(veh, [ga, gb])], end, 30_000)
    assert veh.endpoint.missions.downloading and not d.done
    tb = gb.upload(plan(2, 460000000), 0, end)
    end = step([(veh, [ga, gb])], end, 5_000_000)
    assert tb.result == DENIED
    assert d.result == 0 and same(d.items, stored)
    # the download ended with its last item: B's retry goes through
    tb = gb.upload(plan(2, 460000000), 0, end)
    step([(veh, [ga, gb])], end, 5_000_000)
    assert tb.result == ACCEPTED


def test_a_vanished_peer_frees_the_vehicle_after_the_5_s_timeout() -> None:
    a = make_vehicle()
    b = second_link(a)
    ga, gb = PeerGcs(245), PeerGcs(246)
    old = plan(3, 440000000)
    ta = ga.upload(old, 0, 0)
    end = step([(a, [ga])], 0, 1_000_000)
    assert ta.result == ACCEPTED
    ta = ga.upload(plan(10, 450000000), 0, end)
    ta.stop_after = 4  # A answers items 0..3, then goes silent
    ta.resend_last_item = False
    start = end
    end = step([(a, [ga]), (b, [gb])], end, 4_000_000)  # item 3 came at ~start + 40 ms
    tb = gb.upload(plan(2, 460000000), 0, end)
    end = step([(a, [ga]), (b, [gb])], end, 200_000)
    assert tb.result == DENIED  # 4.2 s after A's last item: still A's
    # A's last progress at ~start + 40 ms; at + 5.04 s its upload is cancelled (PX4's
    # MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT = 5 s) and the lock freed
    end = step([(a, [ga]), (b, [gb])], end, start + 5_100_000 - end)
    assert mavlink2.MAV_MISSION_OPERATION_CANCELLED in acks(ga)
    assert same(a.store.get(0), tuple(old))  # the unfinished upload changed nothing
    second = plan(2, 460000000)
    tb = gb.upload(second, 0, end)
    step([(a, [ga]), (b, [gb])], end, 2_000_000)
    assert tb.result == ACCEPTED
    assert same(a.store.get(0), tuple(second))


def test_same_peer_restarts_its_own_upload() -> None:
    veh = make_vehicle()
    ga = PeerGcs(245)
    ga.upload(plan(20, 450000000), 0, 0)
    end = step([(veh, [ga])], 0, 50_000)
    t = ga.upload(plan(2, 460000000), 0, end)  # its own second COUNT: a restart, not busy
    step([(veh, [ga])], end, 2_000_000)
    assert t.result == ACCEPTED and len(veh.store.get(0)) == 2


def test_transfer_lock_table() -> None:
    lock = TransferLock()
    assert lock.acquire("a", 0, 5_000_000)
    assert lock.acquire("a", 100, 5_000_000)  # the holder again: still its
    assert not lock.acquire("b", 4_999_999, 5_000_000)  # touched at 100 µs: live
    lock.touch("a", 1_000_000)
    assert not lock.acquire("b", 5_999_999, 5_000_000)
    assert lock.acquire("b", 6_000_000, 5_000_000)  # 5 s after a's last touch: stale
    lock.release("a")  # a lost it: releasing does not free b's lock
    assert lock.holder == "b" and not lock.holds("a")
    lock.release("b")
    assert lock.holder is None


def test_each_store_has_its_own_lock_and_the_result_is_denied() -> None:
    assert BUSY_RESULT == DENIED
    assert MissionStore().transfer_lock is not MissionStore().transfer_lock
