"""Survey and search patterns as waypoint sequences, and their conversion to a mission.

Every generator works in local metres about home, (north_m, east_m), the frame the
fence zones (autopilot/navigation/zones.py) use, so clipping, buffering and coverage are shapely
calls. Patterns:

* :func:`lawnmower` — boustrophedon coverage of a polygon with a nadir camera's ground
  swath (2·h·tan(hfov/2)) and a side overlap; lines along the polygon's minimum-width
  direction (fewest lines) unless a bearing is given; concave areas and holes (exclusion
  zones cut out) are split into cells, each flown back and forth, so a line never leaves
  the area;
* :func:`expanding_square` — the IAMSAR expanding square search from a datum;
* :func:`helix` / :func:`thesis_helix` — the thesis's helix and expanding helix
  (chapter 4: radius 3 m at 0.9 rad/s, r(t) = 3 + 0.2 t) sampled every N degrees;
* :func:`perimeter_orbit` — laps around a fire at a stand-off from its perimeter, with the
  yaw toward the nearest burning edge.

:func:`avoid_exclusions` bends legs that would cross an exclusion zone around the zone's
margin, and :func:`to_mission_items` turns a path into MISSION_ITEM_INT items that pass
autopilot.navigation.mission_validation.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiPoint, Point, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation.mission_validation import ACCEPTED, validate_item, validate_plan
from autopilot.navigation.zones import CIRCLE_QUAD_SEGS, Zone, union_of_exclusions

PointNE = tuple[float, float]
"""(north_m, east_m) about home."""
Point3 = tuple[float, float, float]
"""(north_m, east_m, altitude_m above home)."""
Route = Callable[[tuple[MissionItem, ...]], tuple[MissionItem, ...]]
"""A planner hook: takes a mission, returns it with blocked legs routed around zones."""

THESIS_HELIX_RADIUS_M = 3.0
THESIS_HELIX_RATE_RAD_S = 0.9
THESIS_HELIX_GROWTH_M_S = 0.2
"""Expanding helix r(t) = 3 + 0.2 t (THESIS_MODEL.md, case 4.5; navigation/trajectory.py)."""
THESIS_GROWTH_PER_TURN_M = THESIS_HELIX_GROWTH_M_S * 2.0 * math.pi / THESIS_HELIX_RATE_RAD_S
"""0.2 m/s x (2π / 0.9) s per turn = 1.396 m per turn."""

MIN_SEGMENT_M = 0.5
"""Survey line pieces shorter than this (a line grazing a vertex) are not flown."""
_TOL_M = 1e-6

# MAV_CMD numbers the missions use
NAV_WAYPOINT = 16
NAV_RETURN_TO_LAUNCH = 20
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178
DO_SET_ROI_LOCATION = 195
DO_SET_ROI_NONE = 197
DO_MOUNT_CONTROL = 205
DO_SET_CAM_TRIGG_DIST = 206
DO_GIMBAL_MANAGER_PITCHYAW = 1000
IMAGE_START_CAPTURE = 2000
IMAGE_STOP_CAPTURE = 2001
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_MOUNT_MODE_MAVLINK_TARGETING = 2


# --- camera geometry --------------------------------------------------------------------


def footprint_width_m(altitude_m: float, hfov_rad: float) -> float:
    """Cross-track ground width seen by a nadir camera: 2·h·tan(hfov/2) over flat ground."""
    if not altitude_m > 0.0:
        raise ValueError(f"altitude {altitude_m:g} m must be > 0")
    if not 0.0 < hfov_rad < math.pi:
        raise ValueError(f"field of view {math.degrees(hfov_rad):g}° must be in (0, 180)")
    return 2.0 * altitude_m * math.tan(0.5 * hfov_rad)


def line_spacing_m(swath_width_m: float, overlap: float) -> float:
    """Distance between adjacent lines for a side overlap fraction: width × (1 - overlap)."""
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap {overlap:g} must be in [0, 1)")
    return swath_width_m * (1.0 - overlap)


def path_length_m(points: Sequence[Sequence[float]]) -> float:
    """Horizontal length of a polyline (altitude changes are not counted)."""
    a = np.asarray([(p[0], p[1]) for p in points], dtype=float)
    if len(a) < 2:
        return 0.0
    return float(np.hypot(*np.diff(a, axis=0).T).sum())


# --- lawnmower --------------------------------------------------------------------------


def min_width_bearing(polygon: BaseGeometry) -> tuple[float, float]:
    """(bearing_rad in [0, π), width_m): the direction of lines that minimises their count.

    The minimum width of a convex hull is attained with one hull edge flush to a caliper
    (rotating calipers), so trying every hull edge is exact.
    """
    hull = polygon.convex_hull
    if not isinstance(hull, Polygon):
        raise ValueError("the area has no extent (fewer than three distinct corners)")
    pts = np.asarray(hull.exterior.coords)[:-1]
    best = (0.0, math.inf)
    for i in range(len(pts)):
        d = pts[(i + 1) % len(pts)] - pts[i]
        length = float(np.hypot(*d))
        if length < _TOL_M:
            continue
        u = d / length
        width = float(np.abs((pts - pts[i]) @ np.array([-u[1], u[0]])).max())
        if width < best[1] - 1e-9:
            best = (math.atan2(u[1], u[0]) % math.pi, width)
    return best


@dataclass(frozen=True)
class Lawnmower:
    """A planned coverage pattern and what it achieves."""

    waypoints_ne_m: tuple[PointNE, ...]
    """Flight order: each survey line's start and end (extended by the turn-around)."""
    lines_ne_m: tuple[tuple[PointNE, PointNE], ...]
    """The survey lines as flown (start, end), inside the area, without the extension."""
    swath_width_m: float
    line_spacing_m: float
    sweep_bearing_rad: float
    area: BaseGeometry
    """The polygon actually covered: the requested one minus the exclusion margins."""
    coverage_fraction: float
    """Area of (union of the swaths ∩ area) / area of the area."""
    path_length_m: float
    """From the first waypoint to the last, connecting legs included."""

    def swaths(self) -> BaseGeometry:
        """The ground the camera sees along the survey lines (flat-ended rectangles)."""
        return swath_union(self.lines_ne_m, self.swath_width_m)


