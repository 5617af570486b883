"""Flat-ground contact: the vehicle rests at NED d = ground_d, level, without sinking,
bouncing or sliding, and leaves the ground only when the thrust exceeds its weight.

Contact is a constraint, not a spring: a spring-damper stiff enough to stop a 2 kg vehicle
within millimetres would need time steps far below the plant's 4 ms. Touchdown (the body
reaching the ground plane) zeroes velocity and rates and levels the vehicle keeping its
heading (the landing gear's footprint is flat), so there is nothing to bounce.
"""

from __future__ import annotations

import math

from autopilot.lib.rotation import Quat, yaw_from_quat
from sim.vehicle_params import GRAVITY_M_S2, VehicleParams


def resting_quat(q: Quat) -> Quat:
    """Level attitude with the heading of ``q`` (how the vehicle sits on its gear)."""
    half = 0.5 * yaw_from_quat(q)
    return math.cos(half), 0.0, 0.0, math.sin(half)


def touchdown_rates_rad_s(q_air: Quat, q_rest: Quat, dt_s: float) -> tuple[float, float, float]:
    """Body rates of the levelling at touchdown, spread over the step that makes it.

    The constraint sets the attitude level in one step; an IMU on a real vehicle feels that
    rotation as it happens. Reporting it as this step's body rates (rotation vector of
    conj(q_air) * q_rest over dt) lets the gyro see it, so an estimator that integrates the
    gyro stays consistent with the attitude (without it an estimate keeps the in-flight
    wind tilt after touchdown and its velocity runs away). sim/_fastplant.c mirrors this.
    """
    aw, ax, ay, az = q_air
    rw, rx, ry, rz = q_rest
    ew = aw * rw + ax * rx + ay * ry + az * rz
    ex = aw * rx - ax * rw - ay * rz + az * ry
    ey = aw * ry + ax * rz - ay * rw - az * rx
    ez = aw * rz - ax * ry + ay * rx - az * rw
    if ew < 0.0:
        ew, ex, ey, ez = -ew, -ex, -ey, -ez
    sn = math.sqrt(ex * ex + ey * ey + ez * ez)
    if sn < 1e-12:
        return (0.0, 0.0, 0.0)
    k = 2.0 * math.atan2(sn, ew) / (sn * dt_s)
    return (ex * k, ey * k, ez * k)


def weight_n(p: VehicleParams) -> float:
    """m g: the thrust a level vehicle on the ground must exceed to lift off."""
    return p.mass_kg * GRAVITY_M_S2


def thrust_lifts_off(weight_n: float, thrust_n: float) -> bool:
    """A level vehicle resting on the ground leaves it only when thrust > weight (the
    normal force cannot pull, and below the weight it cancels the thrust exactly)."""
    return thrust_n > weight_n


def touches_ground(d_m: float, ground_d_m: float) -> bool:
    """NED d grows downwards: d >= ground_d means touching (or penetrating) the ground."""
    return d_m >= ground_d_m
