"""4-D leg timing: the cruise speed that arrives on time, and the feasibility bound."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.navigation.leg_timing import min_leg_time_s, required_cruise_m_s


def leg_time_s(r: float, v: float, e: float, a: float) -> float:
    """Cruise at v then brake to e at a: r / v + (v - e)^2 / (2 a v)."""
    return r / v + (v - e) ** 2 / (2.0 * a * v)


def test_stop_at_the_end_hand_computed() -> None:
    # r = 100 m, tau = 25 s, e = 0, a = 3: v = 75 - sqrt(75^2 - 600) = 75 - 70.887 = 4.113
    v = required_cruise_m_s(100.0, 25.0, 0.0, 3.0)
    assert v == pytest.approx(75.0 - math.sqrt(5025.0), rel=1e-12)
    assert leg_time_s(100.0, v, 0.0, 3.0) == pytest.approx(25.0)


def test_pass_through_at_cruise_is_distance_over_time() -> None:
    # end speed 8 m/s but 100 m in 25 s needs only 4 m/s: no braking, 100 / 25
    assert required_cruise_m_s(100.0, 25.0, 8.0, 3.0) == 4.0


def test_late_or_impossible_asks_for_infinite_speed() -> None:
    assert required_cruise_m_s(10.0, 0.0, 0.0, 3.0) == math.inf
    # 100 m to stop in 5 s at 3 m/s^2: even a triangle needs 2 sqrt(100 / 3) = 11.5 s
    assert required_cruise_m_s(100.0, 5.0, 0.0, 3.0) == math.inf
    assert required_cruise_m_s(0.0, 5.0, 0.0, 3.0) == 0.0


def test_min_leg_time_trapezoid_and_triangle() -> None:
    # 100 m at 10 m/s, 2 m/s^2: 100 / 10 + 10 / 2 = 15 s
    assert min_leg_time_s(100.0, 10.0, 2.0) == 15.0
    # 20 m at 10 m/s, 2 m/s^2 never reaches 10 m/s (needs 50 m): 2 sqrt(20 / 2) = 6.32 s
    assert min_leg_time_s(20.0, 10.0, 2.0) == 2.0 * math.sqrt(10.0)


@given(st.floats(1.0, 500.0), st.floats(0.0, 10.0), st.floats(0.5, 6.0), st.floats(1.0, 3.0))
def test_the_solved_speed_takes_exactly_the_time_left(
    r: float, e: float, a: float, slack: float
) -> None:
    tau = slack * min_leg_time_s(r, 30.0, a) + 1.0
    v = required_cruise_m_s(r, tau, e, a)
    assert math.isfinite(v) and v > 0.0
    e_eff = min(e, v)
    assert leg_time_s(r, v, e_eff, a) == pytest.approx(tau, rel=1e-6)
