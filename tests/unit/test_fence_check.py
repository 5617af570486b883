"""Mission validation against fences: every leg as flown, with its acceptance and loiter radii.

Zones as in the default scenario: home at (0, 0), the 'hospital helipad' circle of r = 60 m
at (north -250, east 250), plus a square polygon 'school' (north 100..200, east -300..-200).
"""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2
from shapely.geometry import LineString, Polygon

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation import fence_check, geofence, mission_params
from autopilot.navigation.fence_check import (
    HOME_SEQ,
    KIND_INCLUSION,
    KIND_LEG,
    KIND_POINT,
    check_mission,
)
from autopilot.navigation.zones import Zone, circle_zone, polygon_zone
from autopilot.params.registry import ParamStore

ORIGIN = GeoOrigin(45.0, 7.6, 250.0)
HOME = (0.0, 0.0)
HELIPAD = circle_zone("hospital helipad", (-250.0, 250.0), 60.0, False, "scenario")
SCHOOL = polygon_zone(
    "school", [(100.0, -300.0), (100.0, -200.0), (200.0, -200.0), (200.0, -300.0)], False, "fence"
)
ZONES = (HELIPAD, SCHOOL)

WAYPOINT, LOITER_TIME, RTL, TAKEOFF, DO_JUMP = 16, 19, 20, 22, 177


def params() -> ParamStore:
    return ParamStore(mission_params.PARAMS + geofence.PARAMS + fence_check.PARAMS)


def item(
    seq: int,
    n: float = 0.0,
    e: float = 0.0,
    cmd: int = WAYPOINT,
    p1: float = 0.0,
    p2: float = 0.0,
    p3: float = 0.0,
    z: float = 30.0,
    at: bool = True,
) -> MissionItem:
    x = y = 0
    if at:
        lat, lon, _ = ORIGIN.to_geodetic(n, e, 0.0)
        x, y = round(lat * 1e7), round(lon * 1e7)
    return MissionItem(seq, 6, cmd, 0, 1, p1, p2, p3, math.nan, x, y, z)


def takeoff(seq: int = 0) -> MissionItem:
    return item(seq, cmd=TAKEOFF, at=False)


def check(
    items: list[MissionItem], zones: tuple[Zone, ...] = ZONES, p: ParamStore | None = None
) -> fence_check.FenceCheckResult:
    return check_mission(tuple(items), zones, ORIGIN, HOME, p or params())


def test_second_leg_crossing_the_helipad_is_refused_naming_item_and_zone() -> None:
    # home -> item 1 (-250, 0) is clear (250 m from the centre); item 1 -> item 2 (-250, 500)
    # runs along north = -250, straight through the centre
    res = check([takeoff(), item(1, -250.0, 0.0), item(2, -250.0, 500.0)])
    assert res.result == mavlink2.MAV_MISSION_DENIED
    assert res.text == "Mission item 2: leg from item 1 crosses no-fly zone 'hospital helipad'"
    assert len(res.blocked_legs) == 1
    leg = res.blocked_legs[0]
    assert (leg.from_seq, leg.to_seq, leg.zone, leg.kind) == (1, 2, "hospital helipad", KIND_LEG)
    assert math.dist(leg.start_ne_m, (-250.0, 0.0)) < 0.05  # degE7 rounding: < 1 cm
    assert math.dist(leg.end_ne_m, (-250.0, 500.0)) < 0.05
    assert leg.radius_m == 2.0  # NAV_ACC_RAD


def test_points_outside_but_leg_through_the_zone_are_what_px4_misses() -> None:
    # both waypoints are far outside the circle; only the leg between them meets it
    a, b = item(1, -250.0, 0.0), item(2, -250.0, 500.0)
    for it in (a, b):
        n, e, _ = ORIGIN.to_ned(it.lat_deg, it.lon_deg, ORIGIN.alt_m)
        assert not HELIPAD.contains_ne(n, e)
    assert not check([takeoff(), a, b]).accepted


def test_leg_passing_5_m_outside_is_refused_with_a_10_m_acceptance_radius() -> None:
    # the leg along north = -315 passes 65 m from the centre: 5 m outside r = 60
    legs = [takeoff(), item(1, -315.0, 0.0, p2=10.0), item(2, -315.0, 500.0, p2=10.0)]
    res = check(legs)
    assert res.result == mavlink2.MAV_MISSION_DENIED
    assert res.text == "Mission item 2: leg from item 1 crosses no-fly zone 'hospital helipad'"
    assert res.blocked_legs[0].radius_m == 10.0
    # with the default 2 m radius the same leg clears by 5 - 2 = 3 m
    narrow = [takeoff(), item(1, -315.0, 0.0), item(2, -315.0, 500.0)]
    assert check(narrow).accepted


