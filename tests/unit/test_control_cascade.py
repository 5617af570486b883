"""ControlCascade wiring: IDLE duties, pass-through modes, parameter reload, defaults."""

from __future__ import annotations

import math

import pytest

from autopilot.control import airframe_params
from autopilot.control.cascade import ControlCascade
from autopilot.control.gains import PARAMS, control_store
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import IDLE, ControlMode, Setpoint
from autopilot.params.registry import MAX_NAME_LEN
from sim.rotors import steady_rotor_speed_rad_s
from sim.vehicle_params import DEFAULT_VEHICLE as P
from sim.vehicle_params import GRAVITY_M_S2

V = 16.2


def _est(
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
    pos: tuple[float, float, float] = (0.0, 0.0, -10.0),
    rates: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Estimate:
    return Estimate(0, pos, (0.0, 0.0, 0.0), quat, 0.0, 0.0, 0.0, rates, (0.0, 0.0, -9.8))


def test_hover_thrust_default_matches_the_default_vehicle() -> None:
    # m g / (6 kT Ωmax²) = 19.8094 / (6 * 8.54858e-6 * 774400) = 19.8094 / 39.7201 = 0.4987
    hover = P.mass_kg * GRAVITY_M_S2 / (6 * P.kt_n_s2 * P.max_rotor_rad_s**2)
    default = next(p.default for p in airframe_params.PARAMS if p.name == "MPC_THR_HOVER")
    assert default == pytest.approx(hover, abs=0.01)


def test_param_names_are_px4_length_and_unique() -> None:
    names = [p.name for p in PARAMS]
    assert len(names) == len(set(names))
    assert all(len(n) <= MAX_NAME_LEN for n in names)
    assert next(p.default for p in PARAMS if p.name == "MPC_TILTMAX_AIR") == 45.0


def test_idle_duties_zero_when_disarmed_spin_arm_when_armed() -> None:
    c = ControlCascade(control_store())
    c.update_outer(_est(), IDLE, 0.02)
    assert c.update_inner(_est(), V, 0.004) == (0.0,) * 6
    c.armed = True
    assert c.update_inner(_est(), V, 0.004) == (0.12,) * 6
    assert c.idle_duty == 0.12


def test_idle_duty_is_well_below_lift_off() -> None:
    # at duty 0.12 on a full pack each rotor settles at Ω(2.0 V); 6 kT Ω² must be << m g
    w = steady_rotor_speed_rad_s(P, 0.12 * 16.8)
    assert 6 * P.kt_n_s2 * w * w < 0.1 * P.mass_kg * GRAVITY_M_S2


def test_hover_at_setpoint_gives_equal_duties() -> None:
    c = ControlCascade(control_store())
    sp = Setpoint(ControlMode.POSITION, (0.0, 0.0, -10.0), yaw_rad=0.0)
    c.update_outer(_est(), sp, 0.02)
    d = c.update_inner(_est(), V, 0.004)
    assert max(d) - min(d) < 1e-12
    # thrust MPC_THR_HOVER 0.4987 * 39.72 N = 19.809 N: Ω² = 19.809 / (6 kT) = 386 200,
    # Ω = 621.5 rad/s (the hover speed); d = (9.5442e-6 * 386 200 + 0.0086 * 621.5) / 16.2
    # = (3.6860 + 5.3449) / 16.2 = 0.5575
    assert d[0] == pytest.approx(0.5575, abs=1e-3)


def test_attitude_mode_is_a_pass_through() -> None:
    c = ControlCascade(control_store())
    sp = Setpoint(ControlMode.ATTITUDE, quat_wxyz=(2.0, 0.0, 0.0, 0.0), thrust=0.6)
    c.update_outer(_est(), sp, 0.02)
    assert c.attitude_target_quat == (1.0, 0.0, 0.0, 0.0)  # normalised
    assert c.thrust_target == 0.6
    c.update_outer(_est(), Setpoint(ControlMode.ATTITUDE, thrust=7.0), 0.02)
    assert c.thrust_target == 1.0


def test_rates_mode_is_a_pass_through() -> None:
    c = ControlCascade(control_store())
    sp = Setpoint(ControlMode.RATES, rates_body_rad_s=(0.1, -0.2, 0.3), thrust=0.5)
    c.update_outer(_est(), sp, 0.02)
    c.update_inner(_est(), V, 0.004)
    assert c.rates_target == (0.1, -0.2, 0.3)
    tp, tq, tr = c.torque_target
    assert tp > 0.0 and tq < 0.0 and tr > 0.0


def test_gains_are_reread_on_param_change() -> None:
    store = control_store()
    c = ControlCascade(store)
    tilted = (math.cos(0.05), math.sin(0.05), 0.0, 0.0)  # 0.1 rad roll
    c.update_outer(_est(), Setpoint(ControlMode.ATTITUDE, quat_wxyz=tilted, thrust=0.5), 0.02)
    c.update_inner(_est(), V, 0.004)
    p1 = c.rates_target[0]
    store.set("MC_ROLL_P", 5.0)  # default 10
    c.update_inner(_est(), V, 0.004)
    assert c.rates_target[0] == pytest.approx(p1 / 2.0)  # gain halved, rate halved


def test_reset_clears_integrators() -> None:
    c = ControlCascade(control_store())
    sp = Setpoint(ControlMode.RATES, rates_body_rad_s=(1.0, 1.0, 1.0), thrust=0.5)
    c.update_outer(_est(), sp, 0.02)
    for _ in range(10):
        c.update_inner(_est(), V, 0.004)
    assert c.rate.integrals != (0.0, 0.0, 0.0)
    c.reset()
    assert c.rate.integrals == (0.0, 0.0, 0.0)


def test_failed_motor_gets_zero_duty() -> None:
    c = ControlCascade(control_store())
    c.failed_motor_mask = 0b000100  # rotor 3
    c.update_outer(_est(), Setpoint(ControlMode.POSITION, (0.0, 0.0, -10.0)), 0.02)
    d = c.update_inner(_est(), V, 0.004)
    assert d[2] == 0.0 and min(d[i] for i in (0, 1, 3, 4, 5)) >= 0.0
