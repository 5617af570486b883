"""One telemetry source for the links, composed of the per-concern builders.

The endpoints decide *when* a message is due (per-link rates, REQUEST_MESSAGE); this
decides *what* it says, from a :class:`~.view.TelemetryView` only: what the flight stack
knows, never simulator truth."""

from __future__ import annotations

from collections.abc import Callable

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.telemetry.attitude import AttitudeTelemetry
from autopilot.mavlink.telemetry.estimator import EstimatorTelemetry
from autopilot.mavlink.telemetry.health import sensor_bits
from autopilot.mavlink.telemetry.mission import MissionTelemetry
from autopilot.mavlink.telemetry.outputs import OutputTelemetry
from autopilot.mavlink.telemetry.position import PositionTelemetry
from autopilot.mavlink.telemetry.sensors import SensorTelemetry
from autopilot.mavlink.telemetry.status import StatusTelemetry
from autopilot.mavlink.telemetry.view import TelemetryView

PayloadFn = Callable[[int], bytes]
Builder = Callable[[int], mav.MAVLink_message | None]

_ATT = mav.MAVLink_attitude_message
_ATTQ = mav.MAVLink_attitude_quaternion_message
_GPI = mav.MAVLink_global_position_int_message
_LPN = mav.MAVLink_local_position_ned_message
_ALT = mav.MAVLink_altitude_message
_ESS = mav.MAVLink_extended_sys_state_message
_SYS = mav.MAVLink_sys_status_message
_GPS = mav.MAVLink_gps_raw_int_message
_VFR = mav.MAVLink_vfr_hud_message


class VehicleTelemetry:
    """The vehicle's ``TelemetrySource``: ``build(msg_id, sim_us)`` returns a fresh message.

    The builders of the messages the vehicle itself sends (HEARTBEAT and
    EXTENDED_SYS_STATE on a state change, HOME_POSITION when home moves,
    MISSION_ITEM_REACHED) and those tests read are attributes too."""

    def __init__(self, view: TelemetryView) -> None:
        self.view = view
        st = StatusTelemetry(view)
        pos = PositionTelemetry(view)
        att = AttitudeTelemetry(view)
        out = OutputTelemetry(view)
        sen = SensorTelemetry(view)
        est = EstimatorTelemetry(view)
        mis = MissionTelemetry(view)
        self.heartbeat = st.heartbeat
        self.sys_status = st.sys_status
        self.extended_sys_state = st.extended_sys_state
        self.gps_raw_int = sen.gps_raw_int
        self.gps_status = sen.gps_status
        self.vibration = sen.vibration
        self.wind_cov = est.wind_cov
        self.mission_item_reached = mis.mission_item_reached
        self.home_position = pos.home_position
        self._builders: dict[int, Builder] = {
            mav.MAVLINK_MSG_ID_HEARTBEAT: st.heartbeat,
            mav.MAVLINK_MSG_ID_SYS_STATUS: st.sys_status,
            mav.MAVLINK_MSG_ID_SYSTEM_TIME: st.system_time,
            mav.MAVLINK_MSG_ID_BATTERY_STATUS: st.battery_status,
            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: st.autopilot_version,
            mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: st.extended_sys_state,
            mav.MAVLINK_MSG_ID_GPS_RAW_INT: sen.gps_raw_int,
            mav.MAVLINK_MSG_ID_GPS_STATUS: sen.gps_status,
            mav.MAVLINK_MSG_ID_HIGHRES_IMU: sen.highres_imu,
            mav.MAVLINK_MSG_ID_SCALED_PRESSURE: sen.scaled_pressure,
            mav.MAVLINK_MSG_ID_VIBRATION: sen.vibration,
            mav.MAVLINK_MSG_ID_ATTITUDE: att.attitude,
            mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: att.attitude_quaternion,
            mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: pos.local_position_ned,
            mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: pos.global_position_int,
            mav.MAVLINK_MSG_ID_ALTITUDE: pos.altitude,
            mav.MAVLINK_MSG_ID_VFR_HUD: pos.vfr_hud,
            mav.MAVLINK_MSG_ID_HOME_POSITION: pos.home_position,
            mav.MAVLINK_MSG_ID_ODOMETRY: pos.odometry,
            mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: out.servo_output_raw,
            mav.MAVLINK_MSG_ID_ATTITUDE_TARGET: out.attitude_target,
            mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: out.position_target_local_ned,
            mav.MAVLINK_MSG_ID_ESTIMATOR_STATUS: est.estimator_status,
            mav.MAVLINK_MSG_ID_WIND_COV: est.wind_cov,
            mav.MAVLINK_MSG_ID_MISSION_CURRENT: mis.mission_current,
        }
        self._fast: dict[int, tuple[PayloadFn, bytes]] = {
            _ATT.id: (att.payload_attitude, bytes((_ATT.crc_extra,))),
            _ATTQ.id: (att.payload_attitude_quaternion, bytes((_ATTQ.crc_extra,))),
            _GPI.id: (pos.payload_global_position_int, bytes((_GPI.crc_extra,))),
            _LPN.id: (pos.payload_local_position_ned, bytes((_LPN.crc_extra,))),
            _ALT.id: (pos.payload_altitude, bytes((_ALT.crc_extra,))),
            _ESS.id: (st.payload_extended_sys_state, bytes((_ESS.crc_extra,))),
            _SYS.id: (st.payload_sys_status, bytes((_SYS.crc_extra,))),
            _GPS.id: (sen.payload_gps_raw_int, bytes((_GPS.crc_extra,))),
            _VFR.id: (pos.payload_vfr_hud, bytes((_VFR.crc_extra,))),
        }

    def register(self, builders: dict[int, Builder]) -> None:
        """Add the builders of another part of the vehicle (the gimbal manager's): what
        REQUEST_MESSAGE and the streams of those ids then send."""
        self._builders.update(builders)

    def supported(self) -> frozenset[int]:
        return frozenset(self._builders)

    def payload_builders(self) -> dict[int, tuple[PayloadFn, bytes]]:
        """The fast path of the hot streams (104 of the ~115 default frames per second):
        msg id -> (payload(sim_us), crc_extra byte), the payload of ``build(msg_id)``
        packed straight from the same field values without a message object. Each pair
        shares one ``_args_*`` method with its builder, so their content cannot differ
        (tests/protocol/test_codec_fast.py compares the frames)."""
        return dict(self._fast)

    def build(self, msg_id: int, sim_us: int) -> mav.MAVLink_message | None:
        builder = self._builders.get(msg_id)
        return builder(sim_us) if builder is not None else None

    def sensor_bits(self) -> tuple[int, int, int]:
        """(present, enabled, healthy) SYS_STATUS bitmasks from the stack's own checks."""
        return sensor_bits(self.view)

    def battery_remaining_frac(self) -> float:
        """The battery's state of charge 0..1 as telemetry reports it."""
        return self.view.battery.remaining_frac()
