"""The cascade flying the real plant: plant and inner loops at 250 Hz, outer loop at 50 Hz,
estimate = truth. Default parameters, default vehicle, calm air."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import pytest

from autopilot.control.cascade import ControlCascade
from autopilot.control.gains import control_store
from autopilot.lib.rotation import euler_from_quat
from autopilot.msg.estimate import Estimate
from autopilot.msg.setpoint import IDLE, ControlMode, Setpoint
from autopilot.params.registry import ParamStore
from autopilot.sitl.airframe import configure_airframe
from sim.plant import PlantState, initial_state, step
from sim.vehicle_params import DEFAULT_VEHICLE as P
from sim.vehicle_params import hover_rotor_speed_rad_s

DT_S = 0.004  # 250 Hz
OUTER_EVERY = 5  # 50 Hz


@dataclass(frozen=True)
class Sample:
    t_s: float
    state: PlantState
    target_tilt_deg: float


def _estimate(s: PlantState, t_s: float) -> Estimate:
    r, p, y = euler_from_quat(s.quat_wxyz)
    return Estimate(
        round(t_s * 1e6),
        s.pos_ned_m,
        s.vel_ned_m_s,
        s.quat_wxyz,
        r,
        p,
        y,
        s.rates_body_rad_s,
        s.accel_body_m_s2,
    )


def _tilt_deg(q: tuple[float, float, float, float]) -> float:
    x, y = q[1], q[2]
    return math.degrees(math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y)))))


def _hovering_at(d_m: float) -> PlantState:
    w = hover_rotor_speed_rad_s(P)
    return replace(
        initial_state(P), pos_ned_m=(0.0, 0.0, d_m), on_ground=False, rotor_rad_s=(w,) * 6
    )


def fly(
    setpoint: Callable[[float], Setpoint],
    duration_s: float,
    state: PlantState | None = None,
    params: ParamStore | None = None,
    failed_motor_mask: int = 0,
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> list[Sample]:
    s = state if state is not None else _hovering_at(-10.0)
    c = ControlCascade(params or configure_airframe(control_store(), P))
    c.armed = True
    c.failed_motor_mask = failed_motor_mask
    out: list[Sample] = []
    for k in range(round(duration_s / DT_S)):
        t = k * DT_S
        est = _estimate(s, t)
        if k % OUTER_EVERY == 0:
            c.update_outer(est, setpoint(t), DT_S * OUTER_EVERY)
        duties = c.update_inner(est, s.battery_voltage_v, DT_S)
        s = step(s, duties, P, DT_S, wind_ned_m_s, failed_motor_mask)
        out.append(Sample(t + DT_S, s, _tilt_deg(c.attitude_target_quat)))
    return out


def _hold(x: float = 0.0, y: float = 0.0, d: float = -10.0, yaw: float = 0.0) -> Setpoint:
    return Setpoint(ControlMode.POSITION, (x, y, d), yaw_rad=yaw)


def test_hover_holds_altitude_within_10_cm() -> None:
    out = fly(lambda t: _hold(), 10.0)
    assert max(abs(o.state.pos_ned_m[2] + 10.0) for o in out) < 0.1
    assert max(math.hypot(*o.state.pos_ned_m[:2]) for o in out) < 0.05


def test_takeoff_from_the_ground_climbs_within_limits_and_holds() -> None:
    out = fly(lambda t: IDLE if t < 1.0 else _hold(), 14.0, state=initial_state(P))
    assert out[200].state.on_ground  # armed idle (MOT_SPIN_ARM) does not lift off
    assert min(o.state.vel_ned_m_s[2] for o in out) > -3.0 - 0.2  # MPC_Z_VEL_MAX_UP
    assert min(o.state.pos_ned_m[2] for o in out) > -10.0 - 0.3  # little overshoot
    assert abs(out[-1].state.pos_ned_m[2] + 10.0) < 0.05


def test_ten_metre_north_step_overshoot_below_15_percent() -> None:
    out = fly(lambda t: _hold(x=10.0), 12.0)
    xs = [o.state.pos_ned_m[0] for o in out]
    assert (max(xs) - 10.0) / 10.0 < 0.15
    settled = [o for o in out if o.t_s >= 6.0]
    assert all(abs(o.state.pos_ned_m[0] - 10.0) < 0.2 for o in settled)
    assert max(abs(o.state.pos_ned_m[2] + 10.0) for o in out) < 0.3
    assert max(_tilt_deg(o.state.quat_wxyz) for o in out) <= 45.0


@pytest.mark.parametrize("crosswind_m_s", [0.0, 5.0])
def test_straight_leg_at_5_m_s_cross_track_below_1_m(crosswind_m_s: float) -> None:
    speed = 5.0
    heading = 0.6  # rad east of north, so both horizontal axes work
    ux, uy = math.cos(heading), math.sin(heading)
    wind = (-uy * crosswind_m_s, ux * crosswind_m_s, 0.0)  # from the left of the track
    t0 = 5.0  # hover at the start point first (trimmed against the wind), then fly

    def leg(t: float) -> Setpoint:
        if t < t0:
            return _hold(yaw=heading)
        s = speed * (t - t0)
        return Setpoint(
            ControlMode.POSITION,
            (s * ux, s * uy, -10.0),
            vel_ned_m_s=(speed * ux, speed * uy, 0.0),
            yaw_rad=heading,
        )

    out = [o for o in fly(leg, 25.0, wind_ned_m_s=wind) if o.t_s >= t0]
    cross = [abs(-o.state.pos_ned_m[0] * uy + o.state.pos_ned_m[1] * ux) for o in out]
    assert max(cross) < 1.0
    # once up to speed the vehicle flies with the moving setpoint, not behind it
    along_lag = [
        speed * (o.t_s - t0) - (o.state.pos_ned_m[0] * ux + o.state.pos_ned_m[1] * uy)
        for o in out
        if o.t_s > t0 + 10.0
    ]
    assert max(abs(a) for a in along_lag) < 0.5
    assert math.hypot(*out[-1].state.vel_ned_m_s[:2]) == pytest.approx(speed, abs=0.1)


def test_sudden_crosswind_gust_at_hover_is_rejected() -> None:
    # 3 m/s wind switched on at t = 0: drag 1 N s/m * 3 m/s / 2.02 kg = 1.5 m/s^2 of push
    out = fly(lambda t: _hold(), 10.0, wind_ned_m_s=(0.0, 3.0, 0.0))
    assert max(math.hypot(*o.state.pos_ned_m[:2]) for o in out) < 0.5
    assert math.hypot(*out[-1].state.pos_ned_m[:2]) < 0.05


def test_yaw_step_of_90_deg_settles() -> None:
    out = fly(lambda t: _hold(yaw=math.pi / 2), 8.0)
    yaws = [math.degrees(euler_from_quat(o.state.quat_wxyz)[2]) for o in out]
    assert max(yaws) < 90.0 + 10.0
    # slews at MPC_YAWRAUTO_MAX 45 deg/s: 2 s, then settles within 2 deg by 4 s
    assert all(abs(y - 90.0) < 2.0 for o, y in zip(out, yaws, strict=True) if o.t_s >= 4.0)
    assert max(math.hypot(*o.state.pos_ned_m[:2]) for o in out) < 0.1


def test_tilt_target_never_exceeds_45_deg_when_the_limit_binds() -> None:
    params = control_store()
    params.set("MPC_ACC_HOR_MAX", 15.0)  # let the controller ask for more than 45° of tilt
    out = fly(lambda t: _hold(x=40.0), 10.0, params=params)
    assert max(o.target_tilt_deg for o in out) == pytest.approx(45.0, abs=1e-6)
    # the vehicle follows the clipped target to within a degree, holding altitude
    assert max(_tilt_deg(o.state.quat_wxyz) for o in out) < 46.0
    assert max(abs(o.state.pos_ned_m[2] + 10.0) for o in out) < 0.3


def test_five_rotor_hover_keeps_position_and_attitude() -> None:
    out = fly(lambda t: _hold(), 8.0, failed_motor_mask=0b000001)
    assert max(math.dist(o.state.pos_ned_m, (0.0, 0.0, -10.0)) for o in out) < 0.1
    assert max(_tilt_deg(o.state.quat_wxyz) for o in out) < 2.0
