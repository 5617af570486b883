"""LinkEndpoint: addressing, commands, message intervals, STATUSTEXT, peer input."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.events import CommandRequest, PeerHeartbeat, VehicleMessage
from tests.protocol.fake_gcs import GCS, VEHICLE, Gcs, make_vehicle, run

MSG_ATTITUDE = mavlink2.MAVLINK_MSG_ID_ATTITUDE
NAN = math.nan


def cmd_long(
    command: int, *p: float, confirmation: int = 0, target: tuple[int, int] = VEHICLE
) -> mavlink2.MAVLink_command_long_message:
    params = list(p) + [0.0] * (7 - len(p))
    return mavlink2.MAVLink_command_long_message(*target, command, confirmation, *params)


def test_command_long_becomes_event_and_each_duplicate_is_acked() -> None:
    veh, gcs = make_vehicle(), Gcs()
    for confirmation in range(3):  # MAVSDK resends after 0.5 s with confirmation + 1
        gcs.send(cmd_long(400, 1.0, confirmation=confirmation))
    run(veh, gcs, 0, 10_000)
    reqs = [e for e in veh.events if isinstance(e, CommandRequest)]
    assert [r.confirmation for r in reqs] == [0, 1, 2]
    assert reqs[0] == CommandRequest(400, (1.0, 0, 0, 0, 0, 0, 0), False, 0, *GCS, 0)
    for r in reqs:
        veh.endpoint.ack_command(r, mavlink2.MAV_RESULT_ACCEPTED)
    run(veh, gcs, 10_000, 10_000)
    acks = gcs.of_type("COMMAND_ACK")
    assert [(a.command, a.result, a.target_system, a.target_component) for a in acks] == [
        (400, 0, *GCS)
    ] * 3


def test_duplicate_set_message_interval_acked_each_time() -> None:
    veh, gcs = make_vehicle(), Gcs()
    for c in range(2):
        gcs.send(cmd_long(511, MSG_ATTITUDE, 100_000, confirmation=c))
    run(veh, gcs, 0, 10_000)
    assert [a.result for a in gcs.of_type("COMMAND_ACK")] == [0, 0]
    assert [e for e in veh.events if isinstance(e, CommandRequest)] == []  # handled here


def test_command_int_carries_degE7_and_frame() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(
        mavlink2.MAVLink_command_int_message(
            *VEHICLE, 6, 192, 0, 0, -1.0, 1.0, 0.0, 0.5, 451234567, 76543210, 30.0
        )
    )
    run(veh, gcs, 0, 10_000)
    (req,) = [e for e in veh.events if isinstance(e, CommandRequest)]
    assert req.is_int and req.frame == 6 and req.command == 192
    assert req.params == (-1.0, 1.0, 0.0, 0.5, 451234567.0, 76543210.0, 30.0)


def count_attitude(gcs: Gcs) -> int:
    return len(gcs.of_type("ATTITUDE"))


def test_set_message_interval_changes_measured_rate() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(cmd_long(511, MSG_ATTITUDE, 100_000))  # 10 Hz
    end = run(veh, gcs, 0, 10_000)
    gcs.received.clear()
    end = run(veh, gcs, end, 2_000_000)  # 2 s at 10 Hz -> 20 messages
    assert count_attitude(gcs) == 20
    gcs.send(cmd_long(511, MSG_ATTITUDE, 500_000))  # 2 Hz
    end = run(veh, gcs, end, 10_000)
    gcs.received.clear()
    end = run(veh, gcs, end, 5_000_000)  # 5 s at 2 Hz -> 10 messages
    assert count_attitude(gcs) == 10
    gcs.send(cmd_long(511, MSG_ATTITUDE, -1))  # off
    end = run(veh, gcs, end, 10_000)
    gcs.received.clear()
    end = run(veh, gcs, end, 2_000_000)
    assert count_attitude(gcs) == 0
    gcs.send(cmd_long(511, MSG_ATTITUDE, 0))  # default: 20 Hz
    end = run(veh, gcs, end, 10_000)
    gcs.received.clear()
    run(veh, gcs, end, 1_000_000)
    assert count_attitude(gcs) == 20


def test_telemetry_runs_on_sim_time() -> None:
    veh, gcs = make_vehicle(), Gcs()
    run(veh, gcs, 0, 1_000_000, sim_per_wall=4)  # 1 s wall = 4 s sim
    # HEARTBEAT at 1 Hz sim: t = 0.04 s, then every 1 s until 4.0 s -> 4 heartbeats
    assert len(gcs.of_type("HEARTBEAT")) == 4


def test_get_message_interval() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(cmd_long(511, MSG_ATTITUDE, 250_000))
    gcs.send(cmd_long(510, MSG_ATTITUDE))
    gcs.send(cmd_long(510, mavlink2.MAVLINK_MSG_ID_HIGHRES_IMU))
    run(veh, gcs, 0, 10_000)
    a, b = gcs.of_type("MESSAGE_INTERVAL")
    assert (a.message_id, a.interval_us) == (MSG_ATTITUDE, 250_000)
    assert (b.message_id, b.interval_us) == (mavlink2.MAVLINK_MSG_ID_HIGHRES_IMU, -1)


def test_request_message_acks_then_sends_once() -> None:
    veh, gcs = make_vehicle(), Gcs()
    veh.endpoint.scheduler.set_interval(mavlink2.MAVLINK_MSG_ID_HOME_POSITION, -1)
    gcs.send(cmd_long(512, mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    gcs.send(cmd_long(512, mavlink2.MAVLINK_MSG_ID_HOME_POSITION))
    run(veh, gcs, 0, 1_000_000)
    order = [
        m.get_type()
        for m in gcs.received
        if m.get_type() in ("COMMAND_ACK", "AUTOPILOT_VERSION", "HOME_POSITION")
    ]
    assert order == ["COMMAND_ACK", "AUTOPILOT_VERSION", "COMMAND_ACK", "HOME_POSITION"]
    assert all(a.result == 0 and a.command == 512 for a in gcs.of_type("COMMAND_ACK"))
    assert gcs.of_type("AUTOPILOT_VERSION")[0].capabilities & 4  # MISSION_INT


def test_request_message_unavailable_or_unknown() -> None:
    veh, gcs = make_vehicle(), Gcs()
    veh.telemetry.home = False
    gcs.send(cmd_long(512, mavlink2.MAVLINK_MSG_ID_HOME_POSITION))  # no home yet
    gcs.send(cmd_long(512, 60_000))  # no such message
    gcs.send(cmd_long(512, NAN))
    run(veh, gcs, 0, 10_000)
    assert [a.result for a in gcs.of_type("COMMAND_ACK")] == [
        mavlink2.MAV_RESULT_DENIED,
        mavlink2.MAV_RESULT_UNSUPPORTED,
        mavlink2.MAV_RESULT_UNSUPPORTED,
    ]


def test_legacy_capabilities_request() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(cmd_long(520, 1.0))
    run(veh, gcs, 0, 10_000)
    assert gcs.of_type("COMMAND_ACK")[0].command == 520
    assert len(gcs.of_type("AUTOPILOT_VERSION")) == 1


def test_statustext_chunks_long_text() -> None:
    veh, gcs = make_vehicle(), Gcs()
    veh.endpoint.statustext(4, "short")
    veh.endpoint.statustext(4, "x" * 120)  # 50 + 50 + 20
    veh.endpoint.statustext(4, "y" * 100)  # 50 + 50 + empty terminator chunk
    run(veh, gcs, 0, 10_000)
    st_ = gcs.of_type("STATUSTEXT")
    assert [(m.id, m.chunk_seq, len(m.text)) for m in st_] == [
        (0, 0, 5),
        (1, 0, 50),
        (1, 1, 50),
        (1, 2, 20),
        (2, 0, 50),
        (2, 1, 50),
        (2, 2, 0),
    ]
    assert "".join(m.text for m in st_ if m.id == 1) == "x" * 120


def test_messages_for_other_systems_or_components_are_dropped() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(cmd_long(400, 1.0, target=(2, 1)))
    gcs.send(cmd_long(400, 1.0, target=(1, 100)))  # the camera component, not us
    gcs.send(cmd_long(400, 1.0, target=(0, 0)))  # broadcast
    gcs.send(mavlink2.MAVLink_manual_control_message(2, 0, 0, 500, 0, 0))
    gcs.send(mavlink2.MAVLink_manual_control_message(1, 0, 0, 500, 0, 0))
    run(veh, gcs, 0, 10_000)
    assert [type(e) for e in veh.events] == [CommandRequest, VehicleMessage]
    assert veh.endpoint.dropped == 3


def test_setpoints_and_heartbeats_reach_the_vehicle() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    gcs.send(
        mavlink2.MAVLink_set_position_target_local_ned_message(
            0, *VEHICLE, 1, 0b110111111000, 1.0, 2.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0
        )
    )
    run(veh, gcs, 0, 10_000)
    hb, sp = veh.events
    assert hb == PeerHeartbeat(*GCS, 6)
    assert isinstance(sp, VehicleMessage) and sp.msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
    assert (sp.msg.x, sp.msg.y, sp.msg.z) == (1.0, 2.0, -3.0)


def test_ping_and_timesync_are_answered() -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(mavlink2.MAVLink_ping_message(123456, 7, 0, 0))
    gcs.send(mavlink2.MAVLink_timesync_message(0, 999))
    run(veh, gcs, 0, 10_000)
    (p,) = gcs.of_type("PING")
    assert (p.time_usec, p.seq, p.target_system, p.target_component) == (123456, 7, *GCS)
    (ts,) = [m for m in gcs.of_type("TIMESYNC")]
    assert ts.ts1 == 999 and ts.tc1 == 10_000 * 1000  # sim time 10 ms in ns


def test_frame_sink_sees_frames_in_and_out() -> None:
    seen: list[bytes] = []
    veh, gcs = make_vehicle(frame_sink=seen.append), Gcs()
    gcs.send(cmd_long(511, MSG_ATTITUDE, 100_000))
    frames_in = list(gcs.out)
    run(veh, gcs, 0, 10_000)
    assert seen[0] == frames_in[0]
    assert len(seen) == 1 + veh.endpoint.frames_out


def test_next_timer_reports_next_telemetry_due() -> None:
    veh, _ = make_vehicle(), Gcs()
    ep = veh.endpoint
    assert ep.next_timer_us(0) == 0  # nothing sent yet: due now
    ep.outgoing(0, 0)
    # the fastest default streams are 20 Hz -> next due at 50 ms
    assert ep.next_timer_us(0) == 50_000
    ep.send(mavlink2.MAVLink_mission_item_reached_message(3))
    assert ep.next_timer_us(1) == 1
    assert ep.next_wall_timer_us() is None  # no transfer running


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_random_datagrams_never_raise(data: bytes) -> None:
    veh = make_vehicle()
    ep = veh.endpoint
    events = ep.receive(data, 0, 0)
    assert len(events) <= ep.frames_in
    if data:  # every non-empty datagram is accounted for by some counter
        assert ep.bad_frames + ep.unknown_frames + ep.frames_in >= 1
    ep.outgoing(0, 0)


@settings(max_examples=100, deadline=None)
@given(
    st.sampled_from([400, 511, 512, 510, 520, 22]),
    st.lists(
        st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=32)), min_size=7,
        max_size=7,
    ),
)  # fmt: skip
def test_any_command_params_never_raise(command: int, params: list[float]) -> None:
    veh, gcs = make_vehicle(), Gcs()
    gcs.send(cmd_long(command, *params))
    run(veh, gcs, 0, 10_000)
    handled_here = command in (510, 511, 512, 520)
    assert len(gcs.of_type("COMMAND_ACK")) == (1 if handled_here else 0)
