"""Obstacles are solid, through the whole in-process vehicle: a flight into the urban
scenario's tower collides, falls, lands and disarms (the stack learns it only from its
sensors) with a STATUSTEXT and a log naming the building; a mission through it is refused
naming item and building, flown round it with PLN_REROUTE = 1; a reposition is refused.

The world is built in code with the urban scenario's tower alone (40 m, north 40..70, east
-70..-40), read from the shipped file so that the test follows it.
"""

from __future__ import annotations

import math
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
from shapely.geometry import Point, Polygon

from autopilot.lib.obstacle_field import Obstacle
from autopilot.sitl.flight_log import COLUMNS
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.world import Scenario, load_scenario
from tests.unit.inproc_gcs import Gcs

ARM, SET_MODE, TAKEOFF, REPOSITION = 400, 176, 22, 192
MAV_MISSION_DENIED, MAV_RESULT_DENIED = 14, 2
BEYOND = (110.0, -110.0)  # home -> here runs through the tower's middle


def urban_tower() -> Obstacle:
    """The tower of the shipped urban scenario (default.toml, or urban.toml once renamed)."""
    folder = resources.files("sim.scenarios")
    name = "urban.toml" if folder.joinpath("urban.toml").is_file() else "default.toml"
    sc = load_scenario(Path(str(folder.joinpath(name))))
    (tower,) = [o for o in sc.obstacles if o.name == "tower"]
    return tower


def one_tower_scenario() -> Scenario:
    sc = load_scenario(Path(str(resources.files("sim.scenarios").joinpath("open_field.toml"))))
    return replace(sc, name="one tower", obstacles=(urban_tower(),))


def vehicle() -> tuple[Vehicle, Gcs]:
    v = Vehicle(VehicleConfig(links=1, scenario=one_tower_scenario()))
    gcs = Gcs(v)
    assert gcs.fly(30.0, until=lambda: v.commander.arming_refusal(v.estimate, v.now_us) is None)
    return v, gcs


def full_text(gcs: Gcs) -> str:
    return "".join(s for _, _, s in gcs.texts)  # STATUSTEXT chunks of 50 characters


def start_mission(gcs: Gcs) -> None:
    assert gcs.command(ARM, 1.0) == 0
    assert gcs.command(SET_MODE, 1.0, 4.0, 4.0) == 0  # custom, AUTO, MISSION


def track(v: Vehicle) -> np.ndarray:
    a = v.log.as_array()
    return a[:, [COLUMNS.index(c) for c in ("n_m", "e_m", "d_m")]]


def test_the_urban_tower_is_the_one_this_test_flies_into() -> None:
    t = urban_tower()
    assert (t.kind, t.height_m) == ("building", 40.0)
    assert Polygon(t.polygon_ne_m).contains(Point(55.0, -55.0))


def test_flying_into_the_tower_collides_falls_lands_and_disarms(tmp_path: Path) -> None:
    v, gcs = vehicle()
    v.mission_manager.obstacles = ()  # an out-of-date map: the stack does not know the tower
    gcs.upload_mission([BEYOND], 20.0)
    start_mission(gcs)
    assert gcs.fly(120.0, until=lambda: v.landed_and_disarmed)
    (hit,) = v.log.collisions
    assert (hit.obstacle, hit.kind, hit.contact) == ("tower", "building", "side")
    assert 4.0 < hit.speed_m_s < 6.0  # cruising at MPC_XY_CRUISE 5 m/s
    said = gcs.said("Collision with building 'tower'")
    assert abs(said - hit.time_us / 1e6) < 0.1
    # it fell at the wall: it ends on the ground at the foot of the tower, outside it
    n, e, d = v.plant.pos_ned_m
    tower = Polygon(urban_tower().polygon_ne_m)
    assert d == 0.0 and 0.0 < tower.exterior.distance(Point(n, e)) < 1.0
    assert not tower.contains(Point(n, e))
    assert all(not tower.contains(Point(p[0], p[1])) for p in track(v))  # never inside
    # the stack reacted as to a crash, from its sensors: motors failed, landed, disarmed
    assert "Failsafe: motor failure, landing" in full_text(gcs)
    assert gcs.said("Disarmed") > said
    assert abs(v.estimate.pos_ned_m[2]) < 3.0  # the estimate came down with it
    v.log.save(tmp_path)
    rows = (tmp_path / "collisions.csv").read_text().splitlines()
    assert rows[0].startswith("time_s,obstacle,kind,contact")
    assert len(rows) == 2 and ",tower,building,side," in rows[1]


def test_a_mission_through_the_tower_is_refused_naming_item_and_building() -> None:
    v, gcs = vehicle()
    gcs.upload_mission([BEYOND], 20.0, expect=MAV_MISSION_DENIED)
    # item 0 is the take-off over home
    text = "Mission item 1: leg from item 0 passes through building 'tower' (top 40 m) at 20 m"
    assert text in full_text(gcs)
    assert v.commander.mission_total == 0
    gcs.upload_mission([BEYOND], 45.0)  # over the top with the clearance: accepted
    assert v.commander.mission_total == 2


def test_with_rerouting_the_mission_flies_round_the_tower() -> None:
    v, gcs = vehicle()
    gcs.param_set("PLN_REROUTE", 1)
    gcs.upload_mission([BEYOND], 20.0)
    gcs.said("Mission: ")  # "Mission: N detour waypoints around no-fly zones"
    start_mission(gcs)
    assert gcs.fly(150.0, until=lambda: v.commander.mission.state == 5)  # COMPLETE
    n, e, _ = v.plant.pos_ned_m
    assert math.hypot(n - BEYOND[0], e - BEYOND[1]) < 3.0  # it got to the waypoint
    tower = Polygon(urban_tower().polygon_ne_m)
    gap = min(tower.distance(Point(p[0], p[1])) for p in track(v))
    assert gap > v.params.get("PLN_MARGIN_M"), gap
    assert v.log.collisions == []


def test_a_reposition_through_the_tower_is_refused_and_the_vehicle_stays() -> None:
    v, gcs = vehicle()
    home = v.config.home
    assert gcs.command(ARM, 1.0) == 0
    assert gcs.command(TAKEOFF, *[math.nan] * 6, home.alt_m + 20.0) == 0
    assert gcs.fly(30.0, until=lambda: -v.plant.pos_ned_m[2] > 19.0)
    gcs.fly(3.0)
    mode, before = v.commander.mode, v.plant.pos_ned_m
    lat, lon, _ = home.to_geodetic(*BEYOND, 0.0)
    result = gcs.command(REPOSITION, -1.0, 1.0, 0.0, math.nan, lat, lon, home.alt_m + 20.0)
    assert result == MAV_RESULT_DENIED
    assert "Reposition denied: path passes through building 'tower' (top 40 m)" in full_text(gcs)
    gcs.fly(5.0)
    assert v.commander.mode is mode
    assert math.dist(before, v.plant.pos_ned_m) < 1.5  # it holds where it was
    # a climb to 45 m on the way is still below the top at the wall (straight in 3-D)
    result = gcs.command(REPOSITION, -1.0, 1.0, 0.0, math.nan, lat, lon, home.alt_m + 45.0)
    assert result == MAV_RESULT_DENIED
    lat, lon, _ = home.to_geodetic(0.0, 100.0, 0.0)
    result = gcs.command(REPOSITION, -1.0, 1.0, 0.0, math.nan, lat, lon, home.alt_m + 20.0)
    assert result == 0  # east, clear of the tower: accepted
