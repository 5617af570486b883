"""Refused command targets, table-driven, through the whole in-process vehicle over MAVLink.

Each row is a command with a field out of range (latitude, longitude, altitude, frame,
radius, speed), sent as COMMAND_LONG or COMMAND_INT to a vehicle hovering 10 m over home in
Hold. Each must be DENIED with a STATUSTEXT naming the field and change nothing: the mode,
the setpoint's target, home and the speeds are as before, and 3 s later the vehicle (its
true position) is still where it was. Before the checks, DO_REPOSITION to longitude 500
flew east, COMMAND_INT frame 99 read its altitude as sea level (the vehicle descended,
landed and disarmed) and DO_ORBIT radius 1e30 was accepted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from autopilot.commander.px4_modes import FlightMode
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from tests.unit.inproc_gcs import Gcs

ARM, TAKEOFF, ORBIT, SET_HOME, CHANGE_SPEED, REPOSITION = 400, 22, 34, 179, 178, 192
MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED = 0, 2
NAN, INF = math.nan, math.inf
HOVER_M = 10.0
NAN_AS_INT = 0x7FF80000  # a float NaN's bits in an int32 field
GROUND_AMSL_M = VehicleConfig().home.alt_m  # the default scenario is flat at home's ground


@dataclass(frozen=True)
class Row:
    """A refused command: COMMAND_INT when ``frame`` is not None (x/y as degE7 given)."""

    name: str
    command: int
    params: tuple[float, ...]
    field: str
    frame: int | None = None
    xyz: tuple[int, int, float] = (0, 0, NAN)


def _ll(n_m: float, e_m: float) -> tuple[float, float]:
    lat, lon, _ = VehicleConfig().home.to_geodetic(n_m, e_m, 0.0)
    return lat, lon


LAT, LON = _ll(20.0, 0.0)  # a valid point 20 m north of home
X, Y = round(LAT * 1e7), round(LON * 1e7)
UP_AMSL = GROUND_AMSL_M + HOVER_M

ROWS = [
    # DO_REPOSITION: p1 speed, p2 flags, p3, p4 yaw, p5 lat, p6 lon, p7 alt (AMSL)
    Row("repos-lon-500", REPOSITION, (-1, 1, 0, NAN, LAT, 500.0, UP_AMSL), "longitude"),
    Row("repos-lon-1e30", REPOSITION, (-1, 1, 0, NAN, LAT, 1e30, UP_AMSL), "longitude"),
    Row("repos-lon-inf", REPOSITION, (-1, 1, 0, NAN, LAT, -INF, UP_AMSL), "longitude"),
    Row("repos-lat-91", REPOSITION, (-1, 1, 0, NAN, 91.0, LON, UP_AMSL), "latitude"),
    Row("repos-lat-inf", REPOSITION, (-1, 1, 0, NAN, INF, LON, UP_AMSL), "latitude"),
    Row("repos-alt-inf", REPOSITION, (-1, 1, 0, NAN, LAT, LON, INF), "altitude"),
    Row("repos-alt-1e30", REPOSITION, (-1, 1, 0, NAN, LAT, LON, 1e30), "altitude"),
    Row("repos-alt-underground", REPOSITION, (-1, 1, 0, NAN, LAT, LON, GROUND_AMSL_M - 5.0),
        "altitude"),
    Row("repos-speed-inf", REPOSITION, (INF, 1, 0, NAN, LAT, LON, UP_AMSL), "speed"),
    Row("repos-int-frame-99", REPOSITION, (-1, 1, 0, NAN), "frame", 99, (X, Y, UP_AMSL)),
    Row("repos-int-frame-local", REPOSITION, (-1, 1, 0, NAN), "frame", 1, (X, Y, UP_AMSL)),
    Row("repos-int-lat-range", REPOSITION, (-1, 1, 0, NAN), "latitude", 5,
        (900_000_001, Y, UP_AMSL)),
    Row("repos-int-lon-range", REPOSITION, (-1, 1, 0, NAN), "longitude", 5,
        (X, -1_800_000_001, UP_AMSL)),
    Row("repos-int-nan-as-int", REPOSITION, (-1, 1, 0, NAN), "latitude", 5,
        (NAN_AS_INT, NAN_AS_INT, UP_AMSL)),
    Row("repos-int-rel-underground", REPOSITION, (-1, 1, 0, NAN), "altitude", 6, (X, Y, -5.0)),
    Row("repos-int-terrain-underground", REPOSITION, (-1, 1, 0, NAN), "altitude", 11,
        (X, Y, -1.0)),
    Row("repos-int-alt-inf", REPOSITION, (-1, 1, 0, NAN), "altitude", 6, (X, Y, INF)),
    # DO_ORBIT: p1 radius, p2 speed, p3 yaw behaviour, p5/6 centre, p7 altitude AMSL
    Row("orbit-radius-1e30", ORBIT, (1e30, 2.0, 0, NAN, LAT, LON, UP_AMSL), "radius"),
    Row("orbit-radius-inf", ORBIT, (-INF, 2.0, 0, NAN, LAT, LON, UP_AMSL), "radius"),
    Row("orbit-radius-above-max", ORBIT, (1000.5, 2.0, 0, NAN, LAT, LON, UP_AMSL), "radius"),
    Row("orbit-radius-below-min", ORBIT, (0.5, 2.0, 0, NAN, LAT, LON, UP_AMSL), "radius"),
    Row("orbit-speed-inf", ORBIT, (10.0, INF, 0, NAN, LAT, LON, UP_AMSL), "speed"),
    Row("orbit-lon-500", ORBIT, (10.0, 2.0, 0, NAN, LAT, 500.0, UP_AMSL), "longitude"),
    Row("orbit-alt-underground", ORBIT, (10.0, 2.0, 0, NAN, LAT, LON, GROUND_AMSL_M - 1.0),
        "altitude"),
    Row("orbit-int-frame-99", ORBIT, (10.0, 2.0, 0, NAN), "frame", 99, (X, Y, UP_AMSL)),
    # NAV_TAKEOFF (accepted in the air in Hold): p5/6 lat/lon, p7 altitude AMSL
    Row("takeoff-alt-underground", TAKEOFF, (0, 0, 0, NAN, NAN, NAN, GROUND_AMSL_M - 3.0),
        "altitude"),
    Row("takeoff-alt-1e30", TAKEOFF, (0, 0, 0, NAN, NAN, NAN, 1e30), "altitude"),
    Row("takeoff-lat-95", TAKEOFF, (0, 0, 0, NAN, 95.0, LON, UP_AMSL), "latitude"),
    Row("takeoff-int-frame-99", TAKEOFF, (0, 0, 0, NAN), "frame", 99, (X, Y, UP_AMSL)),
    # DO_SET_HOME with p1 = 0 (use the given point)
    Row("home-lat-91", SET_HOME, (0, 0, 0, NAN, 91.0, LON, GROUND_AMSL_M), "latitude"),
    Row("home-lon-1e30", SET_HOME, (0, 0, 0, NAN, LAT, 1e30, GROUND_AMSL_M), "longitude"),
    Row("home-alt-inf", SET_HOME, (0, 0, 0, NAN, LAT, LON, -INF), "altitude"),
    Row("home-alt-underground", SET_HOME, (0, 0, 0, NAN, LAT, LON, GROUND_AMSL_M - 60.0),
        "altitude"),
    Row("home-int-frame-99", SET_HOME, (0, 0, 0, NAN), "frame", 99, (X, Y, GROUND_AMSL_M)),
    Row("home-int-no-position", SET_HOME, (0, 0, 0, NAN), "position", 5,
        (0, 0, GROUND_AMSL_M)),
    # DO_CHANGE_SPEED: p1 speed type, p2 speed
    Row("speed-inf", CHANGE_SPEED, (1, INF, -1), "speed"),
    Row("speed-zero", CHANGE_SPEED, (1, 0.0, -1), "speed"),
    Row("speed-negative", CHANGE_SPEED, (1, -5.0, -1), "speed"),
    Row("speed-type-climb", CHANGE_SPEED, (2, 3.0, -1), "speed type"),
]  # fmt: skip


@pytest.fixture(scope="module")
def hovering() -> tuple[Vehicle, Gcs]:
    """One vehicle holding 10 m over home for the whole table (each row leaves it there)."""
    v = Vehicle(VehicleConfig(links=1))
    gcs = Gcs(v)
    assert gcs.fly(30.0, until=lambda: v.commander.arming_refusal(v.estimate, v.now_us) is None)
    assert gcs.command(ARM, 1.0) == MAV_RESULT_ACCEPTED
    assert gcs.command(TAKEOFF, 0, 0, 0, NAN, NAN, NAN, UP_AMSL) == MAV_RESULT_ACCEPTED
    assert gcs.fly(30.0, until=lambda: v.commander.mode is FlightMode.LOITER)
    gcs.fly(4.0)
    assert abs(-v.estimate.pos_ned_m[2] - HOVER_M) < 0.5
    return v, gcs


def _nan_none(values: tuple[float, ...]) -> tuple[float | None, ...]:
    return tuple(None if math.isnan(x) else x for x in values)


def _state(v: Vehicle) -> tuple[object, ...]:
    """Everything a refused command must leave alone (NaN compared as "unset")."""
    c = v.commander
    t = c.tasks
    speeds = (t.speed_override_m_s, t.goto_speed_m_s, c.mission.speed_m_s)
    return c.mode, c.armed, c.home_ned_m, _nan_none(speeds), _nan_none(t.hold_pos)


@pytest.mark.parametrize("row", ROWS, ids=[r.name for r in ROWS])
def test_a_refused_command_names_the_field_and_leaves_the_vehicle_where_it_was(
    hovering: tuple[Vehicle, Gcs], row: Row
) -> None:
    v, gcs = hovering
    before = _state(v)
    target = v.commander.setpoint.pos_ned_m
    pos = v.plant.pos_ned_m
    said = len(gcs.texts)
    if row.frame is None:
        result = gcs.command(row.command, *row.params)
    else:
        p = (*row.params, NAN, NAN, NAN, NAN)[:4]
        result = gcs.command_int(row.command, row.frame, p, *row.xyz)  # type: ignore[arg-type]
    assert result == MAV_RESULT_DENIED
    text = "".join(s for _, _, s in gcs.texts[said:])  # STATUSTEXT chunks of 50 characters
    assert f"denied: {row.field}" in text, text
    gcs.fly(3.0)
    assert _state(v) == before
    assert v.commander.setpoint.pos_ned_m == pytest.approx(target, abs=1e-6)
    # the estimate's wander moves the true position by ~0.2 m in 3 s; a flown target (a
    # reposition at 3 m/s^2, a descent at 1.5 m/s) by metres
    assert math.dist(v.plant.pos_ned_m, pos) < 1.0
