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
    # NAV_TAKEOFF (accepted in the air in Hold): p5/6 lat/lon, p7 altitude AMSL (one below
    # home is raised to MIS_TAKEOFF_ALT, as PX4: test below)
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


# ---- accepted edge cases: NaN = keep, boundary values (commander on the kinematic double) ----

try:
    from tests.unit.test_commander_sim import Sim, command
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import Sim, command  # type: ignore[no-redef]

ACCEPTED = 0


def _holding(alt_m: float = HOVER_M) -> Sim:
    """The commander holding ``alt_m`` over home on the kinematic double."""
    sim = Sim()
    sim.params.set("MIS_TAKEOFF_ALT", alt_m)
    assert sim.do(command(ARM, 1)) == ACCEPTED
    assert sim.do(command(TAKEOFF)) == ACCEPTED
    sim.run(60, until=lambda s: s.cmdr.mode is FlightMode.LOITER)
    sim.run(2)
    return sim


def _target(sim: Sim) -> tuple[float, float, float]:
    return sim.cmdr.tasks.goto_targets[-1]


def test_nan_position_and_altitude_keep_the_current_ones() -> None:
    sim = _holding()
    here = sim.est.pos_ned_m
    assert sim.do(command(REPOSITION, -1, 1, 0, NAN, NAN, NAN, NAN)) == ACCEPTED
    assert _target(sim) == pytest.approx(here, abs=1e-9)
    # COMMAND_INT: INT32_MAX x/y keep the position, z alone moves (relative frame: 15 m up)
    req = command(REPOSITION, -1, 1, 0, NAN, 2147483647, 2147483647, 15.0, is_int=True, frame=6)
    assert sim.do(req) == ACCEPTED
    n, e, d = _target(sim)
    assert (n, e) == pytest.approx(here[:2], abs=1e-9) and d == pytest.approx(-15.0, abs=1e-9)
    assert math.isnan(sim.cmdr.tasks.goto_speed_m_s)  # p1 = -1: the default speed


def test_boundary_coordinates_are_accepted() -> None:
    sim = _holding()
    o = sim.origin
    for lat, lon in ((90.0, 180.0), (-90.0, -180.0)):
        assert sim.do(command(REPOSITION, -1, 1, 0, NAN, lat, lon, UP_AMSL)) == ACCEPTED
        assert _target(sim)[:2] == pytest.approx(o.to_ned(lat, lon, o.alt_m)[:2])
    req = command(REPOSITION, -1, 1, 0, NAN, 900_000_000, -1_800_000_000, UP_AMSL,
                  is_int=True, frame=5)  # fmt: skip
    assert sim.do(req) == ACCEPTED
    assert _target(sim)[:2] == pytest.approx(o.to_ned(90.0, -180.0, o.alt_m)[:2])


def test_each_global_frame_reads_its_altitude_and_the_ground_itself_is_accepted() -> None:
    sim = _holding()
    o = sim.origin
    sim.cmdr.commands.ground_height_m = lambda n_m, e_m: 30.0 if n_m > 50.0 else 0.0
    lat, lon, _ = o.to_geodetic(100.0, 0.0, 0.0)  # over a 30 m ridge
    x, y = lat * 1e7, lon * 1e7
    cases = [  # frame, z, expected NED down
        (0, o.alt_m + 40.0, -40.0), (5, o.alt_m + 30.0, -30.0),  # AMSL; on the ridge's top
        (3, 45.0, -45.0), (6, 35.0, -35.0),  # above home (home is at the origin)
        (10, 5.0, -35.0), (11, 0.0, -30.0),  # above the ground under the target
    ]  # fmt: skip
    for frame, z, down in cases:
        req = command(REPOSITION, -1, 1, 0, NAN, x, y, z, is_int=True, frame=frame)
        assert sim.do(req) == ACCEPTED, (frame, sim.texts[-1:])
        assert _target(sim) == pytest.approx((100.0, 0.0, down), abs=0.01)
    # 20 m above home is 10 m into the ridge
    req = command(REPOSITION, -1, 1, 0, NAN, x, y, 20.0, is_int=True, frame=6)
    assert sim.do(req) == MAV_RESULT_DENIED
    assert sim.texts[-1] == "Reposition denied: altitude 10.0 m below ground"
    assert _target(sim) == pytest.approx((100.0, 0.0, -30.0), abs=0.01)  # the last accepted