def swath_union(lines: Sequence[tuple[PointNE, PointNE]], width_m: float) -> BaseGeometry:
    rects = [LineString(seg).buffer(0.5 * width_m, cap_style="flat") for seg in lines]
    return shapely.union_all(rects)


def _segments(area_rot: BaseGeometry, y: float, x0: float, x1: float) -> list[tuple[float, float]]:
    cut = LineString([(x0 - 1.0, y), (x1 + 1.0, y)]).intersection(area_rot)
    out: list[tuple[float, float]] = []
    for g in getattr(cut, "geoms", [cut]):
        if isinstance(g, LineString) and g.length >= MIN_SEGMENT_M:
            xs = [c[0] for c in g.coords]
            out.append((min(xs), max(xs)))
    return sorted(out)


def _cells(lines: list[list[tuple[float, float]]]) -> list[list[tuple[int, float, float]]]:
    """Boustrophedon decomposition: consecutive line pieces that overlap one-to-one in the
    along-line direction belong to one cell; a split or a merge (concave corner, hole)
    starts new cells, so back-and-forth flight never crosses outside the area."""
    cells: list[list[tuple[int, float, float]]] = []
    open_: dict[int, int] = {}
    prev: list[tuple[float, float]] = []

    def overlap(p: tuple[float, float], q: tuple[float, float]) -> bool:
        return min(p[1], q[1]) - max(p[0], q[0]) > 0.0

    for k, segs in enumerate(lines):
        new_open: dict[int, int] = {}
        for j, s in enumerate(segs):
            above = [i for i, p in enumerate(prev) if overlap(s, p)]
            if len(above) == 1 and above[0] in open_:
                below = [jj for jj, q in enumerate(segs) if overlap(q, prev[above[0]])]
                if below == [j]:
                    cid = open_[above[0]]
                    cells[cid].append((k, s[0], s[1]))
                    new_open[j] = cid
                    continue
            cells.append([(k, s[0], s[1])])
            new_open[j] = len(cells) - 1
        open_, prev = new_open, segs
    return cells


