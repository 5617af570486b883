"""Mission validation against the fences at upload: every leg as flown, not only the points.

PX4's feasibility check (navigator/MissionFeasibility) tests each waypoint against the
fence, so a leg between two clear waypoints may cross a no-fly zone, and a loiter circle
around a clear centre may dip into one. Here each leg is the region the vehicle may use:
the convex hull of the discs around its two ends, a disc being the item's acceptance radius
(param2 of a waypoint, else NAV_ACC_RAD) or, for NAV_LOITER_UNLIM / NAV_LOITER_TIME, its
loiter radius (|param3|, NAV_LOITER_RAD when 0) if larger. For equal radii that hull is the
segment buffered by the radius. The legs are those the executor flies:

- from home (the mission is assumed to start there) to the first positional item; an
  implicit or a NAV_TAKEOFF climb is vertical, so it adds no horizontal leg,
- between consecutive positional items (16, 17, 19, 21, 22; takeoff and land without a
  position stay where the vehicle is),
- NAV_RETURN_TO_LAUNCH: from the last position to home (as moved by DO_SET_HOME),
- DO_JUMP with a repeat count other than 0: from the last position to the first
  positional item at or after the jump target (the jump-back leg; the fall-through leg is
  the ordinary next leg).

Every item's own disc is checked too, and the item's distance and height against
GF_MAX_HOR_DIST / GF_MAX_VER_DIST. A conflict refuses the whole upload with
MAV_MISSION_DENIED: PX4 itself ACKs the upload and refuses the mission later ("Geofence
violation for waypoint N", then "mission check failed"), but MAVLink has no fence result
and DENIED is what a client shows as "the vehicle refused this plan". Items are named by
their sequence number, as the other upload checks name them.

Circle exclusion zones are tested as the polygon circumscribing the circle and leg discs
likewise, so the check errs on the side of refusing by at most 0.12 % of a radius.

The navigation map's obstacles (buildings, canopy, ridges: footprints with a top) are solid
below their top: an item within OBSTACLE_BERTH_M of a footprint lower than
OBSTACLE_CLEARANCE_M above its top, or a leg whose height over the footprint (grown by
OBSTACLE_BERTH_M) is, is refused naming the item and the obstacle. A leg's height goes
linearly from its start item's to its end item's (the executor flies straight in 3-D); a
leg from home flies at its end's height (the climb at home is vertical), a return leg at
max(last height, RTL_RETURN_ALT) (Return climbs first). An obstacle leg is a 'leg'
conflict: a detour around the footprint (:func:`obstacle_zones_for`) can fix it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final

import shapely
from pymavlink.dialects.v20 import common as mavlink2
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from autopilot.lib.geodesy import GeoOrigin
from autopilot.lib.obstacle_field import Obstacle
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.mission_validation import (
    DO_JUMP,
    DO_SET_HOME,
    NAV_LOITER_TIME,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_WAYPOINT,
    NAV_WITH_POSITION,
)
from autopilot.navigation.zones import CIRCLE_QUAD_SEGS, Zone, polygon_zone
from autopilot.params.registry import ParamDef, ParamStore

NE = tuple[float, float]

ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
DENIED = mavlink2.MAV_MISSION_DENIED

FRAMES_AMSL = frozenset({0, 5})
HOME_SEQ: Final = -1
"""``from_seq`` / ``to_seq`` of a leg that starts or ends at home."""

KIND_LEG: Final = "leg"
"""The leg between two clear items crosses an exclusion zone: a detour can fix it."""
KIND_POINT: Final = "point"
"""The item's own disc (position, acceptance or loiter radius) meets an exclusion zone."""
KIND_INCLUSION: Final = "inclusion"
"""The leg or the item's disc leaves the inclusion fence."""
KIND_LIMIT: Final = "limit"
"""The item is beyond GF_MAX_HOR_DIST or above GF_MAX_VER_DIST."""

