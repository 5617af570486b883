"""What a peer may not change on a link: the interval rules of MAV_CMD_SET_MESSAGE_INTERVAL
and MAVLink 1 handling under MAV_PROTO_VER (issue 11, item 6)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.events import CommandRequest
from autopilot.mavlink.mission_store import MissionStore
from autopilot.mavlink.telemetry_scheduler import TelemetryScheduler, request_interval
from autopilot.navigation.mission_validation import validate_item, validate_plan
from autopilot.params.registry import ParamDef, ParamStore
from autopilot.params.system import PARAMS as SYSTEM_PARAMS
from tests.protocol.fake_gcs import Gcs, Vehicle, make_vehicle, run

HEARTBEAT = mavlink2.MAVLINK_MSG_ID_HEARTBEAT
ATTITUDE = mavlink2.MAVLINK_MSG_ID_ATTITUDE
DENIED = mavlink2.MAV_RESULT_DENIED
ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED


def set_interval(msg_id: float, interval_us: float, confirmation: int = 0) -> object:
    return mavlink2.MAVLink_command_long_message(
        1, 1, 511, confirmation, msg_id, interval_us, 0, 0, 0, 0, 0
    )


def acks_511(gcs: Gcs) -> list[int]:
    return [a.result for a in gcs.of_type("COMMAND_ACK") if a.command == 511]


def test_heartbeat_interval_cannot_be_changed_and_keeps_1_hz() -> None:
    veh, gcs = make_vehicle(), Gcs()
    for i, iv in enumerate((-1, 0, 100_000, 5_000_000)):  # off, default, 10 Hz, 0.2 Hz
        gcs.send(set_interval(HEARTBEAT, iv, i))
    end = run(veh, gcs, 0, 10_000)
    assert acks_511(gcs) == [DENIED] * 4
    gcs.received.clear()
    run(veh, gcs, end, 3_000_000)
    # the 1 Hz heartbeat goes on: 3 s of sim time -> 3 beats
    assert len(gcs.of_type("HEARTBEAT")) == 3


def test_ids_that_are_not_streams_are_denied_and_start_nothing() -> None:
    veh, gcs = make_vehicle(), Gcs()
    not_streams = (
        mavlink2.MAVLINK_MSG_ID_COMMAND_LONG,
        mavlink2.MAVLINK_MSG_ID_PARAM_VALUE,
        mavlink2.MAVLINK_MSG_ID_HIGHRES_IMU,  # a stream, but this telemetry has no builder
        60_000,  # no such message
    )
    for i, msg_id in enumerate(not_streams):
        gcs.send(set_interval(msg_id, 10_000, i))
    run(veh, gcs, 0, 10_000)
    assert acks_511(gcs) == [DENIED] * 4
    assert all(veh.endpoint.scheduler.interval_us(m) == -1 for m in not_streams)


def test_a_stream_still_follows_set_message_interval() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(set_interval(ATTITUDE, -1))
    gcs.send(set_interval(ATTITUDE, 200_000, 1))  # 5 Hz
    end = run(veh, gcs, 0, 10_000)
    assert acks_511(gcs) == [ACCEPTED, ACCEPTED]
    gcs.received.clear()
    run(veh, gcs, end, 2_000_000)
    assert len(gcs.of_type("ATTITUDE")) == 10  # 2 s at 5 Hz


def test_request_interval_rules_on_the_plain_scheduler() -> None:
    s = TelemetryScheduler()
    streams = frozenset({HEARTBEAT, ATTITUDE})
    assert request_interval(s, HEARTBEAT, -1, streams) == DENIED
    assert s.interval_us(HEARTBEAT) == 1_000_000  # unchanged
    assert request_interval(s, 76, 1_000, streams) == DENIED  # COMMAND_LONG
    assert request_interval(s, ATTITUDE, 40_000, streams) == ACCEPTED
    assert s.interval_us(ATTITUDE) == 40_000
    assert s.set_interval(HEARTBEAT, -1) == ACCEPTED  # the vehicle itself may


# ---- MAVLink 1 under MAV_PROTO_VER -----------------------------------------------------


def proto_vehicle(proto_ver: int | None) -> Vehicle:
    veh = make_vehicle()
    if proto_ver is None:
        return veh
    (d,) = [p for p in SYSTEM_PARAMS if p.name == "MAV_PROTO_VER"]
    params = ParamStore([d, ParamDef("MIS_TAKEOFF_ALT", 2.5, 0.0, 100.0, "m", "x")])
    params.set("MAV_PROTO_VER", proto_ver)
    store = MissionStore()
    ep = LinkEndpoint(1, 1, params, store, veh.telemetry, validate_item, validate_plan)
    return Vehicle(ep, store, params, veh.telemetry)


def v1_arm() -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=245, srcComponent=190)
    msg = mavlink2.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    raw = bytes(msg.pack(mav, force_mavlink1=True))
    assert raw[0] == 0xFE  # a MAVLink 1 frame
    return raw


def arm_requests(veh: Vehicle, data: bytes) -> list[CommandRequest]:
    events = veh.endpoint.receive(data, 0, 0)
    return [e for e in events if isinstance(e, CommandRequest) and e.command == 400]


def test_default_mav_proto_ver_2_drops_and_counts_mavlink1() -> None:
    (d,) = [p for p in SYSTEM_PARAMS if p.name == "MAV_PROTO_VER"]
    assert d.default == 2  # the safe default: MAVLink 2 only, as PX4 SITL sets it
    for veh in (proto_vehicle(2), proto_vehicle(None)):  # without the param: v2 only too
        assert arm_requests(veh, v1_arm()) == []
        assert veh.endpoint.codec.v1_frames == 1 and veh.endpoint.frames_in == 0
        assert veh.endpoint.codec.valid_frames == 1  # yet a valid frame (peer gate)


def test_mav_proto_ver_0_and_1_execute_mavlink1() -> None:
    for value in (0, 1):
        veh = proto_vehicle(value)
        (req,) = arm_requests(veh, v1_arm())
        assert req.params[0] == 1.0 and veh.endpoint.codec.v1_frames == 0


def test_mav_proto_ver_applies_when_set_at_run_time() -> None:
    veh = proto_vehicle(2)
    assert arm_requests(veh, v1_arm()) == []
    veh.params.set("MAV_PROTO_VER", 0)
    assert len(arm_requests(veh, v1_arm())) == 1
    veh.params.set("MAV_PROTO_VER", 2)
    assert arm_requests(veh, v1_arm()) == []
    assert veh.endpoint.codec.v1_frames == 2