EXACT_ORDER_MAX_CELLS = 7
"""Up to this many cells the visiting order is optimal (Held-Karp over cells and entry
corners, ~0.1 s at 7); beyond, nearest entry first."""

Seg = tuple[PointNE, PointNE]


def _cell_path(
    cell: list[tuple[int, float, float]], ys: list[float], from_first: bool, left: bool
) -> list[Seg]:
    """The cell flown back and forth from one of its four corners."""
    out: list[Seg] = []
    for k, a, b in cell if from_first else cell[::-1]:
        out.append(((a, ys[k]), (b, ys[k])) if left else ((b, ys[k]), (a, ys[k])))
        left = not left
    return out


def _order_cells(
    cells: list[list[tuple[int, float, float]]], ys: list[float], start: PointNE
) -> list[Seg]:
    """Visit order and entry corner of every cell minimising the transit between cells,
    from ``start`` and back to it (the vehicle returns home)."""
    if not cells:
        return []
    opts = [
        [_cell_path(c, ys, f, lft) for f in (True, False) for lft in (True, False)] for c in cells
    ]

    def dist(p: PointNE, q: PointNE) -> float:
        return math.hypot(q[0] - p[0], q[1] - p[1])

    n = len(cells)
    if n > EXACT_ORDER_MAX_CELLS:
        todo, pos, greedy = set(range(n)), start, []
        while todo:
            c, o = min(
                ((c, o) for c in todo for o in range(4)),
                key=lambda co: dist(pos, opts[co[0]][co[1]][0][0]),
            )
            todo.discard(c)
            greedy.extend(opts[c][o])
            pos = greedy[-1][1]
        return greedy
    inf = math.inf
    full = (1 << n) - 1
    cost = [[[inf] * 4 for _ in range(n)] for _ in range(1 << n)]
    prev: dict[tuple[int, int, int], tuple[int, int]] = {}
    for c in range(n):
        for o in range(4):
            cost[1 << c][c][o] = dist(start, opts[c][o][0][0])
    for mask in range(1, 1 << n):
        for c in range(n):
            if not mask >> c & 1:
                continue
            for o in range(4):
                here = cost[mask][c][o]
                if here == inf:
                    continue
                end = opts[c][o][-1][1]
                for c2 in range(n):
                    if mask >> c2 & 1:
                        continue
                    m2 = mask | 1 << c2
                    for o2 in range(4):
                        v = here + dist(end, opts[c2][o2][0][0])
                        if v < cost[m2][c2][o2] - 1e-9:
                            cost[m2][c2][o2] = v
                            prev[(m2, c2, o2)] = (c, o)
    _, c, o = min(
        (cost[full][c][o] + dist(opts[c][o][-1][1], start), c, o)
        for c in range(n)
        for o in range(4)
    )
    order: list[tuple[int, int]] = []
    mask = full
    while True:
        order.append((c, o))
        back = prev.get((mask, c, o))
        if back is None:
            break
        mask &= ~(1 << c)
        c, o = back
    out: list[Seg] = []
    for c, o in reversed(order):
        out.extend(opts[c][o])
    return out