PARAMS: tuple[ParamDef, ...] = (
    ParamDef("NAV_LOITER_RAD", 80.0, 25.0, 1000.0, "m",
             "Loiter radius of NAV_LOITER_UNLIM/TIME items whose param3 is 0 (fence check)"),
)  # fmt: skip

OBSTACLE_CLEARANCE_M: Final = 2.0
"""Height a path keeps above an obstacle's top (the vertical tracking error, with room)."""
OBSTACLE_BERTH_M: Final = 1.0
"""Horizontal distance a path keeps from a footprint below its top. The path itself, not
the items' acceptance discs: a leg may run along a wall (a reroute keeps PLN_MARGIN_M)."""


@dataclass(frozen=True)
class MapObstacle:
    """An obstacle of the navigation map as the checks use it: footprint and top."""

    name: str
    kind: str
    footprint: Polygon
    """Shapely polygon in (north_m, east_m), prepared."""
    top_m: float
    """Above home's ground (the terrain under it plus its height)."""

    @property
    def label(self) -> str:
        return f"{self.kind} '{self.name}'"


def map_obstacles(
    obstacles: Sequence[Obstacle], terrain_height_m: Callable[[float, float], float]
) -> tuple[MapObstacle, ...]:
    """The map's obstacles with their tops (base: the terrain at the first vertex, as the
    map's line-of-sight field and the planner take it)."""
    out = []
    for o in obstacles:
        fp = Polygon([(float(n), float(e)) for n, e in o.polygon_ne_m])
        shapely.prepare(fp)
        out.append(
            MapObstacle(o.name, o.kind, fp, terrain_height_m(*o.polygon_ne_m[0]) + o.height_m)
        )
    return tuple(out)


def _lowest_over(a: NE, b: NE, ha_m: float, hb_m: float, region: BaseGeometry) -> float | None:
    """Lowest height of the straight path a -> b (heights linear along it) inside
    ``region``, or None when the path does not meet it."""
    if a == b:
        return min(ha_m, hb_m) if shapely.intersects_xy(region, *a) else None
    inter = LineString([a, b]).intersection(region)
    if inter.is_empty:
        return None
    dn, de = b[0] - a[0], b[1] - a[1]
    ll = dn * dn + de * de
    low = math.inf
    for n, e in shapely.get_coordinates(inter):
        t = min(1.0, max(0.0, ((n - a[0]) * dn + (e - a[1]) * de) / ll))
        low = min(low, ha_m + (hb_m - ha_m) * t)
    return low


def path_through_obstacle(
    obstacles: Sequence[MapObstacle], start_ned_m: tuple[float, float, float],
    end_ned_m: tuple[float, float, float], clearance_m: float = OBSTACLE_CLEARANCE_M,
) -> str | None:  # fmt: skip
    """Why the straight path between two NED points is not clear of the obstacles (it
    passes over a footprint lower than ``clearance_m`` above the top), or None. For
    DO_REPOSITION, which flies that straight line."""
    a, b = (start_ned_m[0], start_ned_m[1]), (end_ned_m[0], end_ned_m[1])
    ha, hb = -start_ned_m[2], -end_ned_m[2]
    for ob in obstacles:
        low = _lowest_over(a, b, ha, hb, ob.footprint)
        if low is not None and low < ob.top_m + clearance_m:
            return f"path passes through {ob.label} (top {ob.top_m:.0f} m) at {low:.0f} m"
    return None


def obstacle_zones_for(
    result: FenceCheckResult, obstacles: Sequence[MapObstacle]
) -> tuple[Zone, ...]:
    """The obstacles a refused check names in its 'leg' conflicts, as exclusion zones the
    planner routes around (source 'obstacle')."""
    named = {b.zone for b in result.blocked_legs if b.kind == KIND_LEG}
    return tuple(
        polygon_zone(ob.label, tuple(ob.footprint.exterior.coords)[:-1], False, "obstacle")
        for ob in obstacles
        if ob.label in named
    )


