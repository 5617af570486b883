"""Survey legs against the fence's exclusion zones: which legs enter one, and bending them
around it (the planner's shortest safe path, autopilot/navigation/planner.py)."""

from __future__ import annotations

from collections.abc import Sequence

from shapely.geometry import LineString, Point
from shapely.geometry.base import BaseGeometry

from autopilot.navigation.zones import Zone
from autopilot.tools.survey_geometry import TOL_M


def _enters(leg: LineString, geom: BaseGeometry) -> bool:
    return bool(leg.intersection(geom).length > TOL_M)


def legs_entering(points: Sequence[Sequence[float]], zones: Sequence[Zone]) -> tuple[int, ...]:
    """Indices i of legs points[i] -> points[i+1] that pass through an exclusion zone."""
    excl = [z.geometry for z in zones if not z.inclusion]
    bad: list[int] = []
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        leg = LineString([(a[0], a[1]), (b[0], b[1])])
        inside_pt = leg.length < TOL_M and any(g.contains(Point(a[0], a[1])) for g in excl)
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