def lawnmower(
    polygon: Polygon,
    swath_width_m: float,
    overlap: float,
    *,
    bearing_rad: float | None = None,
    zones: Sequence[Zone] = (),
    margin_m: float = 5.0,
    turnaround_m: float = 0.0,
    start_ne_m: PointNE = (0.0, 0.0),
) -> Lawnmower:
    """Cover ``polygon`` minus the exclusion ``zones`` (grown by ``margin_m``).

    Lines run along ``bearing_rad`` (clockwise from north; default: the minimum-width
    direction of the area) and are placed symmetrically across the area with the outer
    swath edges inside or on its boundary: n = ceil((W - w) / s) + 1 lines for an area W
    wide, swath w, spacing s. ``turnaround_m`` extends each line beyond both ends so the
    vehicle is straight and at speed over the area. Connecting legs that would cross a
    zone are bent around it (:func:`avoid_exclusions`).
    """
    if not swath_width_m > 0.0:
        raise ValueError(f"swath width {swath_width_m:g} m must be > 0")
    if turnaround_m < 0.0:
        raise ValueError(f"turn-around {turnaround_m:g} m must be >= 0")
    spacing = line_spacing_m(swath_width_m, overlap)
    area: BaseGeometry = polygon
    if any(not z.inclusion for z in zones):
        area = polygon.difference(union_of_exclusions(zones, margin_m))
    if area.is_empty or area.area <= 0.0:
        raise ValueError("nothing to cover: the polygon lies inside the exclusion zones")
    if bearing_rad is None:
        bearing_rad, _ = min_width_bearing(area)
    rot = affinity.rotate(area, -bearing_rad, origin=(0.0, 0.0), use_radians=True)
    x0, y0, x1, y1 = rot.bounds
    width = y1 - y0
    n = 1 if width <= swath_width_m else math.ceil((width - swath_width_m) / spacing - 1e-9) + 1
    mid = 0.5 * (y0 + y1)
    ys = [mid + (k - 0.5 * (n - 1)) * spacing for k in range(n)]
    lines = [_segments(rot, y, x0, x1) for y in ys]
    c, s = math.cos(-bearing_rad), math.sin(-bearing_rad)
    start_rot = (c * start_ne_m[0] - s * start_ne_m[1], s * start_ne_m[0] + c * start_ne_m[1])
    segs_rot = _order_cells(_cells(lines), ys, start_rot)
    if not segs_rot:
        raise ValueError("the area is too thin for one survey line")

    cb, sb = math.cos(bearing_rad), math.sin(bearing_rad)

    def back(p: PointNE) -> PointNE:
        return (cb * p[0] - sb * p[1], sb * p[0] + cb * p[1])

    segs = [(back(p), back(q)) for p, q in segs_rot]
    wps: list[PointNE] = []
    for (pa, pb), (qa, qb) in zip(segs_rot, segs, strict=True):
        sign = 1.0 if pb[0] >= pa[0] else -1.0
        wps.append(back((pa[0] - sign * turnaround_m, pa[1])) if turnaround_m > 0 else qa)
        wps.append(back((pb[0] + sign * turnaround_m, pb[1])) if turnaround_m > 0 else qb)
    if zones:
        wps = [(p[0], p[1]) for p in avoid_exclusions(wps, zones, margin_m)[0]]
    cover = swath_union(segs, swath_width_m).intersection(area).area / area.area
    return Lawnmower(
        waypoints_ne_m=tuple(wps),
        lines_ne_m=tuple(segs),
        swath_width_m=swath_width_m,
        line_spacing_m=spacing,
        sweep_bearing_rad=bearing_rad,
        area=area,
        coverage_fraction=float(cover),
        path_length_m=path_length_m(wps),
    )


# --- search patterns --------------------------------------------------------------------


