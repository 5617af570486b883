"""The camera component (MAV_COMP_ID_CAMERA = 100): what MAVSDK's Camera plugin and a
pymavlink script need from it, message by message, and its wiring into the link and the
vehicle.

MAVSDK (cpp/src/mavsdk/plugins/camera/camera_impl.cpp) takes each heartbeat source as a
potential camera, lists it once CAMERA_INFORMATION arrives, yields CAMERA_IMAGE_CAPTURED
with an index above the last one seen, and asks for skipped indices with REQUEST_MESSAGE
263 (param2 NaN), then MAV_CMD_REQUEST_CAMERA_IMAGE_CAPTURE (2002, param1 = index).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.camera_component import (
    CAPABILITY_FLAGS,
    MAV_COMP_ID_CAMERA,
    MAX_HISTORY,
    CameraComponent,
    camera_quat_wxyz,
)
from autopilot.payload.fire_detection import DetectionRecord, FireTrack
from autopilot.payload.payload import FireReported, PhotoTaken
from tests.protocol.fake_gcs import make_vehicle

NAN = math.nan
GCS = (245, 190)
HOME_ALT_M = 488.0
ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED = 0, 1, 2, 3


class Rig:
    """A camera on two links, a payload double and a decoder for what it emits."""

    def __init__(self, accept: bool = True) -> None:
        self.calls: list[tuple[int, tuple[float, ...]]] = []
        self.accept = accept
        self.interval_s = 0.0
        self.video = False
        self.frames: list[tuple[int, bytes]] = []
        self.cam = CameraComponent(
            1, 2, self._handle, lambda: (self.interval_s, self.video),
            lambda i, f: self.frames.append((i, f)), HOME_ALT_M,
        )  # fmt: skip
        self.tx = mav.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
        self._rx = [mav.MAVLink(None), mav.MAVLink(None)]

    def _handle(self, cmd: int, params: tuple[float, ...]) -> bool:
        self.calls.append((cmd, params))
        return self.accept

    def take(self, link: int = 0) -> list[mav.MAVLink_message]:
        """Decoded messages emitted on ``link`` since the last take (the others are kept)."""
        out: list[mav.MAVLink_message] = []
        keep: list[tuple[int, bytes]] = []
        for i, f in self.frames:
            if i == link:
                out.extend(self._rx[i].parse_buffer(f) or [])
            else:
                keep.append((i, f))
        self.frames = keep
        return out

    def command(
        self,
        cmd: int,
        *params: float,
        link: int = 0,
        target: int = MAV_COMP_ID_CAMERA,
        t_us: int = 0,
    ) -> list[mav.MAVLink_message]:
        p = [*params, *([0.0] * (7 - len(params)))]
        msg = mav.MAVLink_command_long_message(1, target, cmd, 0, *p)
        msg.pack(self.tx)  # sets the source ids the receiver reads
        decoded = mav.MAVLink(None).decode(bytearray(msg.get_msgbuf()))
        self.cam.receive(link, decoded, t_us)
        return self.take(link)


def photo(index: int = 3) -> PhotoTaken:
    return PhotoTaken(2_500_000, index, 47.3977420, 8.5455940, 528.25, 40.25, (0.5, 0.5, -0.5, 0.5))


def fire(track_id: int = 4, new: bool = True) -> FireReported:
    track = FireTrack(
        track_id, 3, 10.0, 12.5, 200.0, -300.0, 201.0, -301.0, 47.3995400, 8.5416000,
        488.0, 650.04, 0.871, True,
    )  # fmt: skip
    rec = DetectionRecord(
        12.5, 0, 201.0, -301.0, 47.39954, 8.5416, 488.0, 0.871, 650.0, track_id,
    )  # fmt: skip
    return FireReported(12_500_000, track, new, rec)


def types(msgs: list[mav.MAVLink_message]) -> list[str]:
    return [m.get_type() for m in msgs]


def url(m: mav.MAVLink_message) -> str:
    raw = m.file_url
    return raw.decode() if isinstance(raw, bytes) else str(raw)


@pytest.fixture
def rig() -> Iterator[Rig]:
    yield Rig()


# ---- identity -----------------------------------------------------------------------------


def test_heartbeat_at_1_hz_on_every_link_as_a_camera_not_an_autopilot(rig: Rig) -> None:
    rig.cam.update(0)
    rig.cam.update(500_000)  # not due
    rig.cam.update(999_999)
    rig.cam.update(1_000_000)
    for link in (0, 1):
        beats = rig.take(link)
        assert types(beats) == ["HEARTBEAT", "HEARTBEAT"]
        hb = beats[0]
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 100)
        assert (hb.type, hb.autopilot) == (mav.MAV_TYPE_CAMERA, mav.MAV_AUTOPILOT_INVALID)
        # MAVSDK takes the flight mode from any heartbeat with CUSTOM_MODE_ENABLED (1)
        assert hb.base_mode == 0 and hb.custom_mode == 0
        # pymavlink's mavutil keeps the vehicle's mode and arming from the autopilot's only
        assert not mavutil.mavfile.probably_vehicle_heartbeat(None, hb)
        assert [m.get_seq() for m in beats] == [0, 1]  # each link has its own sequence


def test_camera_information_ack_first_then_specs_on_the_asking_link_only(rig: Rig) -> None:
    got = rig.command(512, 259, NAN, link=1)
    assert types(got) == ["COMMAND_ACK", "CAMERA_INFORMATION"]
    ack, info = got
    assert (ack.command, ack.result, ack.target_system, ack.target_component) == (
        512, ACCEPTED, *GCS,
    )  # fmt: skip
    assert ack.get_srcComponent() == 100
    # FLIR Vue Pro R 640, 17 um pixels: sensor 640 x 0.017 = 10.88 mm, 512 x 0.017 = 8.704 mm;
    # focal = (10.88 / 2) / tan(45 deg / 2) = 5.44 / 0.414214 = 13.133 mm
    assert (info.resolution_h, info.resolution_v) == (640, 512)
    assert info.sensor_size_h == pytest.approx(10.88, abs=1e-4)
    assert info.sensor_size_v == pytest.approx(8.704, abs=1e-4)
    assert info.focal_length == pytest.approx(13.133, abs=1e-3)
    assert info.flags == CAPABILITY_FLAGS
    assert info.flags & mav.CAMERA_CAP_FLAGS_CAPTURE_IMAGE
    assert not info.flags & mav.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM  # no stream to offer
    assert info.cam_definition_uri == ""  # MAVSDK lists the camera without a download
    assert bytes(info.vendor_name).rstrip(b"\0") == b"hexsitl"
    assert rig.take(0) == []


def test_legacy_request_camera_information_and_its_no_action_form(rig: Rig) -> None:
    assert types(rig.command(521, 1.0)) == ["COMMAND_ACK", "CAMERA_INFORMATION"]
    assert types(rig.command(521, 0.0)) == ["COMMAND_ACK"]  # param1 0: no action


def test_settings_storage_and_capture_status_by_request_message_and_legacy(rig: Rig) -> None:
    for new, legacy, name in (
        ((512, 260), (522, 1.0), "CAMERA_SETTINGS"),
        ((512, 261, 0.0), (525, 0.0, 1.0), "STORAGE_INFORMATION"),
        ((512, 262), (527, 1.0), "CAMERA_CAPTURE_STATUS"),
    ):
        for cmd in (new, legacy):
            got = rig.command(*cmd)
            assert types(got) == ["COMMAND_ACK", name], cmd
            assert got[0].result == ACCEPTED
    st_ = rig.command(512, 261, 1.0)[1]  # storage 1: the only one
    assert (st_.storage_id, st_.storage_count, st_.status) == (1, 1, mav.STORAGE_STATUS_READY)
    assert (st_.total_capacity, st_.used_capacity) == (32768.0, 0.0)
    assert types(rig.command(525, 0.0, 0.0)) == ["COMMAND_ACK"]  # param2 0: no action
    assert rig.command(512, 261, 2.0)[0].result == DENIED  # no second card


def test_capture_status_follows_the_payload_interval_and_video(rig: Rig) -> None:
    rig.interval_s, rig.video = 2.0, True
    st_ = rig.command(527, 1.0, t_us=1_000_000)[1]
    st2 = rig.command(527, 1.0, t_us=3_500_000)[1]
    assert (st_.image_status, st_.video_status, st_.image_interval) == (2, 1, 2.0)
    assert (st_.recording_time_ms, st2.recording_time_ms) == (0, 2500)  # seen from 1 s
    rig.interval_s, rig.video = 0.0, False
    st3 = rig.command(527, 1.0, t_us=4_000_000)[1]
    assert (st3.image_status, st3.video_status, st3.recording_time_ms) == (0, 0, 0)


# ---- commands -----------------------------------------------------------------------------


def test_capture_and_video_commands_reach_the_payload_and_are_acked_from_100(rig: Rig) -> None:
    for cmd, params in (
        (2000, (0.0, 2.0, 0.0, 0.0)),  # start_photo_interval(2 s)
        (2001, ()),
        (2500, (0.0, 0.0)),
        (2501, ()),
    ):
        (ack,) = rig.command(cmd, *params)
        assert (ack.command, ack.result, ack.get_srcComponent()) == (cmd, ACCEPTED, 100)
    assert [c for c, _ in rig.calls] == [2000, 2001, 2500, 2501]
    assert rig.calls[0][1][:3] == (0.0, 2.0, 0.0)


def test_a_refused_payload_command_is_denied_and_counted() -> None:
    rig = Rig(accept=False)
    (ack,) = rig.command(2000, 0.0, -1.0, 0.0)
    assert ack.result == DENIED and rig.cam.bad_requests == 1


def test_resent_single_shot_with_the_same_sequence_number_takes_one_photo(rig: Rig) -> None:
    # MAVSDK's take_photo: param3 = 1 photo, param4 = capture sequence (0, 1, 2, ...)
    acks = [rig.command(2000, 0.0, 0.0, 1.0, 5.0)[0].result for _ in range(3)]
    rig.command(2000, 0.0, 0.0, 1.0, 6.0)
    rig.command(2000, 0.0, 0.0, 1.0, 0.0)  # 0: no sequence given, never a duplicate
    rig.command(2000, 0.0, 0.0, 1.0, 0.0)
    assert acks == [ACCEPTED] * 3
    assert len(rig.calls) == 4  # 5, 6, 0, 0


def test_set_camera_mode_acks_and_announces_the_new_settings(rig: Rig) -> None:
    got = rig.command(530, 0.0, 1.0)
    assert types(got) == ["COMMAND_ACK", "CAMERA_SETTINGS"]
    assert got[0].result == ACCEPTED and got[1].mode_id == mav.CAMERA_MODE_VIDEO
    assert types(rig.take(1)) == ["CAMERA_SETTINGS"]  # every link hears the change
    assert rig.command(530, 0.0, 7.0)[0].result == DENIED  # no such mode
    assert rig.cam.mode == mav.CAMERA_MODE_VIDEO


def test_unknown_commands_unsupported_unless_broadcast(rig: Rig) -> None:
    assert rig.command(531, 1.0, 2.0)[0].result == UNSUPPORTED  # SET_CAMERA_ZOOM
    assert rig.command(512, 148)[0].result == DENIED  # AUTOPILOT_VERSION: not the camera's
    assert rig.command(512, 99_999)[0].result == UNSUPPORTED  # no such message
    # broadcasts: silent unless it is a camera matter (the autopilot answers the rest)
    assert rig.command(400, 1.0, target=0) == []
    assert rig.command(512, 148, target=0) == []
    assert rig.command(2000, 0.0, 0.0, 1.0, target=0) == []  # the autopilot did it
    assert rig.calls == []
    assert types(rig.command(512, 259, target=0)) == ["COMMAND_ACK", "CAMERA_INFORMATION"]


def test_malformed_requests_are_denied_and_counted(rig: Rig) -> None:
    for params in ((NAN,), (math.inf,), (1e30,), (259.5,), (-3.0,)):
        (ack,) = rig.command(512, *params)
        assert ack.result == DENIED, params
    assert rig.command(530, 0.0, NAN)[0].result == DENIED
    assert rig.cam.bad_requests == 6
    hb = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    rig.cam.receive(0, hb, 0)  # not a command: ignored, no reply
    assert rig.cam.ignored == 1 and rig.take(0) == []


@settings(max_examples=200, deadline=None)
@given(
    cmd=st.sampled_from([512, 521, 522, 525, 527, 530, 2000, 2001, 2002, 2500, 2501, 203, 531]),
    params=st.lists(
        st.one_of(st.floats(width=32), st.integers(-5, 300).map(float)), min_size=7, max_size=7
    ),
    target=st.sampled_from([0, 100]),
)
def test_any_command_gets_at_most_one_ack_and_never_raises(
    cmd: int, params: list[float], target: int
) -> None:
    rig = Rig()
    rig.cam.report(photo(), 0, 0.0, 0.0)
    rig.take(0)
    got = rig.command(cmd, *params, target=target)
    acks = [m for m in got if m.get_type() == "COMMAND_ACK"]
    assert len(acks) <= 1
    if target == 100:
        assert len(acks) == 1 and acks[0].command == cmd
        assert types(got)[0] == "COMMAND_ACK"  # the ACK before anything it asked for


# ---- captures -----------------------------------------------------------------------------


def test_photo_capture_is_geotagged_with_the_vehicle_position(rig: Rig) -> None:
    rig.cam.report(photo(3), 2_500_000, 0.0, 0.0)
    for link in (0, 1):
        cap, status = rig.take(link)
        assert (cap.get_type(), status.get_type()) == (
            "CAMERA_IMAGE_CAPTURED",
            "CAMERA_CAPTURE_STATUS",
        )
        assert (cap.lat, cap.lon) == (473977420, 85455940)  # degE7
        assert (cap.alt, cap.relative_alt) == (528250, 40250)  # mm
        assert list(cap.q) == [0.5, 0.5, -0.5, 0.5]
        assert (cap.image_index, cap.capture_result, cap.time_boot_ms) == (0, 1, 2500)
        assert url(cap) == "hexsitl://photo/3"
        assert status.image_count == 1


def test_fire_report_carries_the_fire_position_and_the_camera_attitude(rig: Rig) -> None:
    rig.cam.report(photo(), 2_500_000, 0.0, 0.0)
    rig.cam.report(fire(4), 12_500_000, math.radians(90.0), math.radians(-90.0))
    cap = rig.take(0)[2]
    assert (cap.lat, cap.lon, cap.alt, cap.relative_alt) == (473995400, 85416000, 488000, 0)
    # yaw 90, pitch -90: (cos45 cos-45, -sin45 sin-45, cos45 sin-45, sin45 cos-45)
    assert list(cap.q) == pytest.approx([0.5, 0.5, -0.5, 0.5], abs=1e-7)
    assert cap.image_index == 1  # photos and fires share one sequence
    assert url(cap) == "hexsitl://fire/4?conf=0.87&temp_k=650.0&new=1&n=3&t_s=12.5"
    rig.cam.report(fire(4, new=False), 17_500_000, 0.0, 0.0)
    assert "new=0" in url(rig.take(0)[0])


def test_fire_update_and_merge_reports_carry_uncertainty_and_merged_ids(rig: Rig) -> None:
    f = fire(4, new=False)
    rig.cam.report(replace(f, uncertainty_m=3.04), 17_500_000, 0.0, 0.0)
    assert (
        url(rig.take(0)[0])
        == "hexsitl://fire/4?conf=0.87&temp_k=650.0&new=0&n=3&t_s=12.5&unc_m=3.0"
    )
    rig.cam.report(replace(f, record=None, uncertainty_m=2.0, merged=(6, 8)), 18_000_000, 0.0, 0.0)
    cap = rig.take(0)[0]
    assert url(cap).endswith("&unc_m=2.0&merged=6,8")
    assert (cap.lat, cap.lon) == (473995400, 85416000)  # the survivor's position


def test_camera_quat_is_yaw_then_pitch() -> None:
    w, x, y, z = camera_quat_wxyz(math.radians(30.0), 0.0)
    assert (w, x, y, z) == pytest.approx(
        (math.cos(math.radians(15)), 0, 0, math.sin(math.radians(15)))
    )
    assert camera_quat_wxyz(0.0, math.radians(-90.0)) == pytest.approx(
        (math.sqrt(0.5), 0.0, -math.sqrt(0.5), 0.0)
    )


def test_missing_images_are_resent_on_request(rig: Rig) -> None:
    for k in range(4):
        rig.cam.report(photo(k + 1), 1_000_000 * k, 0.0, 0.0)
    sent = [m for m in rig.take(0) if m.get_type() == "CAMERA_IMAGE_CAPTURED"]
    # MAVSDK first: REQUEST_MESSAGE 263 without an index (param2 NaN) -> DENIED, it then
    # asks at once with REQUEST_CAMERA_IMAGE_CAPTURE (2002) and the index
    assert [m.result for m in rig.command(512, 263, NAN)] == [DENIED]
    ack, again = rig.command(2002, 2.0)
    assert (ack.result, again.image_index, url(again)) == (ACCEPTED, 2, "hexsitl://photo/3")
    assert again.get_payload() == sent[2].get_payload()  # the same capture, byte for byte
    # REQUEST_MESSAGE with param2 = index, param3 = last (0: just that one, -1: to the end)
    assert [m.image_index for m in rig.command(512, 263, 1.0)[1:]] == [1]
    assert [m.image_index for m in rig.command(512, 263, 1.0, 2.0)[1:]] == [1, 2]
    assert [m.image_index for m in rig.command(512, 263, 2.0, -1.0)[1:]] == [2, 3]
    assert [m.image_index for m in rig.command(512, 263, -1.0)[1:]] == [0, 1, 2, 3]
    assert [m.result for m in rig.command(512, 263, 4.0)] == [DENIED]  # not taken yet
    assert [m.result for m in rig.command(2002, 0.5)] == [DENIED]  # not an index


def test_history_is_bounded_and_forgotten_images_are_denied(rig: Rig) -> None:
    for k in range(MAX_HISTORY + 2):
        rig.cam.report(photo(k + 1), k, 0.0, 0.0)
    rig.frames.clear()
    assert len(rig.cam.captures) == MAX_HISTORY and rig.cam.image_count == MAX_HISTORY + 2
    assert [m.result for m in rig.command(2002, 1.0)] == [DENIED]  # forgotten
    ack, cap = rig.command(2002, 2.0)  # the oldest one kept
    assert (ack.result, cap.image_index) == (ACCEPTED, 2)


# ---- wiring: link endpoint and vehicle ----------------------------------------------------


def test_endpoint_routes_camera_traffic_and_broadcast_commands_to_the_component() -> None:
    seen: list[tuple[str, int, int]] = []
    sink: list[bytes] = []
    veh = make_vehicle(frame_sink=sink.append)
    ep = veh.endpoint
    ep.set_component_handler(100, lambda m, t: seen.append((m.get_type(), m.target_component, t)))
    tx = mav.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])

    def frame(target: tuple[int, int], cmd: int = 512) -> bytes:
        return bytes(
            mav.MAVLink_command_long_message(*target, cmd, 0, 259, 0, 0, 0, 0, 0, 0).pack(tx)
        )

    events = ep.receive(frame((1, 100)) + frame((1, 1), 2000) + frame((0, 0), 2000), 7, 0)
    events += ep.receive(frame((2, 100)) + frame((1, 154)), 8, 0)  # other system, other comp
    events += ep.receive(b"\xfd\x09garbage" + frame((1, 100))[:-3], 9, 0)  # broken frames
    assert seen == [("COMMAND_LONG", 100, 7), ("COMMAND_LONG", 0, 7)]
    assert [e.command for e in events] == [2000, 2000]  # type: ignore[union-attr]
    assert ep.dropped == 2 and ep.bad_frames >= 1
    # frames the component queues go out with the link's next batch and into the tlog
    ep.outgoing(10, 0)
    sink.clear()
    ep.send_frame(b"camera-frame")
    assert ep.wake_us == 0 and ep.next_timer_us(20) == 20
    assert b"camera-frame" in ep.outgoing(20, 0) and b"camera-frame" in sink
    assert b"camera-frame" not in ep.outgoing(30, 0)


def test_the_vehicle_answers_for_its_camera_and_geotags_a_photo() -> None:
    from autopilot.sitl.vehicle import Vehicle, VehicleConfig

    v = Vehicle(VehicleConfig(links=2))
    sink: list[bytes] = []
    v.set_frame_sink(sink.append)
    tx = mav.MAVLink(None, srcSystem=GCS[0], srcComponent=GCS[1])
    rx = mav.MAVLink(None)
    v.run_for(1.0)
    assert v.payload.photos == 0  # the camera powers up idle
    req = mav.MAVLink_command_long_message(1, 100, 512, 0, 259, NAN, 0, 0, 0, 0, 0)
    shot = mav.MAVLink_command_long_message(1, 100, 2000, 0, 0, 0, 1, 1, 0, 0, 0)
    v.receive(0, bytes(req.pack(tx)) + bytes(shot.pack(tx)), 0)
    v.run_for(0.1)
    got = [m for f in v.outgoing(0, 0) for m in rx.parse_buffer(f) or []]
    cam = [m for m in got if m.get_srcComponent() == 100]
    assert "HEARTBEAT" in types(cam) and "CAMERA_INFORMATION" in types(cam)
    acks = [(m.command, m.result) for m in cam if m.get_type() == "COMMAND_ACK"]
    assert acks == [(512, ACCEPTED), (2000, ACCEPTED)]
    (cap,) = [m for m in cam if m.get_type() == "CAMERA_IMAGE_CAPTURED"]
    assert url(cap) == "hexsitl://photo/1" and cap.image_index == 0
    # geotag = where the vehicle believes it is (the estimate, GNSS error included)
    lat, lon, alt = v.config.home.to_geodetic(*v.estimate.pos_ned_m)
    assert (cap.lat, cap.lon) == pytest.approx((lat * 1e7, lon * 1e7), abs=3)  # ~0.3 m
    assert cap.alt == pytest.approx(alt * 1000.0, abs=100)
    assert not any(m.get_srcComponent() == 100 for m in got if m.get_type() == "STATUSTEXT")
    logged = [m for f in sink for m in rx.parse_buffer(f) or []]
    assert "CAMERA_IMAGE_CAPTURED" in types(logged)  # the tlog has the camera's frames


def test_the_camera_beats_between_two_autopilot_beats_in_the_same_batch() -> None:
    # mavsdk_server (mavsdk-grpc 4.0) waits for the first system it discovers to have an
    # autopilot: a client that starts listening must never meet the camera's beat first;
    # pymavlink's set_mode (DroneKit) reads the last HEARTBEAT: it must be the autopilot's
    from autopilot.sitl.vehicle import Vehicle, VehicleConfig

    v = Vehicle(VehicleConfig(links=2))
    rx = [mav.MAVLink(None), mav.MAVLink(None)]
    pairs = 0
    for _ in range(250):  # 5 s of outer ticks, each link read as the runner does
        v.run_for(0.02)
        for link in (0, 1):
            got = [m for f in v.outgoing(link, 0) for m in rx[link].parse_buffer(f) or []]
            beats = [m.get_srcComponent() for m in got if m.get_type() == "HEARTBEAT"]
            for i, comp in enumerate(beats):
                if comp == 100:
                    assert i > 0 and beats[i - 1] == 1, beats
                    assert i + 1 < len(beats) and beats[i + 1] == 1, beats
                    pairs += 1
            assert not beats or beats[-1] == 1, beats
    assert pairs >= 2 * 5  # 1 Hz on both links
