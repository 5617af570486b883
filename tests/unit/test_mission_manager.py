"""The mission manager on its own: upload checks against the zones, reroute, fence changes.

Zones as in the default scenario: the 'hospital helipad' circle of r = 60 m at (north -250,
east 250) is the map's no-fly zone; fences are uploaded as fence-protocol items. Parameters
are the registry's defaults (PLN_MARGIN_M 5, PLN_EPH_K 2, PLN_REROUTE 0, GF limits off).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2
from shapely.geometry import LineString, Point

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.commander_events import SEV_INFO, SEV_WARNING, StatusText
from autopilot.msg.mission_item import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation import planner
from autopilot.navigation.fence_check import check_mission
from autopilot.navigation.mission_manager import (
    ClearMission,
    FlyMission,
    MissionManager,
    MissionOutput,
    Rerouter,
    ZonesChanged,
)
from autopilot.navigation.planner import DETOUR_ACCEPT_M, mission_path_ne
from autopilot.navigation.zones import Zone, circle_zone, fence_items_from_zones
from autopilot.params.registry import default_store

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)
HELIPAD = circle_zone("hospital helipad", (-250.0, 250.0), 60.0, False, "scenario")
WAYPOINT, TAKEOFF = 16, 22


def item(seq: int, n: float, e: float, z: float = 30.0, cmd: int = WAYPOINT) -> MissionItem:
    lat, lon, _ = ORIGIN.to_geodetic(n, e, 0.0)
    return MissionItem(seq, 6, cmd, 0, 1, 0.0, 0.0, 0.0, math.nan, round(lat * 1e7),
                       round(lon * 1e7), z)  # fmt: skip


def mission(*points_ne: tuple[float, float]) -> tuple[MissionItem, ...]:
    takeoff = MissionItem(0, 6, TAKEOFF, 0, 1, 0.0, 0.0, 0.0, math.nan, 0, 0, 30.0)
    return (takeoff, *(item(i + 1, n, e) for i, (n, e) in enumerate(points_ne)))


CLEAR = mission((50.0, 0.0))
CROSSING = mission((-100.0, 100.0), (-400.0, 400.0))  # item 1 -> 2 through the helipad


def manager(
    reroute: bool = False, zones: tuple[Zone, ...] = (HELIPAD,), planner_fn: Rerouter | None = None
) -> MissionManager:
    p = default_store()
    p.set("PLN_REROUTE", 1 if reroute else 0)
    m = MissionManager(ORIGIN, p, zones, reroute=planner_fn)
    m.observe((0.0, 0.0, 0.0), 0.0)
    return m


def upload(
    m: MissionManager, items: tuple[MissionItem, ...]
) -> tuple[int, str, list[MissionOutput]]:
    """As the link does: the final check, and only an accepted plan is stored."""
    res, text = m.validate_plan(MISSION_TYPE_MISSION, items)
    return res, text, m.on_stored(MISSION_TYPE_MISSION, items) if res == 0 else []


def clearance_m(items: tuple[MissionItem, ...], center: tuple[float, float]) -> float:
    return LineString(mission_path_ne(items, ORIGIN)).distance(Point(center))


def test_a_refused_upload_keeps_the_old_mission() -> None:
    m = manager()
    res, _, out = upload(m, CLEAR)
    assert res == 0 and out == [FlyMission(CLEAR, CLEAR)]
    res, text, out = upload(m, CROSSING)
    assert res == mavlink2.MAV_MISSION_DENIED and out == []
    assert text == "Mission item 2: leg from item 1 crosses no-fly zone 'hospital helipad'"
    assert m.uploaded is CLEAR


def test_with_rerouting_the_upload_is_flown_around_the_zone_and_planned_once() -> None:
    calls = []
    real = planner.reroute_mission

    def counted(*a: object, **kw: object) -> tuple[MissionItem, ...]:
        calls.append(1)
        return real(*a, **kw)  # type: ignore[arg-type]

    m = manager(reroute=True, planner_fn=counted)  # injected: compiled calls are not patchable
    res, text, out = upload(m, CROSSING)
    assert (res, text) == (0, "")
    fly, note = out
    assert isinstance(fly, FlyMission) and fly.rerouted and fly.uploaded is CROSSING
    assert not fly.keep_progress
    added = len(fly.items) - len(CROSSING)
    assert added > 0
    assert note == StatusText(SEV_INFO, f"Mission: {added} detour waypoints around no-fly zones")
    assert calls == [1]  # the final check's answer served the store
    assert check_mission(fly.items, (HELIPAD,), ORIGIN, (0.0, 0.0), m.params).accepted
    # margin PLN_MARGIN_M 5 + acceptance 1 m, less the 16-gon's chord sag (< 0.5 %)
    assert clearance_m(fly.items, (-250.0, 250.0)) > 60.0 + 5.0
    assert m.uploaded is CROSSING


def test_a_worse_eph_widens_the_detour() -> None:
    # margin = PLN_MARGIN_M + PLN_EPH_K x eph = 5 + 2 x 10 = 25 m (+ 1 m acceptance)
    m = manager(reroute=True)
    m.observe((0.0, 0.0, 0.0), 10.0)
    _, _, (fly, _) = upload(m, CROSSING)
    assert clearance_m(fly.items, (-250.0, 250.0)) > 60.0 + 25.0
    m.observe((0.0, 0.0, 0.0), math.nan)  # no fix yet: counts as eph 0
    _, _, (near, _) = upload(m, CROSSING)
    d = clearance_m(near.items, (-250.0, 250.0))
    assert 60.0 + 5.0 < d < 60.0 + 5.0 + DETOUR_ACCEPT_M + 1.0


def test_without_rerouting_a_detour_is_never_planned() -> None:
    m = manager(reroute=False)
    res, text, _ = upload(m, CROSSING)
    assert res == mavlink2.MAV_MISSION_DENIED and "hospital helipad" in text


def fence(center: tuple[float, float], radius_m: float) -> tuple[MissionItem, ...]:
    return fence_items_from_zones([circle_zone("f", center, radius_m, False, "fence")], ORIGIN)


def test_a_fence_stored_in_flight_across_the_leg_reroutes_keeping_progress() -> None:
    m = manager(reroute=True, zones=())
    east = mission((0.0, 300.0))
    upload(m, east)
    out = m.on_stored(MISSION_TYPE_FENCE, fence((0.0, 180.0), 40.0))
    changed, fly, note = out
    assert isinstance(changed, ZonesChanged)
    assert [z.name for z in changed.zones] == ["fence item 0 (exclusion circle)"]
    assert m.zones == changed.zones
    assert isinstance(fly, FlyMission) and fly.rerouted and fly.keep_progress
    assert fly.uploaded is east and m.uploaded is east
    assert isinstance(note, StatusText) and note.severity == SEV_INFO
    assert clearance_m(fly.items, (0.0, 180.0)) > 40.0 + 5.0
    # the fence cleared again: the mission is flown straight, still keeping its progress
    changed, fly = m.on_cleared(MISSION_TYPE_FENCE)
    assert changed == ZonesChanged(()) and fly == FlyMission(east, east, True)


def test_a_fence_that_blocks_the_mission_without_rerouting_warns_and_keeps_it() -> None:
    m = manager(reroute=False, zones=(HELIPAD,))
    east = mission((0.0, 300.0))
    upload(m, east)
    changed, warn, fly = m.on_stored(MISSION_TYPE_FENCE, fence((0.0, 180.0), 40.0))
    assert [z.name for z in changed.zones] == [
        "hospital helipad",
        "fence item 0 (exclusion circle)",
    ]
    assert isinstance(warn, StatusText) and warn.severity == SEV_WARNING
    assert "fence item 0" in warn.text
    assert fly == FlyMission(east, east, True)


def test_a_fence_without_a_mission_only_changes_the_zones() -> None:
    m = manager(zones=(HELIPAD,))
    (changed,) = m.on_stored(MISSION_TYPE_FENCE, fence((0.0, 180.0), 40.0))
    assert len(changed.zones) == 2 and changed.zones[0] is HELIPAD


def test_clearing_the_mission() -> None:
    m = manager()
    upload(m, CLEAR)
    assert m.on_cleared(MISSION_TYPE_MISSION) == [ClearMission()]
    assert m.uploaded == ()
    assert m.on_cleared(2) == [] and m.on_stored(2, ()) == []  # rally points: not ours


def test_the_home_is_where_the_first_leg_starts() -> None:
    # one item at (-250, 450): from home (0, 0) the leg passes the helipad's centre at
    # |(-250)(250) - (450)(-250)| / hypot(250, 450) = 50000 / 514.8 = 97.1 m > 60 + 5: clear;
    # from a home at (-250, 150) it runs along north = -250 straight through the centre
    m = manager()
    one = mission((-250.0, 450.0))
    assert m.validate_plan(MISSION_TYPE_MISSION, one) == (0, "")
    m.observe((-250.0, 150.0, 0.0), 0.0)
    res, text = m.validate_plan(MISSION_TYPE_MISSION, one)
    assert res == mavlink2.MAV_MISSION_DENIED
    assert text == "Mission item 1: leg from home crosses no-fly zone 'hospital helipad'"
