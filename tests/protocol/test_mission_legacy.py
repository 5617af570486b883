"""The mission protocol in the peer's own form, as PX4's mission manager speaks it.

A legacy client (DroneKit, old ground stations) answers only MISSION_REQUEST with
MISSION_ITEM (float degrees); MAVSDK answers a legacy MISSION_REQUEST with MISSION_ACK
UNSUPPORTED ("use the INT form") and keeps its upload going. Both must complete.
"""

from __future__ import annotations

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.mission_transfer import item_legacy_message
from autopilot.msg.mission_item import MissionItem
from tests.protocol.fake_gcs import VEHICLE, Gcs, LossyLink, Upload, make_vehicle, run, waypoint

ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED


class LegacyUpload(Upload):
    """A DroneKit-like uploader: ignores MISSION_REQUEST_INT, answers MISSION_REQUEST."""

    def on_message(self, m: mavlink2.MAVLink_message, now_us: int) -> None:
        t = m.get_type()
        if t == "MISSION_REQUEST" and m.mission_type == self.mission_type:
            self.requested_any = True
            self.next_seq = m.seq + 1
            self._arm(now_us)
            self.gcs.send(item_legacy_message(self.items[m.seq], VEHICLE))
        elif t == "MISSION_ACK" and m.mission_type == self.mission_type:
            self._finish(m.type)


class NackingUpload(Upload):
    """MAVSDK's UploadWorkItem: a legacy MISSION_REQUEST gets MISSION_ACK UNSUPPORTED."""

    def on_message(self, m: mavlink2.MAVLink_message, now_us: int) -> None:
        if m.get_type() == "MISSION_REQUEST":
            self.gcs.send(
                mavlink2.MAVLink_mission_ack_message(
                    *VEHICLE, mavlink2.MAV_MISSION_UNSUPPORTED, self.mission_type
                )
            )
            return
        super().on_message(m, now_us)


def _start(gcs: Gcs, t: Upload, now_us: int = 0) -> Upload:
    gcs.transfer = t
    t.start(now_us)
    return t


def _plan(n: int) -> list[MissionItem]:
    return [waypoint(i) for i in range(n)]


def test_legacy_client_upload_completes_in_legacy_form() -> None:
    veh, gcs = make_vehicle(), Gcs()
    items = _plan(8)
    t = _start(gcs, LegacyUpload(gcs, items, 0))
    end = run(veh, gcs, 0, 30_000_000, until=lambda: t.done)
    assert t.result == ACCEPTED
    stored = veh.store.get(0)
    # frame 6 (GLOBAL_RELATIVE_ALT_INT) travels as its legacy twin 3 and is kept as sent
    assert [(it.seq, it.command, it.frame) for it in stored] == [(it.seq, 16, 3) for it in items]
    # legacy x/y are float32 degrees: at 45 deg one ulp is 2^-18 deg = 38 degE7, so the
    # round trip is exact to half an ulp (19 degE7, ~2 cm); at 7.6 deg, 2^-21 deg = 5 degE7
    for got, sent in zip(stored, items, strict=True):
        assert abs(got.x - sent.x) <= 19 and abs(got.y - sent.y) <= 3
    # the first request went out as INT, unanswered; after 250 ms it was asked again in the
    # legacy form and answered; every later request is legacy, none INT
    assert [m.seq for m in gcs.of_type("MISSION_REQUEST_INT")] == [0]
    assert [m.seq for m in gcs.of_type("MISSION_REQUEST")] == list(range(8))
    assert veh.endpoint.missions.legacy_fallbacks == 1
    # a second upload from the same peer is asked in its form from the first request
    gcs.received.clear()
    t2 = _start(gcs, LegacyUpload(gcs, _plan(3), 0), end)
    run(veh, gcs, end, 30_000_000, until=lambda: t2.done)
    assert t2.result == ACCEPTED
    assert gcs.of_type("MISSION_REQUEST_INT") == []
    assert [m.seq for m in gcs.of_type("MISSION_REQUEST")] == [0, 1, 2]


def test_legacy_client_download_gets_mission_item_in_degrees() -> None:
    veh, gcs = make_vehicle(), Gcs()
    items = _plan(3)
    t = _start(gcs, LegacyUpload(gcs, items, 0))
    end = run(veh, gcs, 0, 30_000_000, until=lambda: t.done)
    gcs.transfer = None
    gcs.received.clear()
    gcs.send(mavlink2.MAVLink_mission_request_list_message(*VEHICLE, 0))
    for seq in range(3):
        gcs.send(mavlink2.MAVLink_mission_request_message(*VEHICLE, seq, 0))
    run(veh, gcs, end, 100_000)
    (count,) = gcs.of_type("MISSION_COUNT")
    assert count.count == 3
    got = gcs.of_type("MISSION_ITEM")
    assert [m.seq for m in got] == [0, 1, 2]
    assert gcs.of_type("MISSION_ITEM_INT") == []
    # degE7 450000000 + 1000 seq -> 45.0000 + 0.0001 seq degrees (float32 on the wire)
    for m, it in zip(got, items, strict=True):
        assert abs(m.x - it.x * 1e-7) < 1e-5 and abs(m.y - it.y * 1e-7) < 1e-5


def test_mavsdk_nack_of_a_legacy_request_switches_back_to_int() -> None:
    # the first MISSION_REQUEST_INT is lost, so the retry tries the legacy form; MAVSDK NACKs
    # it with UNSUPPORTED, which must not end the upload: the vehicle asks again in INT
    veh, gcs = make_vehicle(), Gcs()
    items = _plan(5)
    t = _start(gcs, NackingUpload(gcs, items, 0))

    class DropFirstRequest(LossyLink):
        def carry(self, frames: list[bytes]) -> list[bytes]:
            out = []
            for f in frames:
                if self.lost == 0 and f[7:10] == (51).to_bytes(3, "little"):
                    self.lost += 1  # MISSION_REQUEST_INT (id 51): the first one is lost
                    continue
                out.append(f)
            return out

    down = DropFirstRequest(0.0, np.random.default_rng(0))
    run(veh, gcs, 0, 30_000_000, None, down, until=lambda: t.done)
    assert down.lost == 1
    assert t.result == ACCEPTED
    assert len(veh.store.get(0)) == 5
    assert [m.seq for m in gcs.of_type("MISSION_REQUEST")] == [0]  # one legacy try
    assert not veh.endpoint.missions.uploading


def test_mavsdk_like_upload_under_loss_never_sees_a_cancel() -> None:
    for seed in range(5):
        rng = np.random.default_rng(seed)
        up, down = LossyLink(0.25, rng), LossyLink(0.25, rng)
        veh, gcs = make_vehicle(), Gcs()
        t = _start(gcs, NackingUpload(gcs, _plan(15), 0))
        run(veh, gcs, 0, 60_000_000, up, down, until=lambda t=t: t.done)
        assert t.result == ACCEPTED, seed
        assert len(veh.store.get(0)) == 15
