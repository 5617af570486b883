"""Attitude loop: quaternion error -> body rates, tilt before heading, rate limits."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.control.attitude_control import AttitudeController
from autopilot.lib.rotation import quat_from_euler, quat_multiply

LEVEL = (1.0, 0.0, 0.0, 0.0)
NO_LIMIT = (100.0, 100.0, 100.0)


def test_no_error_no_rates() -> None:
    ctl = AttitudeController()
    q = quat_from_euler(0.2, -0.1, 1.0)
    assert ctl.update(q, q) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_roll_error_by_hand() -> None:
    ctl = AttitudeController((6.5, 6.5, 2.8), 0.4, NO_LIMIT)
    # error quaternion (cos 0.05, sin 0.05, 0, 0): p = 6.5 * 2 sin(0.05) = 0.64973
    assert ctl.update(LEVEL, quat_from_euler(0.1, 0.0, 0.0)) == pytest.approx(
        (0.64973, 0.0, 0.0), abs=1e-5
    )


def test_pitch_error_is_body_frame_whatever_the_heading() -> None:
    ctl = AttitudeController((6.5, 6.5, 2.8), 0.4, NO_LIMIT)
    rates = ctl.update(quat_from_euler(0.0, 0.0, 2.0), quat_from_euler(0.0, -0.1, 2.0))
    assert rates == pytest.approx((0.0, -0.64973, 0.0), abs=1e-5)


def test_yaw_error_by_hand() -> None:
    ctl = AttitudeController((6.5, 6.5, 2.8), 0.4, NO_LIMIT)
    # only yaw_w = 0.4 of the 0.2 rad heading error enters: half-angle 0.04 rad; the gain
    # is 2.8 / 0.4 = 7: r = 7 * 2 sin(0.04) = 0.55985
    assert ctl.update(LEVEL, quat_from_euler(0.0, 0.0, 0.2)) == pytest.approx(
        (0.0, 0.0, 0.55985), abs=1e-5
    )


def test_yaw_rate_feedforward_level() -> None:
    ctl = AttitudeController()
    assert ctl.update(LEVEL, LEVEL, 0.3) == pytest.approx((0.0, 0.0, 0.3))


def test_rates_are_limited() -> None:
    ctl = AttitudeController((6.5, 6.5, 2.8), 0.4, (3.0, 2.0, 1.0))
    p, q, r = ctl.update(LEVEL, quat_from_euler(1.0, -1.0, 2.0))
    assert abs(p) <= 3.0 and abs(q) <= 2.0 and abs(r) <= 1.0
    # large errors saturate at the limit, with their sign
    assert ctl.update(LEVEL, quat_from_euler(1.0, 0.0, 0.0))[0] == 3.0
    assert ctl.update(LEVEL, quat_from_euler(0.0, -1.0, 0.0))[1] == -2.0
    assert ctl.update(LEVEL, quat_from_euler(0.0, 0.0, -2.0))[2] == -1.0


@given(
    st.floats(-1.2, 1.2),
    st.floats(-1.2, 1.2),
    st.floats(-math.pi, math.pi),
    st.floats(-0.8, 0.8),
    st.floats(-0.8, 0.8),
    st.floats(-math.pi, math.pi),
    st.floats(-3.0, 3.0),
)
def test_heading_error_does_not_change_the_tilt_correction(
    r0: float, p0: float, y0: float, r1: float, p1: float, y1: float, dyaw: float
) -> None:
    """Tilt first: two targets with the same thrust axis but any heading difference ask
    for the same roll/pitch rate magnitude (the tilt part is never traded for yaw)."""
    ctl = AttitudeController((6.5, 6.5, 2.8), 0.4, NO_LIMIT)
    q = quat_from_euler(r0, p0, y0)
    target = quat_from_euler(r1, p1, y1)
    # rotating the target about its own body z keeps its thrust axis
    turned = quat_multiply(target, (math.cos(dyaw / 2), 0.0, 0.0, math.sin(dyaw / 2)))
    a = ctl.update(q, target)
    b = ctl.update(q, turned)
    assert math.hypot(a[0], a[1]) == pytest.approx(math.hypot(b[0], b[1]), abs=1e-9)


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi))
def test_rates_turn_toward_the_target(r1: float, p1: float, y1: float) -> None:
    """One small step along the commanded rates reduces the attitude error."""
    ctl = AttitudeController((6.5, 6.5, 2.8), 0.4, NO_LIMIT)
    q = quat_from_euler(0.1, -0.2, 0.3)
    target = quat_from_euler(r1, p1, y1)

    def err(a: tuple[float, ...]) -> float:
        dot = abs(sum(x * y for x, y in zip(a, target, strict=True)))
        return 2.0 * math.acos(min(1.0, dot))

    p, qq, r = ctl.update(q, target)
    h = 1e-4
    dq = (1.0, 0.5 * p * h, 0.5 * qq * h, 0.5 * r * h)  # body-frame rotation: q ⊗ dq
    raw = quat_multiply(q, dq)
    n = math.sqrt(sum(c * c for c in raw))
    stepped = tuple(c / n for c in raw)
    if err(q) > 1e-3:
        assert err(stepped) < err(q)
