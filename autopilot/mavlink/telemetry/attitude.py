"""The estimated attitude: ATTITUDE and ATTITUDE_QUATERNION (hot streams: each builder
shares its ``_args_*`` with its ``payload_*`` fast path)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.telemetry.view import TelemetryView

_ATT = mav.MAVLink_attitude_message
_ATTQ = mav.MAVLink_attitude_quaternion_message
_ATT_PACK = _ATT.unpacker.pack
_ATTQ_PACK = _ATTQ.unpacker.pack


class AttitudeTelemetry:
    """Builders of the attitude messages over one view."""

    __slots__ = ("_est", "v")

    def __init__(self, view: TelemetryView) -> None:
        self.v = view
        self._est = view.estimate

    def _args_attitude(self, sim_us: int) -> tuple[float, ...]:
        est = self._est()
        return (
            sim_us // 1000 & 0xFFFFFFFF,
            est.roll_rad,
            est.pitch_rad,
            est.yaw_rad,
            *est.rates_body_rad_s,
        )

    def attitude(self, sim_us: int) -> mav.MAVLink_message:
        return _ATT(*self._args_attitude(sim_us))

    def payload_attitude(self, sim_us: int) -> bytes:
        return _ATT_PACK(*self._args_attitude(sim_us))

    def _args_attitude_quaternion(self, sim_us: int) -> tuple[float, ...]:
        """The fields before repr_offset_q (always (0, 0, 0, 0): no offset)."""
        est = self._est()
        return (sim_us // 1000 & 0xFFFFFFFF, *est.quat_wxyz, *est.rates_body_rad_s)

    def attitude_quaternion(self, sim_us: int) -> mav.MAVLink_message:
        return _ATTQ(*self._args_attitude_quaternion(sim_us), [0.0] * 4)

    def payload_attitude_quaternion(self, sim_us: int) -> bytes:
        return _ATTQ_PACK(*self._args_attitude_quaternion(sim_us), 0.0, 0.0, 0.0, 0.0)
