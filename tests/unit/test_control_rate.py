"""Rate loop: body-rate PID per axis -> normalised torques in [-1, 1]."""

from __future__ import annotations

import pytest

from autopilot.control.rate_control import RateController


def _ctl() -> RateController:
    return RateController((0.15, 0.15, 0.4), (0.2, 0.2, 0.1), (0.0, 0.0, 0.0), (0.3, 0.3, 0.3), 0.0)


def test_first_step_is_p_plus_one_integration_step() -> None:
    ctl = _ctl()
    t = ctl.update((0.0, 0.0, 0.0), (1.0, -2.0, 0.5), 0.004)
    # roll: 0.15 * 1 + 0.2 * 1 * 0.004 = 0.1508; pitch: -0.3 - 0.0016; yaw: 0.2 + 0.0002
    assert t == pytest.approx((0.1508, -0.3016, 0.2002))


def test_output_is_clamped_to_unit_torque() -> None:
    ctl = _ctl()
    assert ctl.update((0.0, 0.0, 0.0), (100.0, -100.0, 100.0), 0.004) == (1.0, -1.0, 1.0)


def test_integrator_limit() -> None:
    ctl = _ctl()
    for _ in range(10_000):
        ctl.update((0.0, 0.0, 0.0), (1.0, -1.0, 1.0), 0.004)
    assert ctl.integrals == pytest.approx((0.3, -0.3, 0.3))


def test_mixer_saturation_stops_integrator_growth_per_axis_group() -> None:
    ctl = _ctl()
    ctl.update((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.1)  # integrals 0.02, 0.02, 0.01
    before = ctl.integrals
    ctl.update((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.1, rp_limited=False, yaw_limited=True)
    assert ctl.integrals[2] == before[2]  # yaw held
    assert ctl.integrals[0] == pytest.approx(before[0] + 0.02)  # roll still integrates
    ctl.update((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.1, rp_limited=True, yaw_limited=False)
    assert ctl.integrals[0] == pytest.approx(before[0] + 0.02)  # roll/pitch held now
    # but an error that unwinds the integrator is taken even while limited
    ctl.update((0.0, 0.0, 0.0), (-1.0, -1.0, -1.0), 0.1, rp_limited=True, yaw_limited=True)
    assert ctl.integrals[0] == pytest.approx(before[0])


def test_derivative_acts_on_measured_rate() -> None:
    ctl = RateController((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.01, 0.0, 0.0), (0.3, 0.3, 0.3), 0.0)
    ctl.update((0.0, 0.0, 0.0), (5.0, 0.0, 0.0), 0.004)
    # rate rises 0.04 rad/s in 4 ms = 10 rad/s^2: torque -0.01 * 10 = -0.1
    t = ctl.update((0.04, 0.0, 0.0), (5.0, 0.0, 0.0), 0.004)
    assert t[0] == pytest.approx(-0.1)


def test_reset() -> None:
    ctl = _ctl()
    ctl.update((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 1.0)
    ctl.reset()
    assert ctl.integrals == (0.0, 0.0, 0.0)
