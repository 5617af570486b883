"""The stack's gimbal control: MAV_CMD_DO_MOUNT_CONTROL (205) and
MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW (1000) parsed into the target sent to the gimbal device."""

from __future__ import annotations

import math

import pytest

from autopilot.msg.camera import GimbalAttitude, GimbalTarget
from autopilot.payload import gimbal_control as gc

DEG = math.pi / 180.0
NAN = math.nan


def test_controller_starts_at_nadir_and_keeps_the_latest_report() -> None:
    g = gc.GimbalController()
    assert g.target == GimbalTarget(-90 * DEG, 0.0, False)
    assert (g.attitude.pitch_rad, g.attitude.yaw_rad) == (-90 * DEG, 0.0)
    g.on_attitude(GimbalAttitude(20_000, -80 * DEG, 3 * DEG))
    assert g.attitude == GimbalAttitude(20_000, -80 * DEG, 3 * DEG)
    # 1000 with yaw-in-earth-frame 64: locked to north at 30 deg, pitch -35
    assert g.command(gc.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [-35.0, 30.0, NAN, NAN, 64, 0, 0], 0.0)
    assert (g.target.pitch_rad, g.target.yaw_rad, g.target.yaw_lock) == pytest.approx(
        (-35 * DEG, 30 * DEG, True)
    )


def _angles(t: GimbalTarget | None) -> tuple[float, float, bool]:
    assert t is not None
    return t.pitch_rad / DEG, t.yaw_rad / DEG, t.yaw_lock


def test_mount_control_205_modes() -> None:
    cur = GimbalTarget(-90 * DEG, 0.0)
    t = gc.target_from_mount_control([-30.0, 5.0, 20.0, 0, 0, 0, 2], cur)
    assert _angles(t) == pytest.approx((-30.0, 20.0, False))
    kept = gc.target_from_mount_control([NAN, 0.0, NAN, 0, 0, 0, 2], cur)
    assert kept == cur
    assert gc.target_from_mount_control([0, 0, 0, 0, 0, 0, 1], cur) == GimbalTarget(0.0, 0.0)
    assert gc.target_from_mount_control([0, 0, 0, 0, 0, 0, 4], cur) is None  # GPS point
    assert gc.target_from_mount_control([0, 0, 0], cur) is None
    g = gc.GimbalController()
    assert not g.command(gc.MAV_CMD_DO_MOUNT_CONTROL, [0, 0, 0, 0, 0, 0, NAN], 0.0)
    assert not g.command(400, [0.0] * 7, 0.0)
    assert g.target == GimbalTarget(-90 * DEG, 0.0)  # refused: the target stays


def test_gimbal_manager_pitchyaw_1000_flags_and_nan() -> None:
    cur = GimbalTarget(-90 * DEG, 10 * DEG)
    t = gc.target_from_gimbal_pitchyaw([-45.0, NAN, NAN, NAN, 0, 0, 0], cur)
    assert _angles(t) == pytest.approx((-45.0, 10.0, False))
    # lock with yaw NaN: keep pointing where it points (vehicle 100° + 10° = 110° from north)
    lk = gc.target_from_gimbal_pitchyaw([NAN, NAN, NAN, NAN, 16, 0, 0], cur, 100 * DEG)
    assert _angles(lk) == pytest.approx((-90.0, 110.0, True))
    neutral = gc.target_from_gimbal_pitchyaw([-45.0, 30.0, NAN, NAN, 2, 0, 0], cur)
    assert neutral == GimbalTarget(0.0, 0.0)
    assert gc.target_from_gimbal_pitchyaw([0, 0, 0, 0, NAN, 0, 0], cur) is None


def test_target_toward_an_roi_by_hand() -> None:
    cur = GimbalTarget(-90 * DEG, 0.0)
    # ROI 40 m north-east-ish: (30, 40) away horizontally = 50 m, 50 m below -> -45°,
    # yaw atan2(40, 30) = 53.130° from north, locked to north
    t = gc.target_toward((10.0, -5.0, -50.0), (40.0, 35.0, 0.0), cur)
    assert (t.pitch_rad / DEG, t.yaw_rad / DEG, t.yaw_lock) == pytest.approx((-45.0, 53.1301, True))
    # straight below (0.3 m off): nadir, the yaw stays
    below = gc.target_toward((0.0, 0.0, -50.0), (0.3, 0.0, 0.0), GimbalTarget(0.0, 0.4, True))
    assert below == GimbalTarget(-90 * DEG, 0.4, True)


def test_roi_is_followed_until_a_gimbal_command_replaces_it() -> None:
    g = gc.GimbalController()
    g.set_roi((100.0, 0.0, 0.0))
    g.aim((0.0, 0.0, -100.0))  # 100 m south of it, 100 m up: -45°, yaw 0 (north)
    assert (g.target.pitch_rad / DEG, g.target.yaw_rad, g.target.yaw_lock) == pytest.approx(
        (-45.0, 0.0, True)
    )
    g.aim((100.0, -100.0, -100.0))  # now west of it: yaw 90° (east)
    assert g.target.yaw_rad == pytest.approx(90 * DEG)
    assert g.command(gc.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [-30.0, 0.0, NAN, NAN, 0, 0, 0], 0.0)
    assert g.roi_ned_m is None
    g.aim((0.0, 0.0, -100.0))  # no ROI: the command's target stays
    assert g.target == GimbalTarget(-30 * DEG, 0.0, False)


def test_rate_setpoints_integrate_clip_and_end_with_the_next_command() -> None:
    g = gc.GimbalController()
    assert not g.set_rates(NAN, NAN, 0)  # nothing to do: refused, nothing changes
    assert g.rates_rad_s is None
    g.command(gc.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, [-30.0, 10.0, NAN, NAN, 16, 0, 0], 0.0)
    assert g.set_rates(-1000 * DEG, NAN, 1_000_000)  # clips at MAX_RATE_RAD_S, yaw holds
    g.step(1_100_000)
    assert g.target.pitch_rad == pytest.approx(-30 * DEG - 0.1 * gc.MAX_RATE_RAD_S)
    assert (g.target.yaw_rad, g.target.yaw_lock) == pytest.approx((10 * DEG, True))
    g.step(10_000_000)
    assert g.target.pitch_rad == pytest.approx(gc.PITCH_MIN_RAD)  # held at the lower limit
    g.step(9_000_000)  # time going back changes nothing
    assert g.target.pitch_rad == pytest.approx(gc.PITCH_MIN_RAD)
    assert g.command(gc.MAV_CMD_DO_MOUNT_CONTROL, [-10.0, 0, 0.0, 0, 0, 0, 2], 0.0)
    assert g.rates_rad_s is None
    g.step(20_000_000)
    assert g.target.pitch_rad == pytest.approx(-10 * DEG)
