"""What the controller asks for: ATTITUDE_TARGET, POSITION_TARGET_LOCAL_NED (the
cascade's targets and the commander's setpoint) and SERVO_OUTPUT_RAW (the mixer's motor
commands as PWM: 1000 + 1000 x duty armed, 900 disarmed)."""

from __future__ import annotations

from typing import Final

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.telemetry.view import TelemetryView

PWM_DISARMED_US: Final = 900


class OutputTelemetry:
    """Builders of the control target and actuator output messages over one view."""

    __slots__ = ("_commander", "_controller", "v")

    def __init__(self, view: TelemetryView) -> None:
        self.v = view
        self._commander = view.commander
        self._controller = view.controller

    def attitude_target(self, sim_us: int) -> mav.MAVLink_message:
        cas = self._controller
        return mav.MAVLink_attitude_target_message(
            sim_us // 1000 & 0xFFFFFFFF,
            0,
            list(cas.attitude_target_quat),
            *cas.rates_target,
            cas.thrust_target,
        )

    def position_target_local_ned(self, sim_us: int) -> mav.MAVLink_message:
        sp = self.v.setpoint
        return mav.MAVLink_position_target_local_ned_message(
            sim_us // 1000 & 0xFFFFFFFF,
            mav.MAV_FRAME_LOCAL_NED,
            0,
            *sp.pos_ned_m,
            *sp.vel_ned_m_s,
            *sp.acc_ned_m_s2,
            sp.yaw_rad,
            sp.yaw_rate_rad_s,
        )

    def servo_output_raw(self, sim_us: int) -> mav.MAVLink_message:
        armed = self._commander.armed
        pwm = [round(1000 + 1000 * d) if armed else PWM_DISARMED_US for d in self.v.actuator_duty]
        return mav.MAVLink_servo_output_raw_message(
            sim_us & 0xFFFFFFFF, 0, *pwm, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
        )
