"""What the commander asks the control cascade for, one value per loop tick."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

NAN = math.nan


class ControlMode(Enum):
    """Which loops the cascade closes."""

    IDLE = 0  # motors stopped (disarmed) or spinning at idle (armed on the ground)
    POSITION = 1  # position (+ velocity/acceleration feedforward) -> ... -> mixer
    VELOCITY = 2  # velocity (+ acceleration feedforward)
    ATTITUDE = 3  # attitude quaternion + collective thrust
    RATES = 4  # body rates + collective thrust


@dataclass(frozen=True, slots=True)
class Setpoint:
    """A control target. NaN in a component means "not commanded" (hold / no feedforward).

    ``pos_ned_m`` about home; ``vel_ned_m_s`` and ``acc_ned_m_s2`` are feedforward in
    POSITION mode and the target in VELOCITY mode. In POSITION/VELOCITY, a NaN horizontal
    position with a given velocity flies that velocity. ``thrust`` is normalised 0..1
    (ATTITUDE/RATES only). ``max_speed_m_s`` limits the horizontal speed (NaN: parameter).
    """

    mode: ControlMode
    pos_ned_m: tuple[float, float, float] = (NAN, NAN, NAN)
    vel_ned_m_s: tuple[float, float, float] = (NAN, NAN, NAN)
    acc_ned_m_s2: tuple[float, float, float] = (NAN, NAN, NAN)
    yaw_rad: float = NAN
    yaw_rate_rad_s: float = NAN
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    rates_body_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thrust: float = 0.0
    max_speed_m_s: float = NAN
    max_climb_m_s: float = NAN
    max_descent_m_s: float = NAN


IDLE = Setpoint(ControlMode.IDLE)
