"""PID: the law y = KP e + KI ∫e − KD d(meas)/dt, its anti-windup and its reset."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.control.pid import PID


def test_proportional_only() -> None:
    pid = PID(3.0)
    # 3 * 2 = 6
    assert pid.update(2.0, 0.0, 0.01) == pytest.approx(6.0)


def test_integral_accumulates_error_times_dt() -> None:
    pid = PID(1.0, ki=0.5)
    out = 0.0
    for _ in range(10):
        out = pid.update(1.0, 0.0, 0.1)
    # integral = 0.5 * (10 * 1.0 * 0.1) = 0.5; output = 1 * 1 + 0.5 = 1.5
    assert pid.integral == pytest.approx(0.5)
    assert out == pytest.approx(1.5)


def test_integral_limit_clamps() -> None:
    pid = PID(0.0, ki=1.0, integral_limit=0.3)
    for _ in range(100):
        pid.update(1.0, 0.0, 0.1)
    assert pid.integral == pytest.approx(0.3)
    for _ in range(100):
        pid.update(-1.0, 0.0, 0.1)
    assert pid.integral == pytest.approx(-0.3)


def test_no_windup_while_output_saturated() -> None:
    pid = PID(1.0, ki=1.0, output_limit=1.0)
    for _ in range(100):
        out = pid.update(5.0, 0.0, 0.1)
        assert out == 1.0
    # a naive integrator would hold 1 * 5 * 0.1 * 100 = 50 here
    assert pid.integral == pytest.approx(0.0)
    assert pid.saturated == 1.0
    # so the output follows a reversed error at once: -0.5 * 1 + 0 (+ one step of I)
    assert pid.update(-0.5, 0.0, 0.1) == pytest.approx(-0.5 - 0.05)


def test_integral_held_while_proportional_saturates_low() -> None:
    pid = PID(10.0, ki=1.0, output_limit=1.0)
    pid.reset(integral=0.5)
    # 10 * -1 + 0.5 = -9.5 saturates low; integrating -1 would only deepen it: trim kept
    assert pid.update(-1.0, 0.0, 0.1) == -1.0
    assert pid.integral == pytest.approx(0.5)
    assert pid.saturated == -1.0
    # inside the linear range it integrates again ...
    pid.update(0.04, 0.0, 0.1)
    # ... 10 * 0.04 + (0.5 + 0.004) = 0.904: not saturated, integral grew by 1 * 0.04 * 0.1
    assert pid.integral == pytest.approx(0.504)


def test_downstream_limit_blocks_only_the_pushing_direction() -> None:
    pid = PID(0.0, ki=1.0)
    pid.update(1.0, 0.0, 0.1, limit_dir=1.0)
    assert pid.integral == 0.0  # positive error into a high saturation: held
    pid.update(-1.0, 0.0, 0.1, limit_dir=1.0)
    assert pid.integral == pytest.approx(-0.1)  # negative error gets out of it: integrates


def test_derivative_is_on_measurement_so_setpoint_steps_do_not_kick() -> None:
    pid = PID(0.0, kd=0.2)
    pid.update(0.0, 1.0, 0.01)
    # error jumps from 0 to 10, measurement stays 1: no derivative kick
    assert pid.update(10.0, 1.0, 0.01) == pytest.approx(0.0)


def test_derivative_of_a_ramp_unfiltered() -> None:
    pid = PID(0.0, kd=0.2)
    pid.update(0.0, 0.0, 0.1)
    # measurement rises 0.1 per 0.1 s = 1 /s: output = -0.2 * 1
    assert pid.update(0.0, 0.1, 0.1) == pytest.approx(-0.2)


def test_derivative_filter_is_first_order() -> None:
    # cut-off f with tau = 1/(2 pi f); choose f so that tau = dt = 0.1 s -> alpha = 0.5
    pid = PID(0.0, kd=1.0, d_cutoff_hz=1.0 / (2.0 * math.pi * 0.1))
    pid.update(0.0, 0.0, 0.1)
    # raw derivative 1 /s, filtered 0.5 * 1 = 0.5 -> output -0.5
    assert pid.update(0.0, 0.1, 0.1) == pytest.approx(-0.5)
    # raw stays 1: 0.5 + 0.5 * (1 - 0.5) = 0.75
    assert pid.update(0.0, 0.2, 0.1) == pytest.approx(-0.75)


def test_reset_clears_integral_and_derivative_history() -> None:
    pid = PID(0.0, ki=1.0, kd=1.0)
    pid.update(1.0, 0.0, 0.1)
    pid.update(1.0, 5.0, 0.1)
    pid.reset()
    assert pid.integral == 0.0
    # the first sample after reset has no previous measurement: no derivative spike
    assert pid.update(0.0, 100.0, 0.1) == 0.0


@given(
    st.lists(st.floats(-100.0, 100.0), min_size=1, max_size=50),
    st.floats(0.1, 10.0),
)
def test_output_never_exceeds_limit(errors: list[float], limit: float) -> None:
    pid = PID(2.0, ki=3.0, kd=0.1, output_limit=limit, integral_limit=limit / 2.0)
    meas = 0.0
    for e in errors:
        meas += e * 0.01
        out = pid.update(e, meas, 0.01)
        assert -limit <= out <= limit
        assert abs(pid.integral) <= limit / 2.0