_CIRCUMSCRIBE = 1.0 / math.cos(math.pi / (4 * CIRCLE_QUAD_SEGS))
"""Radius factor that makes a buffered polygon contain its circle."""
_MIN_RADIUS_M: Final = 0.01


@dataclass(frozen=True, slots=True)
class BlockedLeg:
    """A conflict the planner may route around (``kind`` 'leg') or must report."""

    from_seq: int
    """Item the leg starts at (HOME_SEQ: home); for 'point' and 'limit', the item itself."""
    to_seq: int
    """Item the leg ends at (HOME_SEQ: the return to home)."""
    start_ne_m: NE
    end_ne_m: NE
    zone: str
    kind: str
    radius_m: float
    """The larger of the two end radii (acceptance or loiter) the leg was buffered by."""


@dataclass(frozen=True, slots=True)
class FenceCheckResult:
    result: int
    """MAV_MISSION_RESULT: ACCEPTED or DENIED."""
    text: str
    """The first conflict in mission order ("" when accepted), for STATUSTEXT."""
    blocked_legs: tuple[BlockedLeg, ...] = ()

    @property
    def accepted(self) -> bool:
        return self.result == ACCEPTED


@dataclass(frozen=True, slots=True)
class _Point:
    seq: int
    ne: NE
    radius_m: float
    loiter: bool
    height_m: float  # above home, NaN when the item has none


@dataclass(frozen=True, slots=True)
class _Leg:
    from_seq: int
    to_seq: int
    a: NE
    b: NE
    ra_m: float
    rb_m: float
    item_seq: int
    """The item whose flight this leg is (the target, the RTL or the DO_JUMP item)."""
    label: str
    """How the refusal names it: 'leg from item 1', 'return leg from item 2', ..."""


class _Fences:
    """The zones in the form the check needs: exclusions (circles circumscribed) one by
    one, the inclusion zones as one union (circles inscribed: both err toward refusing)."""

    def __init__(self, zones: tuple[Zone, ...]) -> None:
        self.excl: list[tuple[str, BaseGeometry]] = []
        incl: list[BaseGeometry] = []
        self.incl_names: list[str] = []
        for z in zones:
            if z.inclusion:
                incl.append(z.geometry)
                self.incl_names.append(z.name)
                continue
            if z.circle_center_ne_m is not None:
                g: BaseGeometry = _disc(z.circle_center_ne_m, z.circle_radius_m)
            else:
                g = z.geometry
            shapely.prepare(g)
            self.excl.append((z.name, g))
        self.incl: BaseGeometry | None = shapely.union_all(incl) if incl else None
        if self.incl is not None:
            shapely.prepare(self.incl)

    @property
    def incl_label(self) -> str:
        return f"'{self.incl_names[0]}'" if len(self.incl_names) == 1 else "the inclusion fence"


def _disc(center: NE, radius_m: float) -> Polygon:
    r = max(radius_m, _MIN_RADIUS_M) * _CIRCUMSCRIBE
    return Point(center).buffer(r, quad_segs=CIRCLE_QUAD_SEGS)


def _leg_region(leg: _Leg) -> BaseGeometry:
    """Convex hull of the two end discs (the buffered segment when the radii are equal)."""
    return shapely.union(_disc(leg.a, leg.ra_m), _disc(leg.b, leg.rb_m)).convex_hull


def _item_ne(it: MissionItem, origin: GeoOrigin) -> NE:
    n, e, _ = origin.to_ned(it.lat_deg, it.lon_deg, origin.alt_m)
    return (n, e)


def _height_m(it: MissionItem, origin: GeoOrigin, home_down_m: float) -> float:
    if math.isnan(it.z):
        return math.nan
    if it.frame in FRAMES_AMSL:
        return it.z - (origin.alt_m - home_down_m)
    return it.z


def _radius(it: MissionItem, acc_default_m: float, loiter_default_m: float) -> tuple[float, bool]:
    acc = it.param2 if it.command == NAV_WAYPOINT and it.param2 > 0.0 else acc_default_m
    if it.command in (NAV_LOITER_UNLIM, NAV_LOITER_TIME):
        p3 = it.param3
        loiter = abs(p3) if math.isfinite(p3) and p3 != 0.0 else loiter_default_m
        return (max(acc, loiter), loiter > acc)
    return (acc, False)


