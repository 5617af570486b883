"""Gimbal Protocol v2 on the autopilot's component (autopilot/mavlink/gimbal_manager.py): what
MAVSDK's gimbal plugin needs to find the gimbal and drive it — GIMBAL_MANAGER_INFORMATION and
GIMBAL_DEVICE_INFORMATION on REQUEST_MESSAGE, GIMBAL_MANAGER_STATUS (5 Hz and on a change of
control), GIMBAL_DEVICE_ATTITUDE_STATUS from the gimbal's reports, the SET_* messages and
DO_GIMBAL_MANAGER_CONFIGURE — first on the manager alone, then through a real Vehicle."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.lib.rotation import euler_from_quat, quat_from_euler
from autopilot.mavlink.gimbal_manager import GIMBAL_DEVICE_ID, GimbalManager
from autopilot.msg.camera import GimbalAttitude
from autopilot.payload.gimbal_control import PITCH_MAX_RAD, PITCH_MIN_RAD, GimbalController
from autopilot.sitl.vehicle import Vehicle
from autopilot.sitl.vehicle_config import VehicleConfig

DEG = math.pi / 180.0
NAN = math.nan
GCS = (245, 190)  # MAVSDK's own ids
OTHER = (255, 190)
CONFIGURE = 1001
PITCHYAW = 1000


def _from(msg: mav.MAVLink_message, peer: tuple[int, int]) -> mav.MAVLink_message:
    """``msg`` as the vehicle decodes it from ``peer`` (source ids set by packing)."""
    buf = msg.pack(mav.MAVLink(None, srcSystem=peer[0], srcComponent=peer[1]))
    return mav.MAVLink(None).decode(bytearray(buf))


def _manager() -> tuple[GimbalManager, GimbalController]:
    g = GimbalController()
    return GimbalManager(g, lambda: 90 * DEG), g


def _set_attitude(
    flags: int, q: list[float], rates: tuple[float, float] = (NAN, NAN)
) -> mav.MAVLink_gimbal_manager_set_attitude_message:
    return mav.MAVLink_gimbal_manager_set_attitude_message(1, 1, flags, 0, q, NAN, *rates)


# ---- the manager alone ----------------------------------------------------------------------


def test_information_names_device_1_with_the_gimbal_limits() -> None:
    m, _ = _manager()
    info = m.manager_information(2_000_000)
    assert (info.gimbal_device_id, info.time_boot_ms) == (GIMBAL_DEVICE_ID, 2000)
    assert (info.pitch_min, info.pitch_max) == pytest.approx((PITCH_MIN_RAD, PITCH_MAX_RAD))
    assert info.cap_flags & mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_LOCK
    assert not info.cap_flags & mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_ROLL_AXIS
    dev = m.device_information(0)
    assert dev.gimbal_device_id == GIMBAL_DEVICE_ID
    assert dev.vendor_name and dev.model_name


def test_attitude_status_is_the_reported_angles_in_the_vehicle_frame() -> None:
    m, g = _manager()
    g.on_attitude(GimbalAttitude(3_500_000, -30 * DEG, 20 * DEG))
    st = m.device_attitude_status(4_000_000)
    assert st.time_boot_ms == 3500 and st.gimbal_device_id == GIMBAL_DEVICE_ID
    assert st.flags & mav.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
    roll, pitch, yaw = euler_from_quat(st.q)
    assert (roll, pitch, yaw) == pytest.approx((0.0, -30 * DEG, 20 * DEG), abs=1e-6)


def test_configure_takes_releases_and_guards_control() -> None:
    m, _ = _manager()
    assert m.controls(OTHER)  # nobody in control: anyone may point
    # MAVSDK take_control(PRIMARY): own sysid/compid for primary and secondary
    assert m.configure((245, 190, 245, 190, 0, 0, 1), GCS) == (True, True)
    assert (m.primary, m.secondary) == (GCS, GCS)
    assert m.configure((-1, -1, -1, -1, 0, 0, 0), GCS) == (True, False)  # leave unchanged
    assert not m.controls(OTHER) and m.controls(GCS)
    assert not m.check_command(PITCHYAW, (0, 0, NAN, NAN, 12, 0, 1), OTHER)
    assert m.check_command(PITCHYAW, (0, 0, NAN, NAN, 12, 0, 1), GCS)
    assert not m.check_command(PITCHYAW, (0, 0, NAN, NAN, 12, 0, 7), GCS)  # another gimbal
    assert m.configure((-3, -3, -3, -3, 0, 0, 1), OTHER) == (True, False)  # not its to release
    assert m.configure((-3, -3, -3, -3, 0, 0, 1), GCS) == (True, True)  # MAVSDK release
    assert m.primary == (0, 0) and m.controls(OTHER)
    assert m.configure((-2, -2, -1, -1, 0, 0, 0), OTHER) == (True, True)  # "the sender"
    assert m.primary == OTHER
    assert m.configure((NAN, 0, 0, 0, 0, 0, 0), GCS) == (False, False)
    assert m.configure((1, 1, 1, 1, 0, 0, 5), GCS) == (False, False)  # unknown device


def test_set_attitude_angles_follow_and_lock_flags() -> None:
    m, g = _manager()
    follow = mav.GIMBAL_MANAGER_FLAGS_ROLL_LOCK | mav.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
    q = [float(c) for c in quat_from_euler(0.0, -45 * DEG, 30 * DEG)]
    assert m.on_message(_from(_set_attitude(follow, q), GCS), 0)
    assert (g.target.pitch_rad, g.target.yaw_rad, g.target.yaw_lock) == pytest.approx(
        (-45 * DEG, 30 * DEG, False)
    )
    lock = follow | mav.GIMBAL_MANAGER_FLAGS_YAW_LOCK
    assert m.on_message(_from(_set_attitude(lock, q), GCS), 0)
    assert g.target.yaw_lock and g.target.yaw_rad == pytest.approx(30 * DEG)
    py = mav.MAVLink_gimbal_manager_set_pitchyaw_message(1, 1, follow, 1, -0.2, 0.1, NAN, NAN)
    assert m.on_message(_from(py, GCS), 0)
    assert (g.target.pitch_rad, g.target.yaw_rad) == pytest.approx((-0.2, 0.1))
    other_dev = mav.MAVLink_gimbal_manager_set_pitchyaw_message(1, 1, 0, 4, 0.0, 0.0, NAN, NAN)
    assert not m.on_message(_from(other_dev, GCS), 0)
    assert (g.target.pitch_rad, g.target.yaw_rad) == pytest.approx((-0.2, 0.1))


def test_rate_setpoints_move_the_target_until_the_next_angle() -> None:
    m, g = _manager()
    nanq = [NAN, NAN, NAN, NAN]
    assert m.on_message(_from(_set_attitude(12, nanq, (5 * DEG, -10 * DEG)), GCS), 1_000_000)
    g.step(3_000_000)  # 2 s at +5 deg/s pitch, -10 deg/s yaw from nadir
    assert (g.target.pitch_rad, g.target.yaw_rad) == pytest.approx((-80 * DEG, -20 * DEG))
    g.step(60_000_000)  # pitch stops at the upper limit, yaw wraps
    assert g.target.pitch_rad == pytest.approx(PITCH_MAX_RAD)
    assert -math.pi <= g.target.yaw_rad <= math.pi
    q = [float(c) for c in quat_from_euler(0.0, 0.0, 0.0)]
    assert m.on_message(_from(_set_attitude(12, q), GCS), 61_000_000)
    g.step(70_000_000)  # an angle setpoint ends the rate
    assert (g.target.pitch_rad, g.target.yaw_rad) == pytest.approx((0.0, 0.0))
    assert not m.on_message(_from(_set_attitude(12, nanq), GCS), 0)  # neither angle nor rate


def test_manual_control_maps_minus_one_to_one_onto_the_range() -> None:
    m, g = _manager()
    mc = mav.MAVLink_gimbal_manager_set_manual_control_message(1, 1, 12, 0, -1.0, 0.5, NAN, NAN)
    assert m.on_message(_from(mc, GCS), 0)
    assert (g.target.pitch_rad, g.target.yaw_rad) == pytest.approx((PITCH_MIN_RAD, 90 * DEG))


def test_a_peer_not_in_control_cannot_move_the_gimbal() -> None:
    m, g = _manager()
    m.configure((-2, -2, -1, -1, 0, 0, 0), GCS)
    before = g.target
    q = [float(c) for c in quat_from_euler(0.0, 0.0, 0.0)]
    assert not m.on_message(_from(_set_attitude(12, q), OTHER), 0)
    assert g.target == before


# ---- through the vehicle ----------------------------------------------------------------------


class Gcs:
    """One GCS on link 0 of a real (headless) Vehicle."""

    def __init__(self, peer: tuple[int, int] = GCS) -> None:
        self.v = Vehicle(VehicleConfig(links=1))
        self.tx = mav.MAVLink(None, srcSystem=peer[0], srcComponent=peer[1])
        self.rx = mav.MAVLink(None)
        self.rx.robust_parsing = True

    def send(self, msg: mav.MAVLink_message) -> list[mav.MAVLink_message]:
        self.v.receive(0, msg.pack(self.tx), 0)
        return self.take()

    def take(self) -> list[mav.MAVLink_message]:
        out: list[mav.MAVLink_message] = []
        for frame in self.v.links[0].outgoing(self.v.now_us, 0):
            out.extend(self.rx.parse_buffer(frame) or [])
        return out

    def command(self, cmd: int, *p: float, tc: int = 1) -> list[mav.MAVLink_message]:
        p7 = [*p, *([0.0] * (7 - len(p)))]
        return self.send(mav.MAVLink_command_long_message(1, tc, cmd, 0, *p7))


def _acks(msgs: list[mav.MAVLink_message], cmd: int) -> list[int]:
    return [m.result for m in msgs if m.get_type() == "COMMAND_ACK" and m.command == cmd]


def test_vehicle_answers_discovery_from_the_autopilot_component() -> None:
    gcs = Gcs()
    for msg_id, name in (
        (mav.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION, "GIMBAL_MANAGER_INFORMATION"),
        (mav.MAVLINK_MSG_ID_GIMBAL_DEVICE_INFORMATION, "GIMBAL_DEVICE_INFORMATION"),
    ):
        out = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, msg_id)
        assert _acks(out, mav.MAV_CMD_REQUEST_MESSAGE) == [mav.MAV_RESULT_ACCEPTED]
        (info,) = [m for m in out if m.get_type() == name]
        assert (info.get_srcSystem(), info.get_srcComponent()) == (1, 1)
        assert info.gimbal_device_id == GIMBAL_DEVICE_ID


def test_vehicle_streams_status_and_attitude_at_5_hz() -> None:
    gcs = Gcs()
    gcs.take()
    seen: list[str] = []
    end_us = gcs.v.now_us + 1_000_000
    while gcs.v.now_us < end_us:  # the runner polls the link every tick
        gcs.v.tick()
        seen += [m.get_type() for m in gcs.take()]
    assert 4 <= seen.count("GIMBAL_MANAGER_STATUS") <= 6
    assert 4 <= seen.count("GIMBAL_DEVICE_ATTITUDE_STATUS") <= 6


def test_vehicle_take_control_point_and_release() -> None:
    gcs = Gcs()
    gcs.take()  # what is due at t = 0, the 5 Hz status among it
    out = gcs.command(CONFIGURE, 245, 190, 245, 190, 0, 0, 1)
    assert _acks(out, CONFIGURE) == [mav.MAV_RESULT_ACCEPTED]
    (st,) = [m for m in out if m.get_type() == "GIMBAL_MANAGER_STATUS"]  # at once, not at 5 Hz
    assert (st.primary_control_sysid, st.primary_control_compid) == GCS
    # MAVSDK set_angles(..., ONCE): DO_GIMBAL_MANAGER_PITCHYAW with param7 = device id
    out = gcs.command(PITCHYAW, -60.0, 0.0, NAN, NAN, 12, 0, 1)
    assert _acks(out, PITCHYAW) == [mav.MAV_RESULT_ACCEPTED]
    gcs.v.run_for(2.0)
    att = [m for m in gcs.take() if m.get_type() == "GIMBAL_DEVICE_ATTITUDE_STATUS"][-1]
    assert euler_from_quat(att.q)[1] == pytest.approx(-60 * DEG, abs=0.5 * DEG)
    # another GCS is refused while 245/190 holds control
    intruder = mav.MAVLink(None, srcSystem=OTHER[0], srcComponent=OTHER[1])
    cmd = mav.MAVLink_command_long_message(1, 1, PITCHYAW, 0, 0, 0, NAN, NAN, 12, 0, 1)
    gcs.v.receive(0, cmd.pack(intruder), 0)
    assert _acks(gcs.take(), PITCHYAW) == [mav.MAV_RESULT_DENIED]
    out = gcs.command(CONFIGURE, -3, -3, -3, -3, 0, 0, 1)
    assert _acks(out, CONFIGURE) == [mav.MAV_RESULT_ACCEPTED]
    (st,) = [m for m in out if m.get_type() == "GIMBAL_MANAGER_STATUS"]
    assert (st.primary_control_sysid, st.primary_control_compid) == (0, 0)


def test_vehicle_rate_message_moves_the_gimbal() -> None:
    gcs = Gcs()
    gcs.send(mav.MAVLink_gimbal_manager_set_pitchyaw_message(1, 1, 12, 1, NAN, NAN, 0.2, 0.0))
    gcs.v.run_for(2.0)
    assert gcs.v.payload.gimbal.target.pitch_rad == pytest.approx(-90 * DEG + 0.4, abs=0.02)
