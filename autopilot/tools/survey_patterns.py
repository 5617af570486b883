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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Point, Polygon
from shapely.geometry.polygon import orient

from autopilot.navigation.zones import CIRCLE_QUAD_SEGS
from autopilot.tools.survey_exclusions import avoid_exclusions, legs_entering
from autopilot.tools.survey_geometry import (
    Point3,
    PointNE,
    footprint_width_m,
    line_spacing_m,
    path_length_m,
)
from autopilot.tools.survey_lawnmower import Lawnmower, lawnmower, min_width_bearing, swath_union
from autopilot.tools.survey_mission import (
    DO_GIMBAL_MANAGER_PITCHYAW,
    DO_SET_CAM_TRIGG_DIST,
    DO_SET_ROI_LOCATION,
    DO_SET_ROI_NONE,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    CameraPlan,
    GimbalPlan,
    Route,
    renumber,
    to_mission_items,
)

__all__ = [
    "DO_GIMBAL_MANAGER_PITCHYAW",
    "DO_SET_CAM_TRIGG_DIST",
    "DO_SET_ROI_LOCATION",
    "DO_SET_ROI_NONE",
    "NAV_TAKEOFF",
    "NAV_WAYPOINT",
    "THESIS_GROWTH_PER_TURN_M",
    "THESIS_HELIX_GROWTH_M_S",
    "THESIS_HELIX_RADIUS_M",
    "THESIS_HELIX_RATE_RAD_S",
    "CameraPlan",
    "GimbalPlan",
    "Lawnmower",
    "PerimeterOrbit",
    "Point3",
    "PointNE",
    "Route",
    "avoid_exclusions",
    "expanding_square",
    "fire_polygon",
    "footprint_width_m",
    "helix",
    "lawnmower",
    "legs_entering",
    "line_spacing_m",
    "min_width_bearing",
    "path_length_m",
    "perimeter_orbit",
    "renumber",
    "swath_union",
    "thesis_helix",
    "to_mission_items",
]
"""The survey API in one place: the search and tracking patterns live here; the geometry
(survey_geometry), the lawnmower (survey_lawnmower), the exclusion-zone detours
(survey_exclusions) and the mission items (survey_mission) are re-exported."""

THESIS_HELIX_RADIUS_M = 3.0
THESIS_HELIX_RATE_RAD_S = 0.9
THESIS_HELIX_GROWTH_M_S = 0.2
"""Expanding helix r(t) = 3 + 0.2 t (THESIS_MODEL.md, case 4.5; navigation/trajectory.py)."""
THESIS_GROWTH_PER_TURN_M = THESIS_HELIX_GROWTH_M_S * 2.0 * math.pi / THESIS_HELIX_RATE_RAD_S
"""0.2 m/s x (2π / 0.9) s per turn = 1.396 m per turn."""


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