def flown_geometry(
    items: tuple[MissionItem, ...],
    origin: GeoOrigin,
    home_ne_m: NE,
    params: ParamStore,
    home_down_m: float = 0.0,
) -> tuple[list[_Point], list[_Leg]]:
    """The positional items and the legs between them, as the executor flies them."""
    acc = params.get("NAV_ACC_RAD")
    loiter = params.get("NAV_LOITER_RAD")
    pts_by_index: dict[int, _Point] = {}
    for i, it in enumerate(items):
        if it.command in NAV_WITH_POSITION and not (it.x == 0 and it.y == 0):
            r, is_loiter = _radius(it, acc, loiter)
            pts_by_index[i] = _Point(it.seq, _item_ne(it, origin), r, is_loiter,
                                     _height_m(it, origin, home_down_m))  # fmt: skip
    points: list[_Point] = []
    legs: list[_Leg] = []
    prev_ne, prev_seq, prev_r = home_ne_m, HOME_SEQ, acc
    home = home_ne_m
    for i, it in enumerate(items):
        cmd = it.command
        pt = pts_by_index.get(i)
        if pt is not None:
            points.append(pt)
            legs.append(_Leg(prev_seq, pt.seq, prev_ne, pt.ne, prev_r, pt.radius_m, pt.seq,
                             f"leg from {_item_label(prev_seq)}"))  # fmt: skip
            prev_ne, prev_seq, prev_r = pt.ne, pt.seq, pt.radius_m
        elif cmd == NAV_RETURN_TO_LAUNCH:
            legs.append(_Leg(prev_seq, HOME_SEQ, prev_ne, home, prev_r, acc, it.seq,
                             f"return leg from {_item_label(prev_seq)}"))  # fmt: skip
            prev_ne, prev_seq, prev_r = home, it.seq, acc
        elif cmd == DO_JUMP and it.param2 != 0.0:
            target = next(
                (pts_by_index[k] for k in range(max(int(it.param1), 0), len(items))
                 if k in pts_by_index), None,
            )  # fmt: skip
            if target is not None:
                label = f"jump leg from {_item_label(prev_seq)} to item {target.seq}"
                legs.append(_Leg(prev_seq, target.seq, prev_ne, target.ne, prev_r,
                                 target.radius_m, it.seq, label))  # fmt: skip
        elif cmd == DO_SET_HOME:
            home = prev_ne if it.param1 == 1.0 else _item_ne(it, origin)
    return points, legs


def _item_label(seq: int) -> str:
    return "home" if seq == HOME_SEQ else f"item {seq}"