def test_orbit_radius_boundaries_and_speed_cap() -> None:
    sim = _holding()
    lat, lon, alt = sim.origin.to_geodetic(20.0, 0.0, -HOVER_M)
    v_max = sim.params.get("MPC_XY_VEL_MAX")
    assert sim.do(command(ORBIT, 1.0, 1.0, 0, NAN, lat, lon, alt)) == ACCEPTED
    assert sim.cmdr.tasks.orbit is not None and sim.cmdr.tasks.orbit.radius_m == 1.0
    r_max = sim.params.get("MC_ORBIT_RAD_MAX")
    assert sim.do(command(ORBIT, -r_max, 1e30, 0, NAN, lat, lon, alt)) == ACCEPTED
    orbit = sim.cmdr.tasks.orbit
    assert orbit is not None and orbit.radius_m == r_max
    assert orbit.speed_m_s == pytest.approx(v_max)  # 1e30 m/s capped at MPC_XY_VEL_MAX
    assert sim.do(command(ORBIT, NAN, NAN, 0, NAN, NAN, NAN, NAN)) == ACCEPTED  # all kept
    kept = sim.cmdr.tasks.orbit
    assert kept is orbit and kept.radius_m == r_max  # a resend: the same orbit flies on
    sim.params.set("MC_ORBIT_RAD_MAX", 50.0)
    assert sim.do(command(ORBIT, 60.0, 2.0, 0, NAN, lat, lon, alt)) == MAV_RESULT_DENIED
    assert sim.texts[-1] == "Orbit denied: radius 60 m not in 1..50 m"
    assert sim.cmdr.tasks.orbit is kept


def test_speeds_above_the_maximum_are_capped_and_nan_changes_nothing() -> None:
    sim = _holding()
    v_max = sim.params.get("MPC_XY_VEL_MAX")
    lat, lon, alt = sim.origin.to_geodetic(30.0, 0.0, -HOVER_M)
    assert sim.do(command(REPOSITION, 1e30, 1, 0, NAN, lat, lon, alt)) == ACCEPTED
    assert sim.cmdr.tasks.goto_speed_m_s == v_max
    assert sim.do(command(CHANGE_SPEED, 1, 4.0, -1)) == ACCEPTED
    assert sim.cmdr.mission.speed_m_s == 4.0
    assert sim.do(command(CHANGE_SPEED, NAN, NAN, NAN)) == ACCEPTED  # no change
    assert sim.cmdr.mission.speed_m_s == 4.0
    out = sim.cmdr.handle_command(command(CHANGE_SPEED, 0, 1e30, -1), sim.est, sim.now_us)
    assert out.result == ACCEPTED
    assert out.text == f"Speed limited to {v_max:g} m/s (MPC_XY_VEL_MAX)"
    assert sim.cmdr.mission.speed_m_s == v_max


def test_home_on_the_ground_is_accepted_and_a_relative_zero_keeps_its_altitude() -> None:
    sim = _holding()
    o = sim.origin
    lat, lon, _ = o.to_geodetic(-30.0, 40.0, 0.0)
    assert sim.do(command(SET_HOME, 0, 0, 0, NAN, lat, lon, o.alt_m)) == ACCEPTED
    assert sim.cmdr.home_ned_m == pytest.approx((-30.0, 40.0, 0.0), abs=0.01)
    req = command(SET_HOME, 0, 0, 0, NAN, lat * 1e7, lon * 1e7, 0.0, is_int=True, frame=6)
    assert sim.do(req) == ACCEPTED
    assert sim.cmdr.home_alt_m == pytest.approx(o.alt_m, abs=1e-6)


def test_a_takeoff_below_the_minimum_is_raised_to_it_as_px4() -> None:
    # DroneKit's simple_takeoff(10) sends p7 = 10, which PX4 reads as 10 m AMSL
    sim = Sim()
    sim.params.set("MIS_TAKEOFF_ALT", 4.0)
    assert sim.do(command(ARM, 1)) == ACCEPTED
    assert sim.do(command(TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 10.0)) == ACCEPTED
    assert sim.texts[-1] == "Using minimum takeoff altitude: 4.00 m"
    assert sim.cmdr.tasks.takeoff_z == pytest.approx(-4.0)
    sim.run(30, until=lambda s: s.cmdr.mode is FlightMode.LOITER)
    assert sim.alt_m == pytest.approx(4.0, abs=0.2)
    # at the minimum exactly: no complaint; above it: flown as given
    said = len(sim.texts)
    assert sim.do(command(TAKEOFF, 0, 0, 0, NAN, NAN, NAN, sim.origin.alt_m + 4.0)) == ACCEPTED
    assert sim.texts[said:] == []
    assert sim.do(command(TAKEOFF, 0, 0, 0, NAN, NAN, NAN, sim.origin.alt_m + 7.0)) == ACCEPTED
    assert sim.cmdr.tasks.takeoff_z == pytest.approx(-7.0)
