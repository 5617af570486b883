"""Trajectory pieces: the leg target stays on its segment, brakes to a stop, and the
landing and braking arithmetic."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.navigation.flight_tasks import (
    LegTracker,
    MotionLimits,
    OrbitTask,
    OrbitYaw,
    land_descent_rate_m_s,
    stopping_point,
)
from autopilot.params.registry import default_store

try:
    from tests.unit.test_commander_sim import estimate_at
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import estimate_at  # type: ignore[no-redef]

LIMITS = MotionLimits(cruise_m_s=5.0, acc_m_s2=3.0, up_m_s=3.0, down_m_s=1.5)
coord = st.floats(-200.0, 200.0)
alt = st.floats(-60.0, -1.0)


@settings(max_examples=60, deadline=None)
@given(coord, coord, alt, coord, coord, alt)
def test_leg_target_stays_on_the_segment_and_arrives(
    n0: float, e0: float, d0: float, n1: float, e1: float, d1: float
) -> None:
    a, b = (n0, e0, d0), (n1, e1, d1)
    est = estimate_at(a)
    leg = LegTracker(a, b, LIMITS, 0.0, est)
    length = math.dist(a, b)
    for k in range(7000):  # up to 140 s (legs <= 570 m); a perfect vehicle sits on it
        sp = leg.step(est, 0.02, 0.0)
        p = sp.pos_ned_m
        # on the segment: |ap| + |pb| = |ab|
        assert math.dist(a, p) + math.dist(p, b) - length < 1e-6
        vh = math.hypot(sp.vel_ned_m_s[0], sp.vel_ned_m_s[1])
        assert vh <= LIMITS.cruise_m_s + 1e-9
        assert -LIMITS.up_m_s - 1e-9 <= sp.vel_ned_m_s[2] <= LIMITS.down_m_s + 1e-9
        est = estimate_at(p, vel=sp.vel_ned_m_s, time_us=k)
        if leg.finished:
            break
    assert leg.finished
    assert sp.pos_ned_m == b
    assert sp.vel_ned_m_s == (0.0, 0.0, 0.0)


def test_leg_duration_matches_trapezoid() -> None:
    # 100 m at 5 m/s with 3 m/s^2: ramps of 5/3 s cover 2 * 25/6 = 8.33 m,
    # cruise covers 91.67 m in 18.33 s: total 5/3 + 5/3 + 18.33 = 21.67 s
    a, b = (0.0, 0.0, -10.0), (100.0, 0.0, -10.0)
    est = estimate_at(a)
    leg = LegTracker(a, b, LIMITS, 0.0, est)
    steps = 0
    while not leg.finished:
        sp = leg.step(est, 0.02, 0.0)
        est = estimate_at(sp.pos_ned_m, vel=sp.vel_ned_m_s)
        steps += 1
    assert abs(steps * 0.02 - 21.67) < 0.1


def test_leg_waits_for_a_vehicle_held_back() -> None:
    a, b = (0.0, 0.0, -10.0), (100.0, 0.0, -10.0)
    stuck = estimate_at(a)
    leg = LegTracker(a, b, LIMITS, 0.0, stuck)
    for _ in range(1000):
        sp = leg.step(stuck, 0.02, 0.0)
    # lead limit: max(2 m, 1 s at 5 m/s) = 5 m ahead of the vehicle, no farther
    assert abs(sp.pos_ned_m[0] - 5.0) < 1e-6


def test_stopping_point_is_the_braking_distance_ahead() -> None:
    # 5 m/s north, 3 m/s^2: 25 / 6 = 4.17 m; 2 m/s down at 2 m/s^2: 4 / 4 = 1 m lower
    est = estimate_at((10.0, 0.0, -20.0), vel=(5.0, 0.0, 2.0))
    n, e, d = stopping_point(est, 3.0)
    assert abs(n - (10.0 + 25.0 / 6.0)) < 1e-9 and e == 0.0 and abs(d - (-19.0)) < 1e-9


def test_landing_speed_profile() -> None:
    p = default_store()  # MPC_LAND_SPEED 0.7, MPC_Z_VEL_MAX_DN 1.5, ALT1 10 m, ALT2 5 m
    assert land_descent_rate_m_s(p, 20.0) == 1.5
    assert land_descent_rate_m_s(p, 3.0) == 0.7
    assert abs(land_descent_rate_m_s(p, 7.5) - (0.7 + 0.8 * 0.5)) < 1e-12  # halfway: 1.1


def test_orbit_on_a_perfect_vehicle_keeps_radius_and_speed() -> None:
    est = estimate_at((10.0, 0.0, -10.0))  # on a 10 m circle around the origin
    orbit = OrbitTask((0.0, 0.0), -10.0, -10.0, 4.0, OrbitYaw.FRONT_TO_CENTER, LIMITS, est)
    assert orbit.circling
    for _ in range(1500):
        sp = orbit.step(est, 0.02)
        est = estimate_at(sp.pos_ned_m, vel=sp.vel_ned_m_s)
        assert abs(math.hypot(sp.pos_ned_m[0], sp.pos_ned_m[1]) - 10.0) < 1e-9
    assert abs(math.hypot(*sp.vel_ned_m_s[:2]) - 4.0) < 1e-9
    # counter-clockwise (negative radius): velocity at angle theta is (sin, -cos) * v
    theta = math.atan2(sp.pos_ned_m[1], sp.pos_ned_m[0])
    assert abs(sp.vel_ned_m_s[0] - 4.0 * math.sin(theta)) < 1e-9
    # facing the centre
    assert abs(math.remainder(sp.yaw_rad - (theta + math.pi), 2 * math.pi)) < 1e-9


def test_orbit_speed_limited_by_centripetal_acceleration() -> None:
    # v^2 / r <= 3 m/s^2 on r = 2 m: v <= sqrt(6) = 2.45 m/s
    est = estimate_at((2.0, 0.0, -10.0))
    orbit = OrbitTask((0.0, 0.0), -10.0, 2.0, 10.0, OrbitYaw.HOLD_INITIAL_HEADING, LIMITS, est)
    assert abs(orbit.speed_m_s - math.sqrt(6.0)) < 1e-9