def check_mission(
    items: tuple[MissionItem, ...],
    zones: tuple[Zone, ...],
    origin: GeoOrigin,
    home_ne_m: NE,
    params: ParamStore,
    home_down_m: float = 0.0,
    obstacles: Sequence[MapObstacle] = (),
) -> FenceCheckResult:
    """ACCEPTED, or DENIED with the first conflict named and every conflict listed.

    ``home_down_m`` is home's NED down coordinate (for AMSL item heights); ``params`` must
    hold NAV_ACC_RAD, NAV_LOITER_RAD, GF_MAX_HOR_DIST and GF_MAX_VER_DIST (and
    RTL_RETURN_ALT when there are ``obstacles``; 0 if absent).
    """
    points, legs = flown_geometry(items, origin, home_ne_m, params, home_down_m)
    fences = _Fences(zones)
    max_h = params.get("GF_MAX_HOR_DIST")
    max_v = params.get("GF_MAX_VER_DIST")
    blocked: list[BlockedLeg] = []
    texts: list[tuple[int, int, str]] = []  # (item seq, order, text): first by mission order
    point_hits: set[tuple[int, str]] = set()  # (seq, zone) already reported at the item
    order = 0

    def report(seq: int, text: str, leg: BlockedLeg) -> None:
        nonlocal order
        blocked.append(leg)
        texts.append((seq, order, text))
        order += 1

    for pt in points:
        where = f"Mission item {pt.seq}"
        disc = _disc(pt.ne, pt.radius_m)
        circle = (f"loiter circle ({pt.radius_m:.0f} m)" if pt.loiter
                  else f"acceptance radius ({pt.radius_m:.0f} m)")  # fmt: skip
        for name, g in fences.excl:
            if shapely.contains_xy(g, *pt.ne):
                text = f"{where}: inside no-fly zone '{name}'"
            elif g.intersects(disc):
                text = f"{where}: {circle} enters no-fly zone '{name}'"
            else:
                continue
            point_hits.add((pt.seq, name))
            report(pt.seq, text, BlockedLeg(pt.seq, pt.seq, pt.ne, pt.ne, name, KIND_POINT,
                                            pt.radius_m))  # fmt: skip
        if fences.incl is not None and not fences.incl.covers(disc):
            point_hits.add((pt.seq, ""))
            report(pt.seq, f"{where}: outside {fences.incl_label}",
                   BlockedLeg(pt.seq, pt.seq, pt.ne, pt.ne, fences.incl_label.strip("'"),
                              KIND_INCLUSION, pt.radius_m))  # fmt: skip
        dn, de = pt.ne[0] - home_ne_m[0], pt.ne[1] - home_ne_m[1]
        dist = math.hypot(dn, de) + pt.radius_m
        if max_h > 0.0 and dist > max_h:
            report(pt.seq, f"{where}: {dist:.0f} m from home, fence max {max_h:.0f} m",
                   BlockedLeg(pt.seq, pt.seq, pt.ne, pt.ne, f"max distance {max_h:.0f} m",
                              KIND_LIMIT, pt.radius_m))  # fmt: skip
        if max_v > 0.0 and pt.height_m > max_v:
            report(pt.seq, f"{where}: {pt.height_m:.0f} m above home, fence max {max_v:.0f} m",
                   BlockedLeg(pt.seq, pt.seq, pt.ne, pt.ne, f"max altitude {max_v:.0f} m",
                              KIND_LIMIT, pt.radius_m))  # fmt: skip
    for leg in legs:
        region = _leg_region(leg)
        seq = leg.item_seq
        where = f"Mission item {seq}"
        what = leg.label
        r = max(leg.ra_m, leg.rb_m)
        for name, g in fences.excl:
            if (leg.from_seq, name) in point_hits or (leg.to_seq, name) in point_hits:
                continue
            if g.intersects(region):
                report(
                    seq,
                    f"{where}: {what} crosses no-fly zone '{name}'",
                    BlockedLeg(leg.from_seq, leg.to_seq, leg.a, leg.b, name, KIND_LEG, r),
                )
        ends_out = (leg.from_seq, "") in point_hits or (leg.to_seq, "") in point_hits
        if fences.incl is not None and not ends_out and not fences.incl.covers(region):
            report(seq, f"{where}: {what} leaves {fences.incl_label}",
                   BlockedLeg(leg.from_seq, leg.to_seq, leg.a, leg.b,
                              fences.incl_label.strip("'"), KIND_INCLUSION, r))  # fmt: skip
    if obstacles:
        rtl_alt = params.get("RTL_RETURN_ALT") if "RTL_RETURN_ALT" in params else 0.0
        for seq, text, conflict in _obstacle_conflicts(points, legs, obstacles, rtl_alt):
            report(seq, text, conflict)
    if not blocked:
        return FenceCheckResult(ACCEPTED, "")
    order_of = {it.seq: i for i, it in enumerate(items)}
    first = min(texts, key=lambda t: (order_of.get(t[0], len(items)), t[1]))
    return FenceCheckResult(DENIED, first[2], tuple(blocked))