def test_loiter_circle_dipping_29_m_into_the_zone_is_refused() -> None:
    # loiter centre at east 331: 81 m from the zone centre, 21 m outside it; radius 50 m
    # reaches 81 - 50 = 31 m from the centre, 60 - 31 = 29 m inside the zone
    mission = [takeoff(), item(1, -250.0, 450.0), item(2, -250.0, 331.0, cmd=LOITER_TIME,
                                                      p1=30.0, p3=50.0)]  # fmt: skip
    res = check(mission)
    assert res.result == mavlink2.MAV_MISSION_DENIED
    assert res.text == "Mission item 2: loiter circle (50 m) enters no-fly zone 'hospital helipad'"
    assert [(b.from_seq, b.kind) for b in res.blocked_legs] == [(2, KIND_POINT)]
    # a negative param3 (counter-clockwise) is the same circle
    ccw = [*mission[:2], item(2, -250.0, 331.0, cmd=LOITER_TIME, p1=30.0, p3=-50.0)]
    assert not check(ccw).accepted
    # param3 = 0 takes NAV_LOITER_RAD (80 m): refused as well
    dflt = [*mission[:2], item(2, -250.0, 331.0, cmd=LOITER_TIME, p1=30.0, p3=0.0)]
    assert check(dflt).text.startswith("Mission item 2: loiter circle (80 m)")
    # radius 20 m stays 81 - 20 - 60 = 1 m clear
    small = [*mission[:2], item(2, -250.0, 331.0, cmd=LOITER_TIME, p1=30.0, p3=20.0)]
    assert check(small).accepted


def test_clean_mission_is_accepted() -> None:
    res = check(
        [takeoff(), item(1, 100.0, 0.0), item(2, 100.0, -100.0), item(3, cmd=RTL, at=False)]
    )
    assert res.result == mavlink2.MAV_MISSION_ACCEPTED
    assert res.text == ""
    assert res.blocked_legs == ()


def test_leg_across_a_polygon_exclusion_is_refused() -> None:
    # home -> (0, -400) runs 100 m south of the square (north 100..200), (0, -400) ->
    # (150, -400) 100 m west of it (east -300..-200); north = 150 from east -400 to -100
    # crosses it
    res = check([item(0, 0.0, -400.0), item(1, 150.0, -400.0), item(2, 150.0, -100.0)])
    assert res.text == "Mission item 2: leg from item 1 crosses no-fly zone 'school'"
    assert [(b.from_seq, b.to_seq, b.zone) for b in res.blocked_legs] == [(1, 2, "school")]


def test_first_leg_from_home_is_checked() -> None:
    # home (0, 0) -> (-500, 500) runs through the centre (-250, 250)
    res = check([takeoff(), item(1, -500.0, 500.0)])
    assert res.text == "Mission item 1: leg from home crosses no-fly zone 'hospital helipad'"
    assert res.blocked_legs[0].from_seq == HOME_SEQ


def test_return_leg_is_checked() -> None:
    # (-500, 0) and (-500, 500) are reached around the zone; RTL flies straight home
    # from (-500, 500) through (-250, 250)
    res = check([item(0, -500.0, 0.0), item(1, -500.0, 500.0), item(2, cmd=RTL, at=False)])
    assert (
        res.text == "Mission item 2: return leg from item 1 crosses no-fly zone 'hospital helipad'"
    )
    leg = res.blocked_legs[0]
    assert (leg.from_seq, leg.to_seq) == (1, HOME_SEQ)


def test_jump_back_leg_is_checked_only_when_the_jump_is_taken() -> None:
    # (0, 500) -> (-500, 500) -> (-500, 0) goes around the zone; jumping back from
    # (-500, 0) to item 0 at (0, 500) cuts through the centre
    base = [item(0, 0.0, 500.0), item(1, -500.0, 500.0), item(2, -500.0, 0.0)]
    jump = item(3, cmd=DO_JUMP, p1=0.0, p2=1.0, at=False)
    res = check([*base, jump])
    assert res.text == (
        "Mission item 3: jump leg from item 2 to item 0 crosses no-fly zone 'hospital helipad'"
    )
    never = item(3, cmd=DO_JUMP, p1=0.0, p2=0.0, at=False)  # repeat 0: never jumps
    assert check([*base, never]).accepted


