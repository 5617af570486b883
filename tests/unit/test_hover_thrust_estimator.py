"""The hover-thrust estimator (PX4's ZeroOrderHoverThrustEkf) on hand-made measurements, and
the velocity loop's switch from MPC_THR_HOVER to it without a thrust step."""

from __future__ import annotations

import math

import pytest

from autopilot.control.cascade import ControlCascade
from autopilot.control.gains import control_store
from autopilot.control.hover_thrust_estimator import HoverThrustEstimator
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import ControlMode, Setpoint

G = 9.80665
DT_S = 0.02
LEVEL = (1.0, 0.0, 0.0, 0.0)


def _est(
    acc_up_m_s2: float = 0.0, vel_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> Estimate:
    # level: specific force f_z = -(g + a_up) in body FRD
    return Estimate(
        0, (0.0, 0.0, -10.0), vel_ned, LEVEL, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0),
        (0.0, 0.0, -(G + acc_up_m_s2)),
    )  # fmt: skip


def _run(
    hte: HoverThrustEstimator, est: Estimate, thrust: float, seconds: float, t0_us: int = 0
) -> int:
    n = round(seconds / DT_S)
    for k in range(n):
        hte.update(est, thrust, True, t0_us + k * 20_000, DT_S)
    return t0_us + n * 20_000


def test_hovering_at_another_thrust_is_learnt_and_valid_after_two_seconds() -> None:
    hte = HoverThrustEstimator(control_store())
    assert hte.hover_thrust == pytest.approx(0.4987)  # starts from MPC_THR_HOVER
    # steady hover (a = 0) at thrust 0.6: the model a = g T / T_h - g has its root at T_h = T
    hte.update(_est(), 0.6, True, 0, DT_S)
    # first step: H = -g 0.6 / 0.4987² = -23.66, P = 0.01 (HTE_HT_ERR_INIT²) + tiny,
    # S = 23.66² 0.01 + 5 = 10.60, innovation 0 - (g 0.6 / 0.4987 - g) = -1.9917,
    # K = 0.01 (-23.66) / 10.60 = -0.02232: T_h = 0.4987 + 0.02232 * 1.9917 = 0.5432
    assert hte.innovation == pytest.approx(-1.9917, abs=1e-3)
    assert hte.hover_thrust == pytest.approx(0.5432, abs=1e-3)
    assert not hte.valid
    _run(hte, _est(), 0.6, 1.0, 20_000)
    assert hte.hover_thrust == pytest.approx(0.6, abs=0.005)
    assert hte.variance < 0.001
    assert not hte.valid  # small variance for less than 2 s
    _run(hte, _est(), 0.6, 1.5, 1_020_000)
    assert hte.valid


def test_an_outlier_fails_the_innovation_test_and_changes_nothing() -> None:
    hte = HoverThrustEstimator(control_store())
    _run(hte, _est(), 0.5, 3.0)
    before = hte.hover_thrust
    hte.update(_est(acc_up_m_s2=60.0), 0.5, True, 3_000_000, DT_S)  # a bump on the ground
    assert hte.test_ratio > 1.0
    assert hte.hover_thrust == before
    assert not hte.valid  # the failed test ends validity at once (PX4's hysteresis)


def test_a_sudden_change_of_hover_thrust_is_followed() -> None:
    # converged on 0.5, then a payload: hovering needs 0.7. The first innovations are far
    # outside the gate (g 0.7 / 0.5 - g = 3.9 m/s² against S ~ 1-5), the low-passed signed
    # test ratio passes 0.2 and the state variance is bumped until measurements pass again
    hte = HoverThrustEstimator(control_store())
    t = _run(hte, _est(), 0.5, 20.0)
    assert hte.hover_thrust == pytest.approx(0.5, abs=1e-3)
    _run(hte, _est(), 0.7, 30.0, t)
    assert hte.hover_thrust == pytest.approx(0.7, abs=0.01)


def test_on_the_ground_it_does_nothing() -> None:
    hte = HoverThrustEstimator(control_store())
    for k in range(200):
        hte.update(_est(), 0.2, False, k * 20_000, DT_S)
    assert hte.hover_thrust == pytest.approx(0.4987) and not hte.valid


def test_drag_is_added_back_to_the_measured_acceleration() -> None:
    # climbing at 2 m/s (vd = -2) at thrust 0.55 with a = 0: the airframe's drag
    # c v = 0.5 * 2 = 1 m/s² eats part of the thrust; with it modelled the hover thrust is
    # g T / (g + c v) = 9.80665 * 0.55 / 10.80665 = 0.4991, without it 0.55
    with_drag = HoverThrustEstimator(control_store())
    without = HoverThrustEstimator(control_store())
    climb = _est(vel_ned=(0.0, 0.0, -2.0))
    for k in range(500):
        with_drag.update(climb, 0.55, True, k * 20_000, DT_S, drag_per_mass_1_s=0.5)
        without.update(climb, 0.55, True, k * 20_000, DT_S)
    assert with_drag.hover_thrust == pytest.approx(0.4991, abs=0.002)
    assert without.hover_thrust == pytest.approx(0.55, abs=0.002)


def test_using_the_estimate_keeps_the_thrust_and_mpc_use_hte_0_ignores_it() -> None:
    ps = control_store()
    c = ControlCascade(ps)
    sp = Setpoint(ControlMode.POSITION, (0.0, 0.0, -12.0))  # 2 m above: climbs
    est = _est()
    for _ in range(50):
        c.update_outer(est, sp, DT_S)
    before = c.thrust_target
    c.on_hover_thrust_estimate(0.6, valid=True)
    assert c.hover_thrust == 0.6 and c.hover_thrust_estimated
    c.update_outer(est, sp, DT_S)
    # PX4's updateHoverThrust: the integrator absorbs the change; one more tick of the same
    # state moves the thrust only by that tick's integration (I 2 * 2 m/s * 0.02 s)
    assert c.thrust_target == pytest.approx(before, abs=0.01)
    ps.set("MPC_USE_HTE", 0)
    assert c.hover_thrust == pytest.approx(0.4987)
    c.on_hover_thrust_estimate(0.65, valid=True)
    assert c.hover_thrust == pytest.approx(0.4987) and not c.hover_thrust_estimated
    assert math.isfinite(c.thrust_target)
