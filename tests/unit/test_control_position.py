"""Position/velocity loops: limits, NaN-axis modes, tilt limit with vertical priority, yaw."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.control.gains import Gains, control_store
from autopilot.control.position_control import (
    PositionController,
    attitude_lag_s,
    feedforward_lead_s,
    quat_from_body_z_yaw,
)
from autopilot.lib.rotation import euler_from_quat, rotate_body_to_earth
from autopilot.msg.setpoint import ControlMode, Setpoint

NAN = math.nan
HOLD_AT = (0.0, 0.0, -10.0)
STILL = (0.0, 0.0, 0.0)


def _gains(**overrides: float) -> Gains:
    store = control_store()
    for k, v in overrides.items():
        store.set(k, v)
    return Gains.from_store(store)


def _tilt_deg(q: tuple[float, float, float, float]) -> float:
    x, y = q[1], q[2]
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))))


def test_at_the_setpoint_thrust_is_hover_and_level() -> None:
    pc = PositionController(_gains())
    pc.update(HOLD_AT, STILL, 0.5, Setpoint(ControlMode.POSITION, HOLD_AT, yaw_rad=0.5), 0.02)
    assert pc.thrust == pytest.approx(0.4987)  # MPC_THR_HOVER (m g / Σ CT, airframe_params)
    assert pc.quat_sp == pytest.approx((math.cos(0.25), 0.0, 0.0, math.sin(0.25)))


def test_position_error_gives_p_velocity_plus_feedforward() -> None:
    pc = PositionController(_gains())
    sp = Setpoint(ControlMode.POSITION, (2.0, -1.0, -11.0), vel_ned_m_s=(5.0, 0.0, 0.0))
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    # x: 5 + MPC_XY_P 1.2 * 2 = 7.4; y: 1.2 * -1 = -1.2; z: MPC_Z_P 1.5 * -1 = -1.5
    assert pc.vel_sp == pytest.approx((7.4, -1.2, -1.5))


def test_horizontal_speed_limits() -> None:
    pc = PositionController(_gains())
    pc.update(HOLD_AT, STILL, 0.0, Setpoint(ControlMode.POSITION, (300.0, 400.0, -10.0)), 0.02)
    # direction (0.6, 0.8) at MPC_XY_VEL_MAX = 12 m/s
    assert pc.vel_sp[:2] == pytest.approx((7.2, 9.6))
    sp = Setpoint(ControlMode.POSITION, (300.0, 400.0, -10.0), max_speed_m_s=5.0)
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert pc.vel_sp[:2] == pytest.approx((3.0, 4.0))


def test_climb_and_descent_limits() -> None:
    pc = PositionController(_gains())
    pc.update(HOLD_AT, STILL, 0.0, Setpoint(ControlMode.POSITION, (0.0, 0.0, -100.0)), 0.02)
    assert pc.vel_sp[2] == pytest.approx(-3.0)  # MPC_Z_VEL_MAX_UP
    pc.update(HOLD_AT, STILL, 0.0, Setpoint(ControlMode.POSITION, (0.0, 0.0, 100.0)), 0.02)
    assert pc.vel_sp[2] == pytest.approx(1.5)  # MPC_Z_VEL_MAX_DN
    sp = Setpoint(ControlMode.POSITION, (0.0, 0.0, -100.0), max_climb_m_s=1.0)
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert pc.vel_sp[2] == pytest.approx(-1.0)


def test_velocity_mode_and_nan_position_axes() -> None:
    pc = PositionController(_gains())
    sp = Setpoint(ControlMode.VELOCITY, vel_ned_m_s=(1.0, 2.0, 0.5))
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert pc.vel_sp == pytest.approx((1.0, 2.0, 0.5))
    # hold x/y position, climb at 1 m/s (NaN z position with a given vz)
    sp = Setpoint(ControlMode.POSITION, (1.0, 0.0, NAN), vel_ned_m_s=(NAN, NAN, -1.0))
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert pc.vel_sp == pytest.approx((1.2, 0.0, -1.0))  # 1.2 * 1 m
    # nothing commanded on an axis: hold still on it
    pc.update(HOLD_AT, (1.0, 1.0, 1.0), 0.0, Setpoint(ControlMode.VELOCITY), 0.02)
    assert pc.vel_sp == (0.0, 0.0, 0.0)


def test_tilt_limited_to_45_deg_keeping_vertical_thrust() -> None:
    pc = PositionController(_gains(MPC_ACC_HOR_MAX=15.0))
    sp = Setpoint(ControlMode.POSITION, (1000.0, 0.0, -10.0))
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    # wanted 1.8 * 12 = 21.6 m/s^2 > g tan 45°: clipped at exactly 45°, vertical = hover
    assert _tilt_deg(pc.quat_sp) == pytest.approx(45.0)
    assert -pc.thrust_ned[2] == pytest.approx(0.4987)  # MPC_THR_HOVER
    assert pc.thrust == pytest.approx(0.4987 * math.sqrt(2.0))


@given(
    st.tuples(st.floats(-500, 500), st.floats(-500, 500), st.floats(-500, 500)),
    st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(-30, 30)),
    st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-50, 50)),
    st.floats(20.0, 60.0),
    st.floats(2.0, 15.0),
)
def test_tilt_and_thrust_always_within_limits(
    err: tuple[float, float, float],
    vel: tuple[float, float, float],
    acc_ff: tuple[float, float, float],
    tilt_max_deg: float,
    acc_max: float,
) -> None:
    g = _gains(MPC_TILTMAX_AIR=tilt_max_deg, MPC_ACC_HOR_MAX=acc_max)
    pc = PositionController(g)
    sp = Setpoint(ControlMode.POSITION, err, acc_ned_m_s2=acc_ff)
    for _ in range(3):
        pc.update(STILL, vel, 0.0, sp, 0.02)
        assert _tilt_deg(pc.quat_sp) <= tilt_max_deg + 1e-6
        assert pc.thrust <= g.thr_max + 1e-9
        assert -pc.thrust_ned[2] >= g.thr_min - 1e-9
        # the feedback (P, D) is limited; the integrators' trim and the feedforward
        # (scaled by 1 + MPC_XY_VEL_D_ACC = 1.2; no drag configured) come on top of it
        fb_x = pc.acc_sp[0] - pc._pid_x.integral - 1.2 * acc_ff[0]
        fb_y = pc.acc_sp[1] - pc._pid_y.integral - 1.2 * acc_ff[1]
        # (acc_sp is the acceleration asked for, before the tilt limit)
        assert math.hypot(fb_x, fb_y) <= acc_max + 1e-9


def test_yaw_setpoint_slews_at_yawrauto_max() -> None:
    pc = PositionController(_gains())
    sp = Setpoint(ControlMode.POSITION, HOLD_AT, yaw_rad=math.pi / 2)
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    # 45 deg/s * 0.02 s = 0.9 deg per outer step, with 45 deg/s feedforward
    assert math.degrees(pc.yaw_sp) == pytest.approx(0.9)
    assert math.degrees(pc.yaw_rate_ff) == pytest.approx(45.0)
    for _ in range(99):
        pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert math.degrees(pc.yaw_sp) == pytest.approx(90.0)  # 100 steps * 0.9 deg
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert pc.yaw_rate_ff == 0.0


def test_yaw_slews_the_short_way_across_pi() -> None:
    pc = PositionController(_gains())
    pc.reset(math.radians(170.0))
    pc.update(HOLD_AT, STILL, 0.0, Setpoint(ControlMode.POSITION, HOLD_AT, yaw_rad=-3.0), 0.02)
    assert math.degrees(pc.yaw_sp) == pytest.approx(170.9)


def test_nan_yaw_holds_the_heading_at_entry() -> None:
    pc = PositionController(_gains())
    pc.update(HOLD_AT, STILL, 1.2, Setpoint(ControlMode.POSITION, HOLD_AT), 0.02)
    pc.update(HOLD_AT, STILL, 0.3, Setpoint(ControlMode.POSITION, HOLD_AT), 0.02)
    assert pc.yaw_sp == pytest.approx(1.2)


def test_velocity_integrator_does_not_wind_up_under_tilt_limit() -> None:
    # zone wide open, so only the saturation logic can stop the integrator
    pc = PositionController(_gains(MPC_ACC_HOR_MAX=15.0, MPC_VEL_I_ZONE=20.0))
    far = Setpoint(ControlMode.VELOCITY, vel_ned_m_s=(12.0, 0.0, 0.0))
    for _ in range(500):  # 10 s demanding 12 m/s while the vehicle stays at rest
        pc.update(HOLD_AT, STILL, 0.0, far, 0.02)
    # frozen while saturated: only the first step integrated
    # (MPC_XY_VEL_I_ACC 2.0 * 12 m/s * 0.02 s = 0.48)
    assert pc._pid_x.integral == pytest.approx(0.48)


def test_velocity_integrators_learn_only_inside_the_zone() -> None:
    pc = PositionController(_gains(MPC_ACC_HOR_MAX=15.0))  # MPC_VEL_I_ZONE 1 m/s
    pc.update(
        HOLD_AT, STILL, 0.0, Setpoint(ControlMode.VELOCITY, vel_ned_m_s=(2.0, 0.0, 2.0)), 0.02
    )
    assert pc._pid_x.integral == 0.0  # 2 m/s error: a manoeuvre, not a trim
    assert pc._pid_z.integral == 0.0
    pc = PositionController(_gains())
    pc.update(
        HOLD_AT, STILL, 0.0, Setpoint(ControlMode.VELOCITY, vel_ned_m_s=(0.5, 0.0, 0.5)), 0.02
    )
    # 2.0 * 0.5 * 0.02 = 0.02 horizontally; MPC_Z_VEL_I_ACC 2.0 * 0.5 * 0.02 = 0.02 vertically
    assert pc._pid_x.integral == pytest.approx(0.02)
    assert pc._pid_z.integral == pytest.approx(0.02)


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi))
def test_quat_from_body_z_yaw_has_that_axis_and_heading(
    roll: float, pitch: float, yaw: float
) -> None:
    # a tilted unit axis with a positive down component
    zx = math.sin(pitch) * math.cos(roll)
    zy = -math.sin(roll)
    zz = math.cos(pitch) * math.cos(roll)
    q = quat_from_body_z_yaw(zx, zy, zz, yaw)
    assert sum(c * c for c in q) == pytest.approx(1.0)
    assert rotate_body_to_earth(q, (0.0, 0.0, 1.0)) == pytest.approx((zx, zy, zz), abs=1e-9)
    # body x points along the heading (x_B ⊥ y_C = (-sin ψ, cos ψ, 0)), so the ZYX yaw is ψ
    bx = rotate_body_to_earth(q, (1.0, 0.0, 0.0))
    assert -math.sin(yaw) * bx[0] + math.cos(yaw) * bx[1] == pytest.approx(0.0, abs=1e-9)
    assert math.cos(yaw) * bx[0] + math.sin(yaw) * bx[1] > 0.0
    assert math.remainder(euler_from_quat(q)[2] - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_acceleration_only_horizontally_flies_level_whatever_the_velocity_estimate() -> None:
    # no position, no horizontal velocity, zero horizontal acceleration (PX4's Descend):
    # a drifting dead-reckoned velocity (3 m/s north) must not tilt the vehicle to brake
    pc = PositionController(_gains())
    nan = math.nan
    sp = Setpoint(ControlMode.VELOCITY, vel_ned_m_s=(nan, nan, 0.7), acc_ned_m_s2=(0.0, 0.0, nan))
    for _ in range(100):  # 2 s at 50 Hz: integrators would have wound up by now
        pc.update((0.0, 0.0, -10.0), (3.0, -1.0, 0.7), 0.0, sp, 0.02)
    assert _tilt_deg(pc.quat_sp) < 1e-6
    assert pc.acc_sp[0] == 0.0 and pc.acc_sp[1] == 0.0


def test_acceleration_only_setpoint_is_flown_open_loop() -> None:
    # 1 m/s^2 north wanted: tilt = atan(a / g) = atan(1 / 9.80665) = 5.82 deg
    pc = PositionController(_gains())
    nan = math.nan
    sp = Setpoint(ControlMode.VELOCITY, vel_ned_m_s=(nan, nan, 0.0), acc_ned_m_s2=(1.0, 0.0, nan))
    pc.update((0.0, 0.0, -10.0), (2.0, 0.0, 0.0), 0.0, sp, 0.02)
    assert pc.acc_sp[0] == pytest.approx(1.0)
    assert _tilt_deg(pc.quat_sp) == pytest.approx(math.degrees(math.atan(1.0 / 9.80665)), abs=0.05)


def test_feedforward_passes_mpc_acc_hor_max_feedback_does_not() -> None:
    # on the setpoint: only the 8 m/s^2 feedforward, x (1 + D) = 1.2 x 8 = 9.6 > 5 m/s^2
    pc = PositionController(_gains())  # MPC_ACC_HOR_MAX 5
    sp = Setpoint(ControlMode.POSITION, HOLD_AT, vel_ned_m_s=STILL, acc_ned_m_s2=(8.0, 0.0, 0.0))
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert pc.acc_sp[0] == pytest.approx(9.6)
    # within 45 deg: atan(9.6 / 9.80665) = 44.4 deg
    assert _tilt_deg(pc.quat_sp) == pytest.approx(math.degrees(math.atan(9.6 / 9.80665)))
    # 100 m behind as well: the feedback (3.5 x 12 m/s = 42) is cut to 5, the feedforward
    # stays: 5 + 9.6 = 14.6 m/s^2 (80 deg of tilt allowed, so nothing cuts it)
    pc = PositionController(_gains(MPC_TILTMAX_AIR=80.0))
    sp = Setpoint(ControlMode.POSITION, (100.0, 0.0, -10.0), acc_ned_m_s2=(8.0, 0.0, 0.0))
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert pc.acc_sp[0] == pytest.approx(14.6)


def test_drag_compensation_of_the_reference_velocity_is_feedforward() -> None:
    # drag 0.5 /s; on the reference at 4 m/s north, turning east at 2 m/s^2
    pc = PositionController(_gains(), drag_per_mass_1_s=0.5)
    lead = pc.drag_lead_s
    assert lead == pytest.approx(0.11)  # 1 / MC_ROLL_P 10 + 0.02 / 2
    sp = Setpoint(
        ControlMode.POSITION, HOLD_AT, vel_ned_m_s=(4.0, 0.0, 0.0), acc_ned_m_s2=(0.0, 2.0, 0.0)
    )
    pc.update(HOLD_AT, (4.0, 0.0, 0.0), 0.0, sp, 0.02)
    # x: 0.5 x 4 = 2.0; y: 0.5 x (0 + 0.11 x 2) + 1.2 x 2 = 0.11 + 2.4 = 2.51
    assert pc.acc_sp[:2] == pytest.approx((2.0, 2.51))
    # 12 m/s of feedforward velocity at rest: P 3.5 x 12 = 42 cut to 5, drag 0.5 x 12 = 6 on
    # top (tilt 80 deg allowed): 11
    pc = PositionController(_gains(MPC_TILTMAX_AIR=80.0), drag_per_mass_1_s=0.5)
    sp = Setpoint(ControlMode.VELOCITY, vel_ned_m_s=(12.0, 0.0, 0.0))
    pc.update(HOLD_AT, STILL, 0.0, sp, 0.02)
    assert pc.acc_sp[0] == pytest.approx(11.0)


def test_drag_of_a_position_correction_counts_as_feedback() -> None:
    # 100 m north of a setpoint with no velocity: vel_sp 12 m/s from the position error;
    # P 3.5 x 12 + drag 0.5 x 12 = 48 m/s^2 of feedback, cut to MPC_ACC_HOR_MAX = 5
    pc = PositionController(_gains(MPC_TILTMAX_AIR=80.0), drag_per_mass_1_s=0.5)
    pc.update(HOLD_AT, STILL, 0.0, Setpoint(ControlMode.POSITION, (100.0, 0.0, -10.0)), 0.02)
    assert pc.acc_sp[0] == pytest.approx(5.0)


def test_lags_and_leads_from_the_gains() -> None:
    # 1 / 10 + 0.02 / 2 = 0.11 s; the mean of the roll and pitch gains: 1 / 8 + 0.01
    assert attitude_lag_s(10.0, 10.0) == pytest.approx(0.11)
    assert attitude_lag_s(6.0, 10.0) == pytest.approx(0.135)
    assert attitude_lag_s(0.0, 0.0, outer_dt_s=0.0) == 0.0
    # T_d = 0.01 + 1 / (2 pi 5) = 0.0418310; (0.11 - 0.2 x 0.0418310) / 1.2 = 0.0846948
    assert feedforward_lead_s(0.11, 0.2, 5.0) == pytest.approx(0.0846948, abs=1e-6)
    # no D term: the lead is the lag itself; a lag shorter than D T_d: no lead
    assert feedforward_lead_s(0.11, 0.0, 5.0) == pytest.approx(0.11)
    assert feedforward_lead_s(0.001, 1.0, 5.0) == 0.0
