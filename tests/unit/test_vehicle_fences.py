"""No-fly zones through the whole in-process vehicle: upload refusal naming the item and the
zone, rerouted flight clear of the zone over the whole track, and a fence uploaded in
flight across the current leg that the vehicle never enters.

The urban scenario's no-fly zone (the old default world's) is the hospital helipad, a
circle of 60 m radius at (-250, 250) m north/east of home. Figures measured with seed 0.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.sitl.flight_log import COLUMNS
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.world import load_scenario
from tests.unit.inproc_gcs import Gcs

ARM, SET_MODE = 400, 176
MAV_MISSION_DENIED = 14
URBAN = load_scenario("urban")
HELIPAD_NE_M, HELIPAD_R_M = (-250.0, 250.0), 60.0
# second leg (item 1 -> item 2) runs through the helipad's centre; flown at 30 m, above the
# 22 m lab and 24 m canyon blocks beside the route (their GNSS shadow trips the failsafe at 20 m)
CROSSING = [(-100.0, 100.0), (-400.0, 400.0)]


def distance_to(points_ne: np.ndarray, center: tuple[float, float]) -> np.ndarray:
    return np.hypot(points_ne[:, 0] - center[0], points_ne[:, 1] - center[1])


def track_ne(v: Vehicle) -> np.ndarray:
    a = v.log.as_array()
    return a[:, [COLUMNS.index("n_m"), COLUMNS.index("e_m")]]


def ready(v: Vehicle, gcs: Gcs) -> None:
    assert gcs.fly(30.0, until=lambda: v.commander.arming_refusal(v.estimate, v.now_us) is None)


def start_mission(gcs: Gcs) -> None:
    assert gcs.command(ARM, 1.0) == 0
    assert gcs.command(SET_MODE, 1.0, 4.0, 4.0) == 0  # custom, AUTO, MISSION


def test_a_mission_crossing_a_no_fly_zone_is_refused_and_the_old_one_kept() -> None:
    v = Vehicle(VehicleConfig(links=1, scenario=URBAN))
    gcs = Gcs(v)
    gcs.upload_mission([(50.0, 0.0)], 20.0)
    old = v.missions.get(0)
    gcs.upload_mission(CROSSING, 30.0, expect=MAV_MISSION_DENIED)
    text = "Mission item 2: leg from item 1 crosses no-fly zone 'hospital helipad'"
    assert any(s.startswith(text[:45]) for _, _, s in gcs.texts), gcs.texts
    full = "".join(s for _, _, s in gcs.texts)  # STATUSTEXT chunks of 50 characters
    assert text in full
    assert v.missions.get(0) == old and v.commander.mission_total == 2


def test_with_rerouting_the_mission_flies_around_the_zone_with_margin() -> None:
    v = Vehicle(VehicleConfig(links=1, scenario=URBAN))
    gcs = Gcs(v)
    gcs.param_set("PLN_REROUTE", 1)
    ready(v, gcs)
    gcs.upload_mission(CROSSING, 30.0)
    gcs.said("Mission: ")  # "Mission: N detour waypoints around no-fly zones"
    assert v.commander.mission_total == 3  # progress in the uploaded numbering
    start_mission(gcs)
    # 560 m at 5 m/s
    assert gcs.fly(240.0, until=lambda: v.commander.mission.state == 5)  # COMPLETE
    d = distance_to(track_ne(v), HELIPAD_NE_M)
    margin = v.params.get("PLN_MARGIN_M")
    # every logged (true) position stays outside the zone plus the planner's base margin
    assert d.min() > HELIPAD_R_M + margin, d.min()
    n, e, _ = v.plant.pos_ned_m
    assert math.hypot(n + 400.0, e - 400.0) < 3.0  # it got to the last waypoint
    assert not any(s.startswith("Geofence") for _, _, s in gcs.texts)


def test_a_fence_uploaded_in_flight_across_the_leg_is_never_entered() -> None:
    v = Vehicle(VehicleConfig(links=1, scenario=URBAN))
    gcs = Gcs(v)
    ready(v, gcs)
    gcs.upload_mission([(0.0, 300.0)], 30.0)  # one leg east, above the 24 m canyon blocks
    start_mission(gcs)
    assert gcs.fly(60.0, until=lambda: v.plant.pos_ned_m[1] > 40.0)
    gcs.upload_fence_circle((0.0, 180.0), 40.0)  # exclusion across the leg
    gcs.fly(60.0)
    d = distance_to(track_ne(v), (0.0, 180.0))
    assert d.min() > 40.0, d.min()
    t = gcs.said("Geofence: approaching 'fence item 0")
    assert t > 0.0
    # GF_ACTION 2 (hold): it holds short of the fence, outside it by the hold margin
    assert v.commander.mode.name == "LOITER"
    assert 40.0 < d[-1] < 40.0 + 30.0, d[-1]


def test_a_fence_uploaded_in_flight_with_rerouting_is_flown_around() -> None:
    v = Vehicle(VehicleConfig(links=1, scenario=URBAN))
    gcs = Gcs(v)
    gcs.param_set("PLN_REROUTE", 1)
    ready(v, gcs)
    gcs.upload_mission([(0.0, 300.0)], 30.0)
    start_mission(gcs)
    assert gcs.fly(60.0, until=lambda: v.plant.pos_ned_m[1] > 40.0)
    gcs.upload_fence_circle((0.0, 180.0), 40.0)
    assert gcs.fly(120.0, until=lambda: v.commander.mission.state == 5)
    d = distance_to(track_ne(v), (0.0, 180.0))
    assert d.min() > 40.0 + v.params.get("PLN_MARGIN_M"), d.min()
    n, e, _ = v.plant.pos_ned_m
    assert math.hypot(n, e - 300.0) < 3.0


def test_a_scenario_inclusion_fence_refuses_a_mission_leaving_it() -> None:
    from sim.world import ScenarioError, scenario_from_mapping

    base = {"name": "field", "home": {"lat_deg": 47.397742, "lon_deg": 8.545594, "alt_m": 488.0}}
    sc = scenario_from_mapping({**base, "geofences": [
        {"name": "airfield", "inclusion": True, "center_ne_m": [0.0, 0.0], "radius_m": 150.0},
    ]})  # fmt: skip
    (fence,) = sc.geofences
    assert fence.inclusion and fence.radius_m == 150.0
    try:
        scenario_from_mapping({**base, "geofences": [{"inclusion": "yes", "radius_m": 1.0}]})
    except ScenarioError as exc:
        assert "geofences[0].inclusion" in str(exc)
    else:
        raise AssertionError("a bad inclusion flag was accepted")
    v = Vehicle(VehicleConfig(links=1, scenario=sc))
    gcs = Gcs(v)
    assert [z.name for z in v.zones if z.inclusion] == ["airfield"]
    gcs.upload_mission([(100.0, 0.0)], 30.0)  # inside the 150 m circle: accepted
    gcs.upload_mission([(100.0, 0.0), (300.0, 0.0)], 30.0, expect=MAV_MISSION_DENIED)
    full = "".join(s for _, _, s in gcs.texts)
    assert "airfield" in full, full