def expanding_square(
    datum_ne_m: PointNE,
    spacing_m: float,
    legs: int,
    *,
    first_bearing_rad: float = 0.0,
    clockwise: bool = True,
) -> tuple[PointNE, ...]:
    """IAMSAR expanding square: legs s, s, 2s, 2s, 3s, ... turning 90° after each.

    Starts at the datum; with track spacing s equal to the sweep width every point within
    the square flown is seen once.
    """
    if not spacing_m > 0.0:
        raise ValueError(f"track spacing {spacing_m:g} m must be > 0")
    if legs < 1:
        raise ValueError(f"legs {legs} must be >= 1")
    turn = 0.5 * math.pi if clockwise else -0.5 * math.pi
    pts = [(float(datum_ne_m[0]), float(datum_ne_m[1]))]
    heading = first_bearing_rad
    for i in range(legs):
        length = spacing_m * (i // 2 + 1)
        n, e = pts[-1]
        pts.append((n + length * math.cos(heading), e + length * math.sin(heading)))
        heading += turn
    return tuple(pts)


def helix(
    center_ne_m: PointNE,
    *,
    radius_m: float,
    turns: float,
    start_alt_m: float,
    climb_per_turn_m: float,
    points_per_turn: int = 12,
    growth_per_turn_m: float = 0.0,
    clockwise: bool = False,
    thesis_form: bool = False,
) -> tuple[Point3, ...]:
    """A climbing (and optionally expanding) circle sampled every 360/points_per_turn °.

    At angle θ the radius is r0 + growth·θ/2π and the altitude start + climb·θ/2π. The
    offset from the centre is r·(-cos θ, ±sin θ) — the thesis's phase: the path starts
    south of the centre heading east (counter-clockwise seen from above). With
    ``thesis_form`` the offset is r·(1 - cos θ, ±sin θ) from ``center_ne_m``, the thesis's
    x = r(t)(1 - cos ωt), y = r(t) sin ωt: every loop passes through that start point, and
    a growing radius grows the loops away from it rather than spiralling outward.
    """
    if not radius_m > 0.0:
        raise ValueError(f"radius {radius_m:g} m must be > 0")
    if not turns > 0.0:
        raise ValueError(f"turns {turns:g} must be > 0")
    if points_per_turn < 3:
        raise ValueError(f"points per turn {points_per_turn} must be >= 3")
    if radius_m + growth_per_turn_m * turns <= 0.0:
        raise ValueError("the radius shrinks below zero before the last turn")
    n = max(1, round(turns * points_per_turn))
    th = np.arange(n + 1) * (2.0 * math.pi / points_per_turn)
    frac = th / (2.0 * math.pi)
    r = radius_m + growth_per_turn_m * frac
    side = -1.0 if clockwise else 1.0
    dn = r * (1.0 - np.cos(th)) if thesis_form else -r * np.cos(th)
    de = side * r * np.sin(th)
    alt = start_alt_m + climb_per_turn_m * frac
    cn, ce = center_ne_m
    return tuple(
        (float(cn + a), float(ce + b), float(h)) for a, b, h in zip(dn, de, alt, strict=True)
    )


def thesis_helix(
    start_ne_m: PointNE,
    *,
    start_alt_m: float,
    turns: float,
    climb_per_turn_m: float,
    points_per_turn: int = 12,
    expanding: bool = False,
) -> tuple[Point3, ...]:
    """The thesis's helix (r = 3 m) or expanding helix (r = 3 + 0.2 t at 0.9 rad/s), from
    ``start_ne_m``: fly it at ω·r = 2.7 m/s to reproduce the thesis's timing."""
    return helix(
        start_ne_m,
        radius_m=THESIS_HELIX_RADIUS_M,
        turns=turns,
        start_alt_m=start_alt_m,
        climb_per_turn_m=climb_per_turn_m,
        points_per_turn=points_per_turn,
        growth_per_turn_m=THESIS_GROWTH_PER_TURN_M if expanding else 0.0,
        thesis_form=True,
    )


# --- perimeter tracking -----------------------------------------------------------------


def fire_polygon(detections_ne_m: Sequence[PointNE], buffer_m: float) -> Polygon:
    """The burning area from detection points: their convex hull grown by ``buffer_m``
    (a single detection or a line of them needs ``buffer_m`` > 0 to have an area)."""
    if not detections_ne_m:
        raise ValueError("no detection points")
    if buffer_m < 0.0:
        raise ValueError(f"buffer {buffer_m:g} m must be >= 0")
    hull = MultiPoint([(float(n), float(e)) for n, e in detections_ne_m]).convex_hull
    geom = hull.buffer(buffer_m, quad_segs=CIRCLE_QUAD_SEGS) if buffer_m > 0.0 else hull
    if not isinstance(geom, Polygon) or geom.area <= 0.0:
        raise ValueError("the detections span no area: give a buffer > 0")
    return geom


@dataclass(frozen=True)
class PerimeterOrbit:
    waypoints_ne_m: tuple[PointNE, ...]
    yaw_deg: tuple[float, ...]
    """Per waypoint, the bearing toward the nearest point of the fire (camera inward)."""
    fire: Polygon
    standoff_m: float
    centroid_ne_m: PointNE
    path_length_m: float


def perimeter_orbit(
    fire: Polygon,
    standoff_m: float,
    *,
    laps: int = 1,
    spacing_m: float = 10.0,
    clockwise: bool = True,
    start_ne_m: PointNE | None = None,
) -> PerimeterOrbit:
    """Laps along the fire's perimeter grown by ``standoff_m``, waypoints every ~spacing.

    Points lie on the buffered outline, so each is ``standoff_m`` from the fire (chords of
    the rounded corners cut inside by < 0.2 % of the stand-off). The orbit starts at the
    outline point nearest ``start_ne_m`` (the vehicle) and closes on its first point.
    """
    if not standoff_m > 0.0:
        raise ValueError(f"stand-off {standoff_m:g} m must be > 0")
    if laps < 1:
        raise ValueError(f"laps {laps} must be >= 1")
    if not spacing_m > 0.0:
        raise ValueError(f"waypoint spacing {spacing_m:g} m must be > 0")
    if fire.is_empty or fire.area <= 0.0:
        raise ValueError("the fire polygon has no area")
    grown = fire.buffer(standoff_m, quad_segs=CIRCLE_QUAD_SEGS)
    if not isinstance(grown, Polygon):  # separate fires: orbit them all
        grown = fire.convex_hull.buffer(standoff_m, quad_segs=CIRCLE_QUAD_SEGS)
    # orient(sign=+1) is counter-clockwise in (x = north, y = east): clockwise on a map
    ring = LineString(orient(grown, sign=1.0 if clockwise else -1.0).exterior.coords)
    length = ring.length
    n = max(8, math.ceil(length / spacing_m))
    s0 = ring.project(Point(start_ne_m)) if start_ne_m is not None else 0.0
    dist = (s0 + length * np.arange(n * laps + 1) / n) % length
    pts = shapely.line_interpolate_point(ring, dist)
    xy = shapely.get_coordinates(pts)
    wps = tuple((float(a), float(b)) for a, b in xy)
    near = shapely.get_coordinates(shapely.shortest_line(pts, fire)).reshape(-1, 2, 2)[:, 1]
    yaw = np.degrees(np.arctan2(near[:, 1] - xy[:, 1], near[:, 0] - xy[:, 0])) % 360.0
    c = fire.centroid
    return PerimeterOrbit(
        waypoints_ne_m=wps,
        yaw_deg=tuple(float(y) for y in yaw),
        fire=fire,
        standoff_m=standoff_m,
        centroid_ne_m=(float(c.x), float(c.y)),
        path_length_m=path_length_m(wps),
    )


# --- exclusion zones --------------------------------------------------------------------


def _enters(leg: LineString, geom: BaseGeometry) -> bool:
    return bool(leg.intersection(geom).length > _TOL_M)


def legs_entering(points: Sequence[Sequence[float]], zones: Sequence[Zone]) -> tuple[int, ...]:
    """Indices i of legs points[i] -> points[i+1] that pass through an exclusion zone."""
    excl = [z.geometry for z in zones if not z.inclusion]
    bad: list[int] = []
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        leg = LineString([(a[0], a[1]), (b[0], b[1])])
        inside_pt = leg.length < _TOL_M and any(g.contains(Point(a[0], a[1])) for g in excl)
        if inside_pt or any(_enters(leg, g) for g in excl):
            bad.append(i)
    return tuple(bad)


def avoid_exclusions(
    points: Sequence[Sequence[float]], zones: Sequence[Zone], margin_m: float
) -> tuple[tuple[tuple[float, ...], ...], tuple[int, ...]]:
    """Bend every leg that comes within margin/2 of an exclusion zone around the zone's
    outline grown by ``margin_m`` (the shorter way round).

    Returns (points, legs still blocked). Inserted points take the altitude of the point
    the leg starts from. The detours are the planner's shortest safe paths
    (autopilot/planner.plan_route, visibility graph over the grown zones).
    """
    if not margin_m > 0.0:
        raise ValueError(f"margin {margin_m:g} m must be > 0")
    from autopilot.navigation.planner import NoRouteError, plan_route

    pts = [tuple(float(v) for v in p) for p in points]
    if not any(not z.inclusion for z in zones) or len(pts) < 2:
        return tuple(pts), legs_entering(pts, zones)
    out: list[tuple[float, ...]] = [pts[0]]
    for p in pts[1:]:
        a = out[-1]
        try:
            route = plan_route((a[0], a[1]), (p[0], p[1]), zones, margin_m=margin_m)
        except NoRouteError:
            route = None  # reported below as a leg still blocked
        if route is not None:
            out.extend((n, e, *a[2:]) for n, e in route.points_ne[1:-1])
        out.append(p)
    return tuple(out), legs_entering(out, zones)


# --- mission items ----------------------------------------------------------------------


@dataclass(frozen=True)
class CameraPlan:
    """Camera triggering over the pattern: every ``distance_m`` (DO_SET_CAM_TRIGG_DIST
    206) or every ``interval_s`` (IMAGE_START_CAPTURE 2000 / IMAGE_STOP_CAPTURE 2001)."""

    distance_m: float = 0.0
    interval_s: float = 0.0


@dataclass(frozen=True)
class GimbalPlan:
    """Gimbal pitch set before the pattern: ``manager`` = DO_GIMBAL_MANAGER_PITCHYAW 1000,
    ``mount`` = DO_MOUNT_CONTROL 205 (older firmware)."""

    pitch_deg: float = -90.0
    kind: str = "manager"


def _item(
    cmd: int, frame: int, p: Sequence[float], x: int = 0, y: int = 0, z: float = 0.0
) -> MissionItem:
    return MissionItem(0, frame, cmd, 0, 1, p[0], p[1], p[2], p[3], x, y, z, MISSION_TYPE_MISSION)


def _latlon_e7(origin: GeoOrigin, n_m: float, e_m: float) -> tuple[int, int]:
    lat, lon, _ = origin.to_geodetic(n_m, e_m, 0.0)
    return round(lat * 1e7), round(lon * 1e7)


def renumber(items: Sequence[MissionItem]) -> tuple[MissionItem, ...]:
    """seq 0..n-1, the first item current, as the mission protocol expects."""
    return tuple(replace(it, seq=i, current=1 if i == 0 else 0) for i, it in enumerate(items))


def to_mission_items(
    points: Sequence[Sequence[float]],
    origin: GeoOrigin,
    altitude_m: float,
    speed_m_s: float,
    *,
    takeoff: bool = True,
    rtl: bool = True,
    camera: CameraPlan | None = None,
    gimbal: GimbalPlan | None = None,
    roi_ne_m: PointNE | None = None,
    yaw_deg: Sequence[float] | None = None,
    acceptance_m: float = 0.0,
    route: Route | None = None,
) -> tuple[MissionItem, ...]:
    """A mission flying ``points`` ((n, e) at ``altitude_m``, or (n, e, alt)) about home.

    Order: NAV_TAKEOFF at home, DO_CHANGE_SPEED, gimbal pitch, ROI, the first waypoint,
    camera start, the other waypoints, camera stop, ROI none, RETURN_TO_LAUNCH. Positions
    use frame 6 (GLOBAL_RELATIVE_ALT_INT), commands without a position frame 2 (MISSION),
    as QGC writes them. ``acceptance_m`` 0 leaves NAV_ACC_RAD in charge. ``route``, when
    given, gets the finished mission and returns it with blocked legs routed (the
    planner); the result is renumbered and must still validate. Raises ValueError when a
    generated item would be refused.
    """
    if not points:
        raise ValueError("no waypoints")
    if not altitude_m > 0.0:
        raise ValueError(f"altitude {altitude_m:g} m must be > 0")
    if not 0.0 < speed_m_s <= 50.0:
        raise ValueError(f"speed {speed_m_s:g} m/s must be in (0, 50]")
    if yaw_deg is not None and len(yaw_deg) != len(points):
        raise ValueError(f"{len(yaw_deg)} yaw values for {len(points)} waypoints")
    items: list[MissionItem] = []
    rel = FRAME_GLOBAL_RELATIVE_ALT_INT
    nan = math.nan
    first_alt = float(points[0][2]) if len(points[0]) > 2 else altitude_m
    if takeoff:
        hx, hy = _latlon_e7(origin, 0.0, 0.0)
        items.append(_item(NAV_TAKEOFF, rel, (0.0, 0.0, 0.0, nan), hx, hy, first_alt))
    items.append(_item(DO_CHANGE_SPEED, FRAME_MISSION, (1.0, speed_m_s, -1.0, 0.0)))
    if gimbal is not None:
        if gimbal.kind == "manager":
            items.append(
                _item(DO_GIMBAL_MANAGER_PITCHYAW, FRAME_MISSION, (gimbal.pitch_deg, 0.0, nan, nan))
            )
        elif gimbal.kind == "mount":
            items.append(
                _item(
                    DO_MOUNT_CONTROL,
                    FRAME_MISSION,
                    (gimbal.pitch_deg, 0.0, 0.0, 0.0),
                    z=float(MAV_MOUNT_MODE_MAVLINK_TARGETING),
                )
            )
        else:
            raise ValueError(f"gimbal kind {gimbal.kind!r} is neither 'manager' nor 'mount'")
    if roi_ne_m is not None:
        rx, ry = _latlon_e7(origin, *roi_ne_m)
        items.append(_item(DO_SET_ROI_LOCATION, rel, (0.0, 0.0, 0.0, 0.0), rx, ry, 0.0))
    for i, p in enumerate(points):
        x, y = _latlon_e7(origin, float(p[0]), float(p[1]))
        alt = float(p[2]) if len(p) > 2 else altitude_m
        yaw = float(yaw_deg[i]) if yaw_deg is not None else nan
        items.append(_item(NAV_WAYPOINT, rel, (0.0, acceptance_m, 0.0, yaw), x, y, alt))
        if i == 0 and camera is not None:
            items.append(_camera_start(camera))
    if camera is not None:
        stop = DO_SET_CAM_TRIGG_DIST if camera.distance_m > 0 else IMAGE_STOP_CAPTURE
        items.append(_item(stop, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0)))
    if roi_ne_m is not None:
        items.append(_item(DO_SET_ROI_NONE, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0)))
    if rtl:
        items.append(_item(NAV_RETURN_TO_LAUNCH, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0)))
    out = renumber(items)
    if route is not None:
        out = renumber(route(out))
    for it in out:
        r = validate_item(it)
        if r != ACCEPTED:
            raise ValueError(f"mission item {it.seq} (command {it.command}) refused: {r}")
    r, why = validate_plan(MISSION_TYPE_MISSION, out)
    if r != ACCEPTED:
        raise ValueError(why)
    return out


def _camera_start(camera: CameraPlan) -> MissionItem:
    if camera.distance_m > 0.0:
        return _item(DO_SET_CAM_TRIGG_DIST, FRAME_MISSION, (camera.distance_m, 0.0, 1.0, 0.0))
    if camera.interval_s > 0.0:
        return _item(IMAGE_START_CAPTURE, FRAME_MISSION, (0.0, camera.interval_s, 0.0, 0.0))
    raise ValueError("camera plan needs a trigger distance or an interval > 0")