def test_inclusion_fence_point_and_leg() -> None:
    # an L-shaped inclusion: the square -400..400 without its corner north, east > 50
    ell = polygon_zone("field", [(-400.0, -400.0), (-400.0, 400.0), (50.0, 400.0), (50.0, 50.0),
                                 (400.0, 50.0), (400.0, -400.0)], True, "fence")  # fmt: skip
    out = check([item(0, 300.0, 300.0)], (ell,))
    assert out.text == "Mission item 0: outside 'field'"
    assert out.blocked_legs[0].kind == KIND_INCLUSION
    # both ends inside, the straight leg cuts the missing corner at (100, 100)
    cut = check([item(0, 300.0, -100.0), item(1, -100.0, 300.0)], (ell,))
    assert cut.text == "Mission item 1: leg from item 0 leaves 'field'"
    assert check([item(0, -100.0, -100.0), item(1, -100.0, 300.0)], (ell,)).accepted


def test_max_distance_and_altitude() -> None:
    p = params()
    p.set("GF_MAX_HOR_DIST", 300.0)
    p.set("GF_MAX_VER_DIST", 100.0)
    # 500 m away plus its 2 m acceptance radius
    res = check([item(0, 0.0, -500.0)], (), p)
    assert res.text == "Mission item 0: 502 m from home, fence max 300 m"
    high = check([item(0, 0.0, 100.0, z=120.0)], (), p)
    assert high.text == "Mission item 0: 120 m above home, fence max 100 m"
    assert check([item(0, 0.0, 100.0, z=90.0)], (), p).accepted


def test_check_position_for_home_and_vehicle() -> None:
    assert fence_check.check_position(ZONES, (0.0, 0.0)).accepted
    res = fence_check.check_position(ZONES, (-250.0, 250.0), "Home")
    assert res.text == "Home inside no-fly zone 'hospital helipad'"


def _segment_point_distance_m(
    a: tuple[float, float], b: tuple[float, float], c: tuple[float, float]
) -> float:
    """Distance from c to the segment a-b, by hand: shapely answers inf for a segment whose
    length underflows (a = (11, 4.7e-172), b = (11, 0): found by hypothesis)."""
    dn, de = b[0] - a[0], b[1] - a[1]
    len2 = dn * dn + de * de
    t = 0.0 if len2 == 0.0 else max(0.0, min(1.0, ((c[0] - a[0]) * dn + (c[1] - a[1]) * de) / len2))
    return math.hypot(a[0] + t * dn - c[0], a[1] + t * de - c[1])


# --- property: a leg that stays clear of every zone by more than its radius is accepted ---

coords = st.floats(-400.0, 400.0, allow_nan=False)


@settings(max_examples=80, deadline=None)
@given(
    an=coords, ae=coords, bn=coords, be=coords,
    cn=coords, ce=coords, big_r=st.floats(5.0, 150.0), r=st.floats(0.5, 40.0),
    half_n=st.floats(5.0, 100.0), half_e=st.floats(5.0, 100.0),
)  # fmt: skip
def test_clear_legs_are_accepted_and_crossing_legs_refused(
    an: float, ae: float, bn: float, be: float, cn: float, ce: float,
    big_r: float, r: float, half_n: float, half_e: float,
) -> None:  # fmt: skip
    circle = circle_zone("c", (cn, ce), big_r, False, "fence")
    rect_pts = [(-cn - half_n, ce - half_e), (-cn - half_n, ce + half_e),
                (-cn + half_n, ce + half_e), (-cn + half_n, ce - half_e)]  # fmt: skip
    rect = polygon_zone("r", rect_pts, False, "fence")
    p = params()
    p.set("NAV_ACC_RAD", r)
    seg = LineString([(an, ae), (bn, be)])
    # exact clearances: analytic for the circle, shapely for the polygon
    clear_c = _segment_point_distance_m((an, ae), (bn, be), (cn, ce)) - big_r
    clear_r = seg.distance(Polygon(rect_pts))
    # home = a: the legs are a -> a and a -> b, all buffered by r
    res = check_mission(
        (item(0, an, ae, p2=r), item(1, bn, be, p2=r)), (circle, rect), ORIGIN, (an, ae), p
    )
    # tolerance: circumscribed polygons (0.12 % of a radius) and degE7 rounding (< 1 cm)
    eps = 0.002 * (big_r + r) + 0.05
    if clear_c > r + eps and clear_r > r + eps:
        assert res.accepted, res.text
    if clear_c <= 0.0 or clear_r <= 0.0:
        assert not res.accepted
