"""The plant's contact with obstacles (sim/collision.py), step by step without the stack:
a wall stops the vehicle and strikes its rotors, a top is ground, far away nothing happens."""

from __future__ import annotations

from dataclasses import replace

import pytest

from autopilot.lib.obstacle_field import Obstacle
from sim.collision import STRUCK_ALL_MOTORS, ObstacleContact
from sim.plant import PlantState, initial_state, stepper
from sim.vehicle_params import DEFAULT_VEHICLE, GRAVITY_M_S2

DT_S = 0.004
BOX = Obstacle(
    "tower", "building", ((40.0, -15.0), (40.0, 15.0), (70.0, 15.0), (70.0, -15.0)), 40.0
)
# a triangle (not a box: the polygon test runs), 12 m of canopy
WOOD = Obstacle("wood", "canopy", ((-50.0, 50.0), (-50.0, 90.0), (-10.0, 70.0)), 12.0)


def flat(_n: float, _e: float) -> float:
    return 0.0


def flying(n: float, e: float, up: float, vn: float = 0.0, ve: float = 0.0,
           vd: float = 0.0) -> PlantState:  # fmt: skip
    s = initial_state(DEFAULT_VEHICLE)
    return replace(s, pos_ned_m=(n, e, -up), vel_ned_m_s=(vn, ve, vd), on_ground=False)


def test_flying_into_a_wall_stops_there_strikes_the_rotors_and_is_reported_once() -> None:
    c = ObstacleContact((BOX, WOOD), flat)
    prev = flying(39.99, 0.0, 20.0, vn=5.0)
    into = flying(40.01, 0.0, 20.0, vn=5.0)
    out = c.update(prev, into, 1_000_000, DT_S)
    assert out.pos_ned_m == (39.99, 0.0, -20.0)  # back outside the wall, height kept
    assert out.vel_ned_m_s == (0.0, 0.0, 0.0)
    # the accelerometer reads the stop: -5 m/s over one step along body x (level, yaw 0)
    assert out.accel_body_m_s2[0] == pytest.approx(into.accel_body_m_s2[0] - 5.0 / DT_S)
    (hit,) = c.take()
    assert (hit.obstacle, hit.kind, hit.contact) == ("tower", "building", "side")
    assert hit.struck_motor_mask == STRUCK_ALL_MOTORS
    assert hit.speed_m_s == pytest.approx(5.0)
    # pushed against the same wall again at once: the same contact, not a new report
    c.update(out, into, 1_004_000, DT_S)
    assert c.take() == []


def test_the_canopy_polygon_is_solid_inside_and_not_in_its_bounding_box_corner() -> None:
    c = ObstacleContact((BOX, WOOD), flat)
    corner = flying(-45.0, 88.0, 5.0, ve=1.0)  # inside the bounding box, outside the triangle
    assert c.update(flying(-45.0, 87.9, 5.0), corner, 0, DT_S) is corner
    assert c.take() == []
    inside = flying(-30.0, 70.0, 5.0)
    c.update(flying(-30.0, 45.0, 5.0), inside, 0, DT_S)
    assert [h.obstacle for h in c.take()] == ["wood"]


def test_a_top_is_the_ground_for_the_next_step_and_a_landing_on_it_is_reported() -> None:
    c = ObstacleContact((BOX,), flat)
    above = flying(55.0, 0.0, 40.5, vd=1.0)
    assert c.update(above, above, 0, DT_S) is above
    assert c.ground_d_m == -40.0
    step = stepper(DEFAULT_VEHICLE)
    s = above
    for k in range(400):  # no thrust: it drops onto the roof and rests there
        prev = s
        s = step(s, (0.0,) * 6, DT_S, (0.0, 0.0, 0.0), 0, c.ground_d_m)
        s = c.update(prev, s, k * 4000, DT_S)
    assert s.on_ground and s.pos_ned_m[2] == -40.0
    (hit,) = c.take()
    assert (hit.obstacle, hit.contact, hit.struck_motor_mask) == ("tower", "top", 0)


def test_a_touchdown_on_the_field_shows_the_stop_in_the_accelerometer() -> None:
    c = ObstacleContact((), flat)
    prev = flying(0.0, 0.0, 0.01, vd=3.0)
    landed = replace(initial_state(DEFAULT_VEHICLE), pos_ned_m=(0.0, 0.0, 0.0))
    out = c.update(prev, landed, 0, DT_S)
    # body z is down when level: -g at rest, plus the upward stop of 3 m/s in one step
    assert out.accel_body_m_s2[2] == pytest.approx(-GRAVITY_M_S2 - 3.0 / DT_S)
    assert c.take() == []  # the field is no obstacle


def test_far_from_every_obstacle_or_above_them_the_state_is_untouched() -> None:
    c = ObstacleContact((BOX, WOOD), flat)
    for s in (flying(300.0, 300.0, 5.0, vn=5.0), flying(55.0, 0.0, 45.0, vn=5.0)):
        assert c.update(s, s, 0, DT_S) is s
        assert c.ground_d_m == 0.0
    assert c.take() == []
