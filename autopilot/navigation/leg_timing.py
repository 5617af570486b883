"""4-D legs: the speed that brings a leg's moving target to its waypoint on time.

A timed leg carries its duration (see docs/timed_missions.md: DO_CHANGE_SPEED before the
waypoint, param2 = length / time for any MAVLink vehicle, param4 = the leg time for this
one). Each outer tick the mission executor re-solves for the cruise speed from what is
left, so acceleration phases, wind and a late start are absorbed instead of accumulating.

With cruise v, end speed e <= v and acceleration a, covering r takes
t(v) = r / v + (v - e)^2 / (2 a v)  (cruise, then brake from v to e). Setting t(v) = tau:
v^2 - 2 (e + a tau) v + e^2 + 2 a r = 0, whose smaller root is the speed to fly.
"""

from __future__ import annotations

import math


def required_cruise_m_s(
    remaining_m: float, time_left_s: float, end_speed_m_s: float, acc_m_s2: float
) -> float:
    """Cruise speed that covers ``remaining_m`` in ``time_left_s`` ending at the end speed.

    Returns ``inf`` when no finite speed makes it (late already, or too far to brake in
    time); the caller clamps to its speed limit.
    """
    r = max(remaining_m, 0.0)
    tau = time_left_s
    if r <= 0.0:
        return 0.0
    if tau <= 0.0:
        return math.inf
    e = max(end_speed_m_s, 0.0)
    a = max(acc_m_s2, 1e-6)
    b = e + a * tau
    disc = b * b - e * e - 2.0 * a * r
    if disc < 0.0:
        return math.inf
    v = b - math.sqrt(disc)
    if v < e:  # slower than the end speed: the target passes the waypoint at v, no braking
        return r / tau
    return v


def min_leg_time_s(length_m: float, v_max_m_s: float, acc_m_s2: float) -> float:
    """Shortest time for a rest-to-rest leg at ``v_max_m_s`` and ``acc_m_s2`` (trapezoid,
    or triangle when the leg is too short to reach v_max): the feasibility check."""
    a = max(acc_m_s2, 1e-6)
    v = max(v_max_m_s, 1e-6)
    if length_m <= v * v / a:  # triangle: accelerate to the middle, brake to the end
        return 2.0 * math.sqrt(max(length_m, 0.0) / a)
    return length_m / v + v / a
