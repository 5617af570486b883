"""The gimbal manager of MAVLink Gimbal Protocol v2, as PX4's ``gimbal`` module runs it: the
autopilot (component 1) manages the one gimbal, which is not a MAVLink component of its own
(gimbal_device_id 1: "a non-MAVLink gimbal on the autopilot", so MAVSDK asks compid 1 for
GIMBAL_DEVICE_INFORMATION as well).

Sans-I/O, like ``camera_component.py``: builders for GIMBAL_MANAGER_INFORMATION (on
REQUEST_MESSAGE), GIMBAL_DEVICE_INFORMATION, GIMBAL_MANAGER_STATUS and
GIMBAL_DEVICE_ATTITUDE_STATUS (streamed, the latter from the gimbal's reported angles);
:meth:`GimbalManager.on_message` applies GIMBAL_MANAGER_SET_ATTITUDE / SET_PITCHYAW /
SET_MANUAL_CONTROL; :meth:`GimbalManager.configure` is MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE
(who is in primary control); :meth:`GimbalManager.check_command` screens the gimbal commands
a peer sends (device id, control). The composition root moves the messages.

Control follows PX4: while nobody has taken primary control, anyone may point the gimbal;
once a sysid/compid took it, other peers' gimbal commands and messages are refused (the
stack's own mission items and follow task bypass the manager, as PX4's do).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from pymavlink.dialects.v20 import common as mav

from autopilot.lib.geodesy import wrap_pi
from autopilot.lib.rotation import euler_from_quat, quat_from_euler
from autopilot.payload.gimbal_control import (
    MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
    MAV_CMD_DO_MOUNT_CONTROL,
    MAV_CMD_DO_SET_ROI_LOCATION,
    MAV_CMD_DO_SET_ROI_NONE,
    MAX_RATE_RAD_S,
    PITCH_MAX_RAD,
    PITCH_MIN_RAD,
    GimbalController,
)

MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE = 1001
GIMBAL_DEVICE_ID = 1
"""A gimbal without its own MAVLink component, driven by the autopilot (PX4 reports 1)."""
MANAGER_TYPES = frozenset(
    {
        "GIMBAL_MANAGER_SET_ATTITUDE",
        "GIMBAL_MANAGER_SET_PITCHYAW",
        "GIMBAL_MANAGER_SET_MANUAL_CONTROL",
    }
)
"""The messages :meth:`GimbalManager.on_message` takes (addressed to the autopilot)."""
MANAGER_COMMANDS = frozenset({MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE})
GUARDED_COMMANDS = frozenset(
    {
        MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
        MAV_CMD_DO_MOUNT_CONTROL,
        MAV_CMD_DO_SET_ROI_LOCATION,
        MAV_CMD_DO_SET_ROI_NONE,
    }
)
"""Gimbal commands from peers that :meth:`GimbalManager.check_command` screens."""

_FLAGS_YAW_LOCK = mav.GIMBAL_MANAGER_FLAGS_YAW_LOCK  # 16
_FLAGS_EARTH = mav.GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME  # 64
_FLAGS_ROLL_PITCH_LOCK = mav.GIMBAL_MANAGER_FLAGS_ROLL_LOCK | mav.GIMBAL_MANAGER_FLAGS_PITCH_LOCK
_CAP_FLAGS = (
    mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_NEUTRAL
    | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_RETRACT
    | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_AXIS
    | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_PITCH_LOCK
    | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_AXIS
    | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_FOLLOW
    | mav.GIMBAL_MANAGER_CAP_FLAGS_HAS_YAW_LOCK
    | mav.GIMBAL_MANAGER_CAP_FLAGS_CAN_POINT_LOCATION_GLOBAL
)
"""Roll is held level (no roll axis); yaw is limited to +-180 deg (no infinite yaw)."""
_NAN = math.nan
_LEAVE, _SET_SENDER, _REMOVE = -1, -2, -3  # DO_GIMBAL_MANAGER_CONFIGURE's special values

Peer = tuple[int, int]
NOBODY: Peer = (0, 0)


def _pitch_yaw_from_quat(q: Sequence[float]) -> tuple[float, float] | None:
    """(pitch, yaw) in rad of a w, x, y, z quaternion; None if it is not finite or zero."""
    if len(q) != 4 or not all(math.isfinite(c) for c in q):
        return None
    n = math.sqrt(sum(c * c for c in q))
    if n < 1e-6:
        return None
    _, pitch, yaw = euler_from_quat([c / n for c in q])
    return pitch, yaw


class GimbalManager:
    """Gimbal Protocol v2 state of the one gimbal: who controls it, and the messages."""

    __slots__ = ("_gimbal", "_vehicle_yaw", "primary", "secondary")

    def __init__(self, gimbal: GimbalController, vehicle_yaw_rad: Callable[[], float]) -> None:
        self._gimbal = gimbal
        self._vehicle_yaw = vehicle_yaw_rad
        """The estimated heading: converts a yaw between vehicle and earth frames."""
        self.primary: Peer = NOBODY
        """(sysid, compid) in primary control; (0, 0): nobody."""
        self.secondary: Peer = NOBODY

    # ---- control -------------------------------------------------------------------------
    def controls(self, peer: Peer) -> bool:
        """May ``peer`` point the gimbal: nobody took primary control, or ``peer`` did."""
        return self.primary == NOBODY or self.primary == peer

    def _device_ok(self, device_id: float) -> bool:
        """0 (all gimbals), our device id, or unset (NaN: a v1-style sender)."""
        return not math.isfinite(device_id) or round(device_id) in (0, GIMBAL_DEVICE_ID)

    def check_command(self, command: int, params7: Sequence[float], peer: Peer) -> bool:
        """A peer's gimbal command (:data:`GUARDED_COMMANDS`) may go on to the controller:
        it names our gimbal (PITCHYAW param7, ROI param1; MOUNT_CONTROL has no device id)
        and ``peer`` may point it. False: the caller answers DENIED."""
        if command == MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW and not self._device_ok(params7[6]):
            return False
        if command in (MAV_CMD_DO_SET_ROI_LOCATION, MAV_CMD_DO_SET_ROI_NONE) and not (
            self._device_ok(params7[0])
        ):
            return False
        return self.controls(peer)

    def configure(self, params7: Sequence[float], peer: Peer) -> tuple[bool, bool]:
        """MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE: (accepted, control changed).

        param1/2 primary sysid/compid, param3/4 secondary: >= 0 that peer, -1 unchanged,
        -2 the sender, -3 release (if the sender holds it); param7 the device id."""
        if len(params7) < 7 or not self._device_ok(params7[6]):
            return False, False
        if not all(math.isfinite(x) for x in params7[:4]):
            return False, False
        new_p = self._resolve(self.primary, params7[0], params7[1], peer)
        new_s = self._resolve(self.secondary, params7[2], params7[3], peer)
        if new_p is None or new_s is None:
            return False, False
        changed = (new_p, new_s) != (self.primary, self.secondary)
        self.primary, self.secondary = new_p, new_s
        return True, changed

    @staticmethod
    def _resolve(current: Peer, sysid: float, compid: float, sender: Peer) -> Peer | None:
        s, c = round(sysid), round(compid)
        if (s, c) == (_LEAVE, _LEAVE):
            return current
        if (s, c) == (_SET_SENDER, _SET_SENDER):
            return sender
        if (s, c) == (_REMOVE, _REMOVE):
            return NOBODY if current == sender else current
        if 0 <= s <= 255 and 0 <= c <= 255:
            return (s, c)
        return None

    # ---- setpoints -----------------------------------------------------------------------
    def on_message(self, msg: mav.MAVLink_message, sim_us: int) -> bool:
        """A :data:`MANAGER_TYPES` message addressed to us; True if it moved the target
        (refused: another gimbal, a sender not in control, no usable setpoint)."""
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if not self._device_ok(msg.gimbal_device_id) or not self.controls(peer):
            return False
        t = msg.get_type()
        flags = int(msg.flags)
        if t == "GIMBAL_MANAGER_SET_ATTITUDE":
            angles = _pitch_yaw_from_quat(msg.q)
            if angles is not None:
                return self._angles(angles[0], angles[1], flags)
            return self._gimbal.set_rates(msg.angular_velocity_y, msg.angular_velocity_z, sim_us)
        if t == "GIMBAL_MANAGER_SET_PITCHYAW":
            if math.isfinite(msg.pitch) or math.isfinite(msg.yaw):
                return self._angles(msg.pitch, msg.yaw, flags)
            return self._gimbal.set_rates(msg.pitch_rate, msg.yaw_rate, sim_us)
        if t == "GIMBAL_MANAGER_SET_MANUAL_CONTROL":  # normalised -1..1 (PX4 input_mavlink)
            if math.isfinite(msg.pitch) or math.isfinite(msg.yaw):
                half = 0.5 * (PITCH_MAX_RAD - PITCH_MIN_RAD)
                pitch = PITCH_MIN_RAD + half * (1.0 + max(-1.0, min(1.0, msg.pitch)))
                yaw = math.pi * max(-1.0, min(1.0, msg.yaw))
                return self._angles(pitch, yaw, flags)
            return self._gimbal.set_rates(
                MAX_RATE_RAD_S * msg.pitch_rate, MAX_RATE_RAD_S * msg.yaw_rate, sim_us
            )
        return False

    def _angles(self, pitch_rad: float, yaw_rad: float, flags: int) -> bool:
        """An angle setpoint through the controller's DO_GIMBAL_MANAGER_PITCHYAW parsing
        (same flags, same NaN-keeps rules), so both paths cannot disagree."""
        p = (math.degrees(pitch_rad), math.degrees(yaw_rad), _NAN, _NAN, float(flags), 0.0, 0.0)
        return self._gimbal.command(MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, p, self._vehicle_yaw())

    # ---- messages ------------------------------------------------------------------------
    def builders(self) -> dict[int, Callable[[int], mav.MAVLink_message]]:
        """msg id -> builder(sim_us), for the telemetry source (REQUEST_MESSAGE, streams)."""
        return {
            mav.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION: self.manager_information,
            mav.MAVLINK_MSG_ID_GIMBAL_MANAGER_STATUS: self.manager_status,
            mav.MAVLINK_MSG_ID_GIMBAL_DEVICE_INFORMATION: self.device_information,
            mav.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: self.device_attitude_status,
        }

    def manager_information(self, sim_us: int) -> mav.MAVLink_message:
        return mav.MAVLink_gimbal_manager_information_message(
            sim_us // 1000 & 0xFFFFFFFF, _CAP_FLAGS, GIMBAL_DEVICE_ID,
            0.0, 0.0, PITCH_MIN_RAD, PITCH_MAX_RAD, -math.pi, math.pi,
        )  # fmt: skip

    def device_information(self, sim_us: int) -> mav.MAVLink_message:
        caps = (
            mav.GIMBAL_DEVICE_CAP_FLAGS_HAS_NEUTRAL
            | mav.GIMBAL_DEVICE_CAP_FLAGS_HAS_RETRACT
            | mav.GIMBAL_DEVICE_CAP_FLAGS_HAS_PITCH_AXIS
            | mav.GIMBAL_DEVICE_CAP_FLAGS_HAS_PITCH_LOCK
            | mav.GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_AXIS
            | mav.GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_FOLLOW
            | mav.GIMBAL_DEVICE_CAP_FLAGS_HAS_YAW_LOCK
        )
        return mav.MAVLink_gimbal_device_information_message(
            sim_us // 1000 & 0xFFFFFFFF, b"hexsitl", b"sim 2-axis gimbal", b"", 0, 0, 0,
            caps, 0, 0.0, 0.0, PITCH_MIN_RAD, PITCH_MAX_RAD, -math.pi, math.pi,
            GIMBAL_DEVICE_ID, 0,
        )  # fmt: skip

    def manager_status(self, sim_us: int) -> mav.MAVLink_message:
        """Who controls the gimbal and the frame of the current target (MAVSDK's
        control status; sent at 5 Hz and at once when control changes)."""
        lock = self._gimbal.target.yaw_lock
        flags = _FLAGS_ROLL_PITCH_LOCK | (_FLAGS_YAW_LOCK | _FLAGS_EARTH if lock else 0)
        p, s = self.primary, self.secondary
        return mav.MAVLink_gimbal_manager_status_message(
            sim_us // 1000 & 0xFFFFFFFF, flags, GIMBAL_DEVICE_ID, p[0], p[1], s[0], s[1]
        )

    def device_attitude_status(self, sim_us: int) -> mav.MAVLink_message:
        """The gimbal's reported angles: earth-frame pitch (roll held level), yaw relative
        to the vehicle (GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME), as a w, x, y, z quaternion."""
        a = self._gimbal.attitude
        q = quat_from_euler(0.0, a.pitch_rad, wrap_pi(a.yaw_rad))
        flags = (
            mav.GIMBAL_DEVICE_FLAGS_ROLL_LOCK
            | mav.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
            | mav.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
        )
        return mav.MAVLink_gimbal_device_attitude_status_message(
            0, 0, a.time_us // 1000 & 0xFFFFFFFF, flags, [float(c) for c in q],
            _NAN, _NAN, _NAN, 0, _NAN, _NAN, GIMBAL_DEVICE_ID,
        )  # fmt: skip