def _obstacle_conflicts(
    points: list[_Point], legs: list[_Leg], obstacles: Sequence[MapObstacle], rtl_alt_m: float
) -> list[tuple[int, str, BlockedLeg]]:
    """(item seq, text, conflict) for every item disc and leg below an obstacle's top."""
    out: list[tuple[int, str, BlockedLeg]] = []
    height = {pt.seq: pt.height_m for pt in points}
    hits: set[tuple[int, str]] = set()
    for pt in points:
        h = 0.0 if math.isnan(pt.height_m) else pt.height_m
        disc = _disc(pt.ne, OBSTACLE_BERTH_M)
        for ob in obstacles:
            if h >= ob.top_m + OBSTACLE_CLEARANCE_M or not ob.footprint.intersects(disc):
                continue
            hits.add((pt.seq, ob.label))
            inside = shapely.contains_xy(ob.footprint, *pt.ne)
            where = "inside" if inside else f"within {OBSTACLE_BERTH_M:.0f} m of"
            text = (f"Mission item {pt.seq}: {where} {ob.label} (top {ob.top_m:.0f} m) "
                    f"at {h:.0f} m")  # fmt: skip
            out.append((pt.seq, text, BlockedLeg(pt.seq, pt.seq, pt.ne, pt.ne, ob.label,
                                                 KIND_POINT, OBSTACLE_BERTH_M)))  # fmt: skip
    for leg in legs:
        ha = height.get(leg.from_seq, math.nan)
        hb = height.get(leg.to_seq, math.nan) if leg.to_seq != HOME_SEQ else math.nan
        if leg.to_seq == HOME_SEQ:  # Return climbs to RTL_RETURN_ALT first
            ha = hb = max(0.0 if math.isnan(ha) else ha, rtl_alt_m)
        ha = hb if math.isnan(ha) else ha
        hb = ha if math.isnan(hb) else hb
        if math.isnan(ha):
            ha = hb = 0.0
        r = OBSTACLE_BERTH_M
        for ob in obstacles:
            if (leg.from_seq, ob.label) in hits or (leg.to_seq, ob.label) in hits:
                continue
            if min(ha, hb) >= ob.top_m + OBSTACLE_CLEARANCE_M:
                continue
            low = _lowest_over(leg.a, leg.b, ha, hb, ob.footprint.buffer(r))
            if low is None or low >= ob.top_m + OBSTACLE_CLEARANCE_M:
                continue
            text = (f"Mission item {leg.item_seq}: {leg.label} passes through {ob.label} "
                    f"(top {ob.top_m:.0f} m) at {low:.0f} m")  # fmt: skip
            out.append((leg.item_seq, text, BlockedLeg(leg.from_seq, leg.to_seq, leg.a, leg.b,
                                                       ob.label, KIND_LEG, r)))  # fmt: skip
    return out


def check_position(zones: tuple[Zone, ...], ne_m: NE, what: str = "Vehicle") -> FenceCheckResult:
    """Is ``ne_m`` allowed by the fence (outside every exclusion, inside an inclusion)?

    PX4 accepts any fence upload but refuses to arm "outside geofence" while GF_ACTION is
    not none; the commander can call this for home or the vehicle before arming, and for
    a fence uploaded on the ground.
    """
    incl = [z for z in zones if z.inclusion]
    for z in zones:
        if not z.inclusion and z.contains_ne(*ne_m):
            return FenceCheckResult(DENIED, f"{what} inside no-fly zone '{z.name}'")
    if incl and not any(z.contains_ne(*ne_m) for z in incl):
        label = f"'{incl[0].name}'" if len(incl) == 1 else "the inclusion fence"
        return FenceCheckResult(DENIED, f"{what} outside {label}")
    return FenceCheckResult(ACCEPTED, "")


__all__ = [
    "HOME_SEQ",
    "PARAMS",
    "BlockedLeg",
    "FenceCheckResult",
    "MapObstacle",
    "check_mission",
    "check_position",
    "flown_geometry",
    "map_obstacles",
    "obstacle_zones_for",
    "path_through_obstacle",
]
