"""What the commander asks the control cascade for, one value per loop tick.

Records here are ``@dataclass(init=False)`` with ``Final`` fields and a written-out
``__init__``: mypyc compiles that constructor natively (a dataclass-generated one is an
interpreted call per object, ~0.7 us); mypy keeps the fields read-only, so hashing them
by value (``unsafe_hash``) stays as safe as it was when they were frozen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Final

NAN: Final = math.nan


class ControlMode(Enum):
    """Which loops the cascade closes."""

    IDLE = 0  # motors stopped (disarmed) or spinning at idle (armed on the ground)
    POSITION = 1  # position (+ velocity/acceleration feedforward) -> ... -> mixer
    VELOCITY = 2  # velocity (+ acceleration feedforward)
    ATTITUDE = 3  # attitude quaternion + collective thrust
    RATES = 4  # body rates + collective thrust


@dataclass(init=False, slots=True, unsafe_hash=True)
class Setpoint:
    """A control target. NaN in a component means "not commanded" (hold / no feedforward).

    ``pos_ned_m`` about home; ``vel_ned_m_s`` and ``acc_ned_m_s2`` are feedforward in
    POSITION mode and the target in VELOCITY mode. In POSITION/VELOCITY, a NaN horizontal
    position with a given velocity flies that velocity. ``thrust`` is normalised 0..1
    (ATTITUDE/RATES only). ``max_speed_m_s`` limits the horizontal speed (NaN: parameter).
    """

    mode: Final[ControlMode]
    pos_ned_m: Final[tuple[float, float, float]]
    vel_ned_m_s: Final[tuple[float, float, float]]
    acc_ned_m_s2: Final[tuple[float, float, float]]
    yaw_rad: Final[float]
    yaw_rate_rad_s: Final[float]
    quat_wxyz: Final[tuple[float, float, float, float]]
    rates_body_rad_s: Final[tuple[float, float, float]]
    thrust: Final[float]
    max_speed_m_s: Final[float]
    max_climb_m_s: Final[float]
    max_descent_m_s: Final[float]

    def __init__(
        self,
        mode: ControlMode,
        pos_ned_m: tuple[float, float, float] = (NAN, NAN, NAN),
        vel_ned_m_s: tuple[float, float, float] = (NAN, NAN, NAN),
        acc_ned_m_s2: tuple[float, float, float] = (NAN, NAN, NAN),
        yaw_rad: float = NAN,
        yaw_rate_rad_s: float = NAN,
        quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
        rates_body_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
        thrust: float = 0.0,
        max_speed_m_s: float = NAN,
        max_climb_m_s: float = NAN,
        max_descent_m_s: float = NAN,
    ) -> None:
        self.mode = mode
        self.pos_ned_m = pos_ned_m
        self.vel_ned_m_s = vel_ned_m_s
        self.acc_ned_m_s2 = acc_ned_m_s2
        self.yaw_rad = yaw_rad
        self.yaw_rate_rad_s = yaw_rate_rad_s
        self.quat_wxyz = quat_wxyz
        self.rates_body_rad_s = rates_body_rad_s
        self.thrust = thrust
        self.max_speed_m_s = max_speed_m_s
        self.max_climb_m_s = max_climb_m_s
        self.max_descent_m_s = max_descent_m_s


IDLE = Setpoint(ControlMode.IDLE)
