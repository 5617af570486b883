"""autopilot.navigation.trajectory: the thesis's five references, 4-D waypoint legs, anchoring, the
run-up from rest, and the commander's feedforward lead on an onboard trajectory.

Analytic derivatives are checked against central differences of the position (and of the
velocity), hand values at t = 0 and at t = pi / 0.9 (half a period of the 0.9 rad/s
circles, where cos = -1 and sin = 0)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.commander.onboard_trajectory import OnboardTrajectory as _OnboardTrajectory
from autopilot.navigation.trajectory import (
    THESIS_CASES,
    THESIS_DURATION_S,
    AxisTrajectory,
    RunUp,
    Shifted,
    ThesisCase,
    TimedPolyline,
    TimedWaypoint,
    Trajectory,
    anchored_at,
    ramp,
    thesis_case,
)

H = 1e-5
HALF_PERIOD_S = math.pi / 0.9
E_HALF = math.exp(-0.1 * HALF_PERIOD_S)  # e^{-0.34907} = 0.705347


def _central(traj: Trajectory, t: float) -> tuple[list[float], list[float]]:
    """(dp/dt, dv/dt) by central differences with step H."""
    (p1, v1, _), (p2, v2, _) = traj.sample(t - H), traj.sample(t + H)
    dp = [(b - a) / (2 * H) for a, b in zip(p1, p2, strict=True)]
    dv = [(b - a) / (2 * H) for a, b in zip(v1, v2, strict=True)]
    return dp, dv


def _assert_derivatives(traj: Trajectory, t: float, tol: float) -> None:
    _, v, a = traj.sample(t)
    dp, dv = _central(traj, t)
    assert dp == pytest.approx(list(v), abs=tol)
    assert dv == pytest.approx(list(a), abs=tol)


@pytest.mark.parametrize("case", THESIS_CASES, ids=lambda c: c.case_id)
@settings(max_examples=40, deadline=None)
@given(t=st.floats(min_value=0.0, max_value=THESIS_DURATION_S))
def test_thesis_derivatives_match_finite_differences(case: ThesisCase, t: float) -> None:
    # central-difference error ~ H^2 |p'''| / 6 ~ 1e-10, rounding ~ 1e-16 * 40 m / 1e-5 ~ 1e-9
    _assert_derivatives(case.trajectory, t, 1e-5)


def test_every_thesis_case_starts_at_the_origin() -> None:
    # all five formulas vanish at t = 0: 5*0, 5(1 - cos 0), 5 sin 0, 10(e^0 - 1)
    for case in THESIS_CASES:
        assert case.trajectory.sample(0.0)[0] == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
        assert case.trajectory.duration_s == THESIS_DURATION_S


def test_case_4_1_hand_values() -> None:
    p, v, a = thesis_case("4.1").trajectory.sample(0.0)
    # v = (5, 5, -10 * 0.1 * e^0) = (5, 5, -1); a = (0, 0, 10 * 0.01) = (0, 0, 0.1)
    assert v == pytest.approx((5.0, 5.0, -1.0))
    assert a == pytest.approx((0.0, 0.0, 0.1))
    p, v, a = thesis_case("4.1").trajectory.sample(HALF_PERIOD_S)
    # x = y = 5 * 3.49066 = 17.4533; z = 10 (0.705347 - 1) = -2.94653
    assert p == pytest.approx((17.4533, 17.4533, -2.94653), abs=1e-4)
    assert v == pytest.approx((5.0, 5.0, -E_HALF))
    assert a == pytest.approx((0.0, 0.0, 0.1 * E_HALF))


def test_case_4_2_hand_values() -> None:
    _, v, a = thesis_case("4.2").trajectory.sample(0.0)
    # x' = 5 * 0.9 sin 0 = 0, x'' = 5 * 0.81 cos 0 = 4.05
    assert v[:2] == pytest.approx((0.0, 5.0))
    assert a[:2] == pytest.approx((4.05, 0.0))
    p, v, a = thesis_case("4.2").trajectory.sample(HALF_PERIOD_S)
    # x = 5 (1 - cos pi) = 10, x' = 4.5 sin pi = 0, x'' = 4.05 cos pi = -4.05
    assert (p[0], v[0], a[0]) == pytest.approx((10.0, 0.0, -4.05), abs=1e-12)


def test_case_4_3_hand_values() -> None:
    _, v, a = thesis_case("4.3").trajectory.sample(0.0)
    # y' = 5 * 0.9 cos 0 = 4.5, y'' = -5 * 0.81 sin 0 = 0
    assert (v[1], a[1]) == pytest.approx((4.5, 0.0))
    p, v, a = thesis_case("4.3").trajectory.sample(HALF_PERIOD_S)
    # y = 5 sin pi = 0, y' = 4.5 cos pi = -4.5
    assert (p[1], v[1], a[1]) == pytest.approx((0.0, -4.5, 0.0), abs=1e-12)


def test_case_4_4_hand_values() -> None:
    _, v, a = thesis_case("4.4").trajectory.sample(0.0)
    # x' = 2.7 sin 0 = 0, y' = 3 * 0.9 = 2.7; x'' = 3 * 0.81 = 2.43, y'' = 0
    assert v[:2] == pytest.approx((0.0, 2.7))
    assert a[:2] == pytest.approx((2.43, 0.0))
    p, v, a = thesis_case("4.4").trajectory.sample(HALF_PERIOD_S)
    # the far side of the circle: (6, 0), flying west at 2.7 m/s, accelerating south
    assert p[:2] == pytest.approx((6.0, 0.0), abs=1e-12)
    assert v[:2] == pytest.approx((0.0, -2.7), abs=1e-12)
    assert a[:2] == pytest.approx((-2.43, 0.0), abs=1e-12)


def test_case_4_5_hand_values() -> None:
    _, v, a = thesis_case("4.5").trajectory.sample(0.0)
    # r = 3, r' = 0.2: x' = 0.2 (1 - 1) + 3 * 0.9 * 0 = 0; y' = 0.2 * 0 + 2.7 = 2.7
    # x'' = 2 * 0.2 * 0.9 * 0 + 3 * 0.81 = 2.43; y'' = 2 * 0.2 * 0.9 * 1 - 0 = 0.36
    assert v[:2] == pytest.approx((0.0, 2.7))
    assert a[:2] == pytest.approx((2.43, 0.36))
    p, v, a = thesis_case("4.5").trajectory.sample(HALF_PERIOD_S)
    # r = 3 + 0.2 * 3.4907 = 3.6981: x = 2r = 7.3963, y = 0
    # x' = 0.2 * 2 = 0.4, y' = 0 - 3.6981 * 0.9 = -3.3283
    # x'' = 0 - 3.6981 * 0.81 = -2.9955, y'' = -0.36
    assert p[:2] == pytest.approx((7.3963, 0.0), abs=1e-4)
    assert v[:2] == pytest.approx((0.4, -3.3283), abs=1e-4)
    assert a[:2] == pytest.approx((-2.9955, -0.36), abs=1e-4)


def test_amplitudes_are_the_documented_ones() -> None:
    got = {c.case_id: c.amplitude_m for c in THESIS_CASES}
    assert got == {
        "4.1": (5.0, 5.0, 10.0),
        "4.2": (5.0, 5.0, 10.0),
        "4.3": (5.0, 5.0, 10.0),
        "4.4": (3.0, 3.0, 10.0),
        "4.5": (3.0, 3.0, 10.0),
    }
    with pytest.raises(KeyError):
        thesis_case("4.6")


# ---------------------------------------------------------------- 4-D waypoints

WPS = (
    TimedWaypoint(0.0, (0.0, 0.0, -10.0)),
    TimedWaypoint(10.0, (30.0, 0.0, -10.0)),
    TimedWaypoint(15.0, (30.0, 0.0, -10.0)),  # a 5 s wait
    TimedWaypoint(25.0, (30.0, 40.0, -20.0)),
)


@pytest.mark.parametrize("profile", ["trapezoid", "smooth"])
def test_polyline_reaches_each_waypoint_at_rest_on_time(profile: str) -> None:
    traj = TimedPolyline(WPS, profile, acc_m_s2=2.0)  # type: ignore[arg-type]
    assert traj.duration_s == 25.0
    for wp in WPS:
        p, v, _ = traj.sample(wp.time_s)
        assert p == pytest.approx(wp.pos_ned_m, abs=1e-9)
        assert v == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    assert traj.sample(12.5)[0] == pytest.approx((30.0, 0.0, -10.0))  # waiting
    assert traj.sample(-1.0)[0] == WPS[0].pos_ned_m
    assert traj.sample(99.0) == (WPS[-1].pos_ned_m, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_trapezoid_hand_values() -> None:
    traj = TimedPolyline(WPS[:2], "trapezoid", acc_m_s2=2.0)
    # 30 m in 10 s at 2 m/s^2: v = (2*10 - sqrt(400 - 4*2*30)) / 2 = (20 - 12.649) / 2 = 3.675
    # ramps last 3.675 / 2 = 1.838 s; mid-leg (t = 5) cruising at 3.675 m/s north, p = 15
    p, v, a = traj.sample(5.0)
    assert p[0] == pytest.approx(15.0)
    assert v == pytest.approx((3.6754, 0.0, 0.0), abs=1e-4)
    assert a == (0.0, 0.0, 0.0)
    _, v, a = traj.sample(1.0)  # accelerating: v = 2 * 1 = 2
    assert v[0] == pytest.approx(2.0) and a[0] == pytest.approx(2.0)
    _, v, a = traj.sample(9.0)  # braking: v = 2 * (10 - 9) = 2
    assert v[0] == pytest.approx(2.0) and a[0] == pytest.approx(-2.0)


def test_smooth_profile_peaks_at_mid_leg() -> None:
    traj = TimedPolyline(WPS[:2], "smooth")
    # minimum jerk at u = 1/2: s = d/2, v = 1.875 d / T = 1.875 * 3 = 5.625, a = 0
    p, v, a = traj.sample(5.0)
    assert p[0] == pytest.approx(15.0)
    assert v[0] == pytest.approx(5.625)
    assert a[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("profile", ["trapezoid", "smooth"])
@settings(max_examples=60, deadline=None)
@given(t=st.floats(min_value=0.01, max_value=24.99))
def test_polyline_derivatives_match_finite_differences(profile: str, t: float) -> None:
    traj = TimedPolyline(WPS, profile, acc_m_s2=2.0)  # type: ignore[arg-type]
    _, v, _ = traj.sample(t)
    dp, _ = _central(traj, t)
    assert dp == pytest.approx(list(v), abs=1e-4)
    if profile == "smooth":  # the trapezoid's acceleration steps at the ramp ends
        _assert_derivatives(traj, t, 1e-4)


def test_polyline_refuses_impossible_legs() -> None:
    # 30 m in 5 s needs 4 * 30 / 25 = 4.8 m/s^2 > 2
    with pytest.raises(ValueError, match=r"leg 0 -> 1.*4\.80 m/s"):
        TimedPolyline((WPS[0], TimedWaypoint(5.0, (30.0, 0.0, -10.0))), acc_m_s2=2.0)
    with pytest.raises(ValueError, match="not after"):
        TimedPolyline((WPS[1], WPS[0]))
    with pytest.raises(ValueError):
        TimedPolyline(())


# ---------------------------------------------------------------- anchoring


def test_shifted_holds_the_first_point_until_it_starts() -> None:
    inner = AxisTrajectory(ramp(2.0), ramp(0.0), ramp(-1.0), 10.0)
    s = Shifted(inner, (100.0, 50.0, -20.0), start_s=5.0)
    assert s.duration_s == 15.0
    assert s.sample(1.0) == ((100.0, 50.0, -20.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    # 3 s after the start: (100 + 2*3, 50, -20 - 3)
    assert s.sample(8.0) == ((106.0, 50.0, -23.0), (2.0, 0.0, -1.0), (0.0, 0.0, 0.0))


def test_anchored_at_moves_the_first_point() -> None:
    traj = TimedPolyline(WPS[1:])  # starts at (30, 0, -10) at t = 10
    a = anchored_at(traj, (0.0, 0.0, -50.0))
    assert a.sample(0.0)[0] == pytest.approx((0.0, 0.0, -50.0))
    assert a.sample(25.0)[0] == pytest.approx((0.0, 40.0, -60.0))


# ---------------------------------------------------------------- run-up


def test_run_up_hand_values_for_the_helix() -> None:
    # 4.4 at t = 0: p = 0, v = (0, 2.7, -1), a = (2.43, 0, 0.1) (3 x 0.9 = 2.7, 3 x 0.81)
    r = RunUp(thesis_case("4.4").trajectory, 4.0)
    assert r.duration_s == 4.0 + THESIS_DURATION_S
    # start = p0 - T (v0 / 2 - T a0 / 12): x 16 x 2.43 / 12 = 3.24; y -4 x 1.35 = -5.4;
    # z -4 x (-0.5 - 0.4 / 12) = 2.1333
    assert r.start_ned_m == pytest.approx((3.24, -5.4, 2.0 + 2.0 / 15.0))
    p, v, a = r.sample(0.0)
    assert p == pytest.approx(r.start_ned_m) and v == (0.0, 0.0, 0.0) and a == (0.0, 0.0, 0.0)
    # half-way (s = 0.5): h01 = 0.5, h11 = -0.125, d01 = 1.5 / T, d11 = -0.25
    _, v, a = r.sample(2.0)
    assert v == pytest.approx((4.0 * 2.43 * -0.125, 2.7 * 0.5, -0.5 + 0.4 * -0.125))
    assert a == pytest.approx((2.43 * -0.25, 2.7 * 1.5 / 4.0, -1.5 / 4.0 + 0.1 * -0.25))
    # at the join: the reference's own state at its t = 0, then the reference itself
    p, v, a = r.sample(4.0 - 1e-9)
    assert [*p, *v, *a] == pytest.approx([0, 0, 0, 0, 2.7, -1, 2.43, 0, 0.1], abs=1e-6)
    # (t - 4 loses the last bits of t, hence approx)
    (p1, v1, a1), (p2, v2, a2) = r.sample(4.0 + 3.0), thesis_case("4.4").trajectory.sample(3.0)
    assert [*p1, *v1, *a1] == pytest.approx([*p2, *v2, *a2], abs=1e-12)


@pytest.mark.parametrize("case", THESIS_CASES, ids=lambda c: c.case_id)
@settings(max_examples=30, deadline=None)
@given(t=st.floats(min_value=0.01, max_value=3.99), run_up_s=st.floats(2.0, 8.0))
def test_run_up_derivatives_match_finite_differences(
    case: ThesisCase, t: float, run_up_s: float
) -> None:
    r = RunUp(case.trajectory, run_up_s)
    _assert_derivatives(r, t * run_up_s / 4.0, 1e-5)


def test_run_up_refuses_a_non_positive_length() -> None:
    with pytest.raises(ValueError, match="run_up_s"):
        RunUp(thesis_case("4.1").trajectory, 0.0)


# ---------------------------------------------------------------- onboard feedforward lead


def test_onboard_trajectory_takes_the_acceleration_ahead() -> None:
    # the 4.4 helix from t = 0 at 1 s of sim time, origin (10, 0, -20), lead 0.1 s
    helix = thesis_case("4.4").trajectory
    ob = _OnboardTrajectory(helix, 1_000_000, (10.0, 0.0, -20.0), 0.0, lead_s=0.1)
    sp = ob.setpoint(3_000_000)  # t = 2 s
    p, v, _ = helix.sample(2.0)
    assert sp.pos_ned_m == pytest.approx((10.0 + p[0], p[1], -20.0 + p[2]))
    assert sp.vel_ned_m_s == v  # position and velocity at t: the lead moves no setpoint
    # x acceleration 3 x 0.81 cos(0.9 x 2.1) = 2.43 cos 1.89 = -0.7653
    assert sp.acc_ned_m_s2 == helix.sample(2.1)[2]
    assert sp.acc_ned_m_s2[0] == pytest.approx(2.43 * math.cos(1.89))
    # within the lead of the end: the last point's acceleration; past it: held at rest
    assert ob.setpoint(1_000_000 + 29_950_000).acc_ned_m_s2 == helix.sample(30.0)[2]
    assert ob.setpoint(32_000_000).acc_ned_m_s2 == (0.0, 0.0, 0.0)
    no_lead = _OnboardTrajectory(helix, 1_000_000, (10.0, 0.0, -20.0), 0.0)
    assert no_lead.setpoint(3_000_000).acc_ned_m_s2 == helix.sample(2.0)[2]
