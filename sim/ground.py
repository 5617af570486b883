"""Flat-ground contact: the vehicle rests at NED d = ground_d, level, without sinking,
bouncing or sliding, and leaves the ground only when the thrust exceeds its weight.

Contact is a constraint, not a spring: a spring-damper stiff enough to stop a 2 kg vehicle
within millimetres would need time steps far below the plant's 4 ms. Touchdown (the body
reaching the ground plane) zeroes velocity and rates and levels the vehicle keeping its
heading (the landing gear's footprint is flat), so there is nothing to bounce.
"""

from __future__ import annotations

import math

from sim.rotation import Quat, yaw_from_quat
from sim.vehicle_params import GRAVITY_M_S2, VehicleParams


def resting_quat(q: Quat) -> Quat:
    """Level attitude with the heading of ``q`` (how the vehicle sits on its gear)."""
    half = 0.5 * yaw_from_quat(q)
    return math.cos(half), 0.0, 0.0, math.sin(half)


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
