"""Mission, fence and rally transfer between a LinkEndpoint and a MAVSDK-like client."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.events import MissionCleared, MissionSetCurrent, MissionStored
from autopilot.mavlink.mission_store import MissionStore, plan_id
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.mission_validation import validate_item, validate_plan
from tests.protocol.fake_gcs import (
    VEHICLE,
    Gcs,
    LossyLink,
    Upload,
    Vehicle,
    make_vehicle,
    run,
    waypoint,
)

ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED


def plan(n: int, mission_type: int = 0, lat_e7: int = 450000000) -> list[MissionItem]:
    return [waypoint(i, mission_type, lat_e7) for i in range(n)]


def same(a: object, b: object) -> bool:
    """Equality of plans where NaN params (yaw "keep heading") count as equal."""
    return repr(a) == repr(b)


def upload(
    veh: Vehicle,
    gcs: Gcs,
    items: list[MissionItem],
    mission_type: int = 0,
    start_us: int = 0,
    sim_per_wall: int = 1,
) -> tuple[Upload, int]:
    """Run one upload over a lossless link; returns the transfer and the wall time reached."""
    t = gcs.upload(items, mission_type, start_us)
    end = run(veh, gcs, start_us, 60_000_000, until=lambda: t.done, sim_per_wall=sim_per_wall)
    return t, end


def test_upload_then_download_lossless() -> None:
    veh, gcs = make_vehicle(), Gcs()
    items = plan(20)
    t, end = upload(veh, gcs, items)
    assert t.result == ACCEPTED
    assert same(veh.store.get(0), tuple(items))
    assert same(veh.events, [MissionStored(0, tuple(items))])
    # exactly one request per item and one final ACK, nothing re-requested
    assert [m.seq for m in gcs.of_type("MISSION_REQUEST_INT")] == list(range(20))
    assert len(gcs.of_type("MISSION_ACK")) == 1
    assert veh.endpoint.missions.requests_resent == 0
    d = gcs.download(0, end)
    end = run(veh, gcs, end, 10_000_000, until=lambda: d.done)
    run(veh, gcs, end, 10_000)  # deliver the client's final ACK
    assert d.result == 0
    assert same(d.items, items)
    assert not veh.endpoint.missions.downloading  # our ACK closed it


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_upload_and_download_20_items_survive_20_percent_loss(seed: int) -> None:
    rng = np.random.default_rng(seed)
    up, down = LossyLink(0.2, rng), LossyLink(0.2, rng)
    veh, gcs = make_vehicle(), Gcs()
    items = plan(20)
    t = gcs.upload(items, 0)
    end = run(veh, gcs, 0, 60_000_000, up, down, until=lambda: t.done)
    assert t.result == ACCEPTED
    assert same(veh.store.get(0), tuple(items))
    assert [type(e) for e in veh.events] == [MissionStored]
    assert up.lost > 0 and down.lost > 0
    assert veh.endpoint.missions.requests_resent > 0  # the vehicle's timer carried it
    d = gcs.download(0, end)
    run(veh, gcs, end, 60_000_000, up, down, until=lambda: d.done)
    assert d.result == 0
    assert same(d.items, items)  # complete, in order, no duplicate from a resent COUNT


def test_retries_run_on_wall_time_not_sim_time() -> None:
    # Sim time 1000x faster than wall time: 20 items over a lossless link take 20 round
    # trips of 10 ms wall each; a sim-time retry timer (250 ms) would fire every tick.
    veh, gcs = make_vehicle(), Gcs()
    t, _ = upload(veh, gcs, plan(20), sim_per_wall=1000)
    assert t.result == ACCEPTED
    assert veh.endpoint.missions.requests_resent == 0


def test_client_stops_midway_leaves_previous_mission() -> None:
    veh, gcs = make_vehicle(), Gcs()
    old = plan(3)
    _, end = upload(veh, gcs, old)
    gcs.received.clear()
    t = gcs.upload(plan(10, lat_e7=460000000), 0, end)
    t.stop_after = 4  # the client answers items 0..3 and then goes silent
    t.resend_last_item = False
    run(veh, gcs, end, 10_000_000)
    # item 4 requested once, then re-requested every 250 ms until 5 s without progress:
    # at 0.25, 0.50, ... 4.75 s = 19 re-requests; at 5.0 s the upload is cancelled
    assert [m.seq for m in gcs.of_type("MISSION_REQUEST_INT")] == [0, 1, 2, 3] + [4] * 20
    acks = gcs.of_type("MISSION_ACK")
    assert [a.type for a in acks] == [mavlink2.MAV_MISSION_OPERATION_CANCELLED]
    assert "timed out" in gcs.of_type("STATUSTEXT")[0].text
    assert same(veh.store.get(0), tuple(old))
    assert not veh.endpoint.missions.uploading


def test_invalid_item_nacks_and_keeps_previous_mission() -> None:
    veh, gcs = make_vehicle(), Gcs()
    old = plan(2)
    _, end = upload(veh, gcs, old)
    bad = plan(5)
    bad[3] = MissionItem(3, 10, 16, 0, 1, 0, 0, 0, 0, 450000000, 76000000, 5.0)  # TERRAIN
    t, _ = upload(veh, gcs, bad, start_us=end)
    assert t.result == mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
    assert same(veh.store.get(0), tuple(old))
    assert "Plan item 3 rejected: UNSUPPORTED_FRAME" in gcs.of_type("STATUSTEXT")[0].text
    # items after the bad one were never requested
    assert max(m.seq for m in gcs.of_type("MISSION_REQUEST_INT")) == 3


def test_plan_validator_refusal_sends_its_text() -> None:
    def refuse(mission_type: int, items: tuple[MissionItem, ...]) -> tuple[int, str]:
        return mavlink2.MAV_MISSION_DENIED, "Plan too far from home"

    veh, gcs = make_vehicle(validate_plan=refuse), Gcs()
    t, _ = upload(veh, gcs, plan(3))
    assert t.result == mavlink2.MAV_MISSION_DENIED
    assert veh.store.get(0) == ()
    assert gcs.of_type("STATUSTEXT")[0].text == "Plan too far from home"
    assert veh.events == []


def test_fence_and_rally_uploads_are_stored_per_type() -> None:
    veh, gcs = make_vehicle(), Gcs()
    mission, fence, rally = plan(2, 0), plan(1, 1), plan(2, 2)
    end = 0
    for items, mtype in ((mission, 0), (fence, 1), (rally, 2)):
        t, end = upload(veh, gcs, items, mtype, end)
        assert t.result == ACCEPTED
    assert same(veh.store.get(0), tuple(mission))
    assert same(veh.store.get(1), tuple(fence))
    assert same(veh.store.get(2), tuple(rally))
    # every request carried its mission_type
    assert sorted({m.mission_type for m in gcs.of_type("MISSION_REQUEST_INT")}) == [0, 1, 2]
    assert [e.mission_type for e in veh.events if isinstance(e, MissionStored)] == [0, 1, 2]


def test_fence_polygon_with_missing_vertex_is_refused() -> None:
    veh, gcs = make_vehicle(), Gcs()
    poly = [
        MissionItem(i, 5, 5001, 0, 1, 4.0, 0, 0, 0, 450000000 + i, 76000000, 0.0, 1)
        for i in range(3)  # p1 announces 4 vertices, 3 are sent
    ]
    t, _ = upload(veh, gcs, poly, 1)
    assert t.result == mavlink2.MAV_MISSION_INVALID_PARAM1
    assert veh.store.get(1) == ()


def test_clear_all_and_count_zero_clear() -> None:
    veh, gcs = make_vehicle(), Gcs()
    _, end = upload(veh, gcs, plan(3))
    veh.events.clear()
    gcs.send(mavlink2.MAVLink_mission_clear_all_message(*VEHICLE, 0))
    end = run(veh, gcs, end, 50_000)
    assert veh.store.get(0) == ()
    assert veh.events == [MissionCleared(0)]
    assert gcs.of_type("MISSION_ACK")[-1].type == ACCEPTED
    _, end = upload(veh, gcs, plan(2, 2), 2, end)
    veh.events.clear()
    gcs.send(mavlink2.MAVLink_mission_count_message(*VEHICLE, 0, 2))
    run(veh, gcs, end, 50_000)
    assert veh.store.get(2) == ()
    assert veh.events == [MissionCleared(2)]


def test_new_count_restarts_upload() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_mission_count_message(*VEHICLE, 5, 0))
    end = run(veh, gcs, 0, 20_000)
    gcs.upload(plan(2), 0, end)  # a second COUNT before any item
    t = gcs.transfer
    assert t is not None
    run(veh, gcs, end, 5_000_000, until=lambda: t.done)
    assert t.result == ACCEPTED
    assert len(veh.store.get(0)) == 2


def test_lost_final_ack_is_repeated_for_a_resent_last_item() -> None:
    veh, gcs = make_vehicle(), Gcs()
    _, end = upload(veh, gcs, plan(2))
    acks_before = len(gcs.of_type("MISSION_ACK"))
    it = plan(2)[1]
    gcs.send(
        mavlink2.MAVLink_mission_item_int_message(
            *VEHICLE, 1, it.frame, it.command, 0, 1, it.param1, it.param2, it.param3,
            it.param4, it.x, it.y, it.z, 0,
        )
    )  # fmt: skip
    run(veh, gcs, end, 50_000)
    acks = gcs.of_type("MISSION_ACK")
    assert len(acks) == acks_before + 1 and acks[-1].type == ACCEPTED
    assert [type(e) for e in veh.events] == [MissionStored]  # stored once, not twice


def test_legacy_mission_item_converts_degrees_to_degE7() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_mission_count_message(*VEHICLE, 2, 0))
    end = run(veh, gcs, 0, 20_000)
    gcs.send(
        mavlink2.MAVLink_mission_item_message(
            *VEHICLE, 0, 3, 16, 1, 1, 0, 0, 0, math.nan, 45.1234567, 7.6543210, 20.0, 0
        )
    )
    gcs.send(
        mavlink2.MAVLink_mission_item_message(
            *VEHICLE, 1, 2, 178, 0, 1, 1, 5.0, -1, 0, math.nan, math.nan, math.nan, 0
        )
    )
    run(veh, gcs, end, 50_000)
    wp, speed = veh.store.get(0)
    # 45.1234567 deg * 1e7 = 451234567 (float32 on the wire rounds it to the nearest
    # representable value, 45.12345886 -> 451234589)
    assert abs(wp.x - 451234567) <= 30 and abs(wp.y - 76543210) <= 30
    assert wp.frame == 3
    assert (speed.command, speed.x, speed.y) == (178, 0, 0)  # NaN x/y of a DO item -> 0


def test_legacy_mission_request_is_answered_with_mission_item() -> None:
    veh, gcs = make_vehicle(), Gcs()
    _, end = upload(veh, gcs, plan(2))
    gcs.send(mavlink2.MAVLink_mission_request_list_message(*VEHICLE, 0))
    gcs.send(mavlink2.MAVLink_mission_request_message(*VEHICLE, 1, 0))
    run(veh, gcs, end, 20_000)
    (item,) = gcs.of_type("MISSION_ITEM")
    assert item.seq == 1
    assert item.frame == 3  # GLOBAL_RELATIVE_ALT_INT (6) -> GLOBAL_RELATIVE_ALT (3)
    assert item.x == pytest.approx(45.0001, abs=1e-6)  # (450000000 + 1000) * 1e-7


def test_request_out_of_range_gets_invalid_sequence() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_mission_request_int_message(*VEHICLE, 3, 0))
    run(veh, gcs, 0, 20_000)
    assert gcs.of_type("MISSION_ACK")[0].type == mavlink2.MAV_MISSION_INVALID_SEQUENCE


def test_download_count_resent_only_until_first_request() -> None:
    veh, gcs = make_vehicle(), Gcs()
    _, end = upload(veh, gcs, plan(2))
    gcs.received.clear()
    gcs.send(mavlink2.MAVLink_mission_request_list_message(*VEHICLE, 0))
    end = run(veh, gcs, end, 1_100_000)  # no request: COUNT at 0, 0.5 s and 1.0 s
    assert len(gcs.of_type("MISSION_COUNT")) == 3
    gcs.send(mavlink2.MAVLink_mission_request_int_message(*VEHICLE, 0, 0))
    run(veh, gcs, end, 3_000_000)
    assert len(gcs.of_type("MISSION_COUNT")) == 3  # no COUNT after a request
    assert len(gcs.of_type("MISSION_ITEM_INT")) == 1


def test_set_current_in_range_emits_event() -> None:
    veh, gcs = make_vehicle(), Gcs()
    _, end = upload(veh, gcs, plan(3))
    veh.events.clear()
    gcs.send(mavlink2.MAVLink_mission_set_current_message(*VEHICLE, 2))
    gcs.send(mavlink2.MAVLink_mission_set_current_message(*VEHICLE, 3))
    run(veh, gcs, end, 20_000)
    assert veh.events == [MissionSetCurrent(2)]
    assert "out of range" in gcs.of_type("STATUSTEXT")[-1].text


def test_mission_addressed_to_another_system_is_ignored() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_mission_count_message(2, 1, 3, 0))
    run(veh, gcs, 0, 20_000)
    assert gcs.of_type("MISSION_REQUEST_INT") == []
    assert veh.endpoint.dropped == 1


def test_vehicle_validator_table() -> None:
    # the endpoint is driven with the vehicle's own validators (navigation.mission_validation)
    def item(
        cmd: int, frame: int, mtype: int = 0, p1: float = 0.0, x: int = 1, p2: float = 0.0
    ) -> MissionItem:
        return MissionItem(0, frame, cmd, 0, 1, p1, p2, 0, 0, x, 1, 10.0, mtype)

    table = [
        (item(16, 6), ACCEPTED),
        (item(16, 3), ACCEPTED),
        (item(16, 10), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),  # terrain refused
        (item(16, 1), mavlink2.MAV_MISSION_UNSUPPORTED_FRAME),  # local
        (item(178, 2, p2=5.0), ACCEPTED),  # MAVSDK's DO_CHANGE_SPEED in frame MISSION
        (item(16, 6, x=910_000_000), mavlink2.MAV_MISSION_INVALID_PARAM5_X),  # lat 91 deg
        (item(9999, 2), mavlink2.MAV_MISSION_UNSUPPORTED),
        (item(5001, 5, 1, p1=2.0), mavlink2.MAV_MISSION_INVALID_PARAM1),  # 2-vertex polygon
        (item(5003, 5, 1, p1=0.0), ACCEPTED),  # degenerate circle accepted
        (item(5100, 5, 1), mavlink2.MAV_MISSION_UNSUPPORTED),  # rally item in a fence
        (item(5100, 5, 2), ACCEPTED),
    ]
    assert [validate_item(i) for i, _ in table] == [r for _, r in table]
    jump = MissionItem(0, 2, 177, 0, 1, 5.0, 1, 0, 0, 0, 0, 0.0)
    assert validate_plan(0, (jump,))[0] == mavlink2.MAV_MISSION_INVALID_PARAM1


def test_mission_store_plan_id() -> None:
    s = MissionStore()
    assert s.plan_id(0) == 0
    items = plan(3)
    pid = s.replace(0, items)
    assert pid == plan_id(items) != 0
    assert s.replace(0, plan(3, lat_e7=1)) != pid  # different content, different id
    with pytest.raises(ValueError):
        s.replace(1, items)  # items of type 0 in the fence slot
    s.clear(0)
    assert s.plan_id(0) == 0 and s.get(0) == ()


def test_links_share_one_store() -> None:
    a = make_vehicle()
    store = a.store
    b_ep = LinkEndpoint(1, 1, a.params, store, a.telemetry, validate_item, validate_plan)
    b = Vehicle(b_ep, store, a.params, a.telemetry)
    gcs_a, gcs_b = Gcs(), Gcs()
    items = plan(4)
    _, end = upload(a, gcs_a, items)
    d = gcs_b.download(0, end)
    run(b, gcs_b, end, 5_000_000, until=lambda: d.done)
    assert same(d.items, items)  # uploaded over link A, read back over link B
