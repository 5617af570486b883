"""``hexsitl plan survey``'s planning: the pattern the arguments ask for, routed around the
no-fly zones from home and back, as a mission the vehicle accepts, with its path length,
flight time and coverage (:class:`SurveyPlan`)."""

from __future__ import annotations

import argparse
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from autopilot.lib.config_error import ConfigError
from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.zones import Zone, zones_from_scenario
from autopilot.params.registry import ParamStore
from autopilot.tools import survey_patterns as sp
from autopilot.tools.survey_args import (
    area_from_args,
    check_ranges,
    home_from_args,
    parse_pairs,
    scenario_from_args,
)


@dataclass(frozen=True)
class SurveyPlan:
    """Everything the tool prints, writes and draws."""

    pattern: str
    home: GeoOrigin
    zones: tuple[Zone, ...]
    margin_m: float
    pattern_ne: tuple[tuple[float, ...], ...]
    """The pattern's own points (n, e[, alt])."""
    mission_ne: tuple[tuple[float, ...], ...]
    """What the mission flies after take-off: pattern plus zone detours."""
    items: tuple[MissionItem, ...]
    altitude_m: float
    speed_m_s: float
    swath_width_m: float
    path_length_m: float
    """Home -> pattern -> home, horizontal, detours included."""
    flight_time_s: float
    blocked_legs: tuple[int, ...]
    area: BaseGeometry | None = None
    requested_area: Polygon | None = None
    coverage_fraction: float | None = None
    swaths: BaseGeometry | None = None
    fire: Polygon | None = None
    lines: int | None = None
    """Lawnmower: the number of survey lines, ``line_spacing_m`` apart."""
    line_spacing_m: float | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)


def _camera(args: argparse.Namespace, alt_m: float) -> sp.CameraPlan | None:
    if args.camera == "none":
        return None
    if args.camera == "interval":
        return sp.CameraPlan(interval_s=args.interval)
    along = sp.footprint_width_m(alt_m, math.radians(args.vfov_deg))
    return sp.CameraPlan(distance_m=round(along * (1.0 - args.front_overlap), 2))


def flight_time_s(
    points: Sequence[Sequence[float]],
    alt_m: float,
    speed_m_s: float,
    climb_m_s: float,
    descent_m_s: float,
    *,
    takeoff_m_s: float | None = None,
    rtl_alt_m: float = 0.0,
) -> float:
    """Flight time from take-off to touch-down for ``points`` = home, pattern..., home.

    Take-off climb at ``takeoff_m_s``, every leg at cruise speed (or the climb / descent
    rate when that is slower), then RTL: climb to ``rtl_alt_m`` if below it, the way home,
    and the descent. Accelerations and turns are not counted (add ~10 %).
    """
    t = alt_m / (takeoff_m_s or climb_m_s)
    for a, b in itertools.pairwise(points[:-1]):
        t += _leg_s(a, b, alt_m, speed_m_s, climb_m_s, descent_m_s)
    last = points[-2] if len(points) > 1 else points[-1]
    last_alt = last[2] if len(last) > 2 else alt_m
    cruise_alt = max(last_alt, rtl_alt_m)
    t += (cruise_alt - last_alt) / climb_m_s
    t += math.hypot(points[-1][0] - last[0], points[-1][1] - last[1]) / speed_m_s
    return t + cruise_alt / descent_m_s


def _leg_s(
    a: Sequence[float], b: Sequence[float], alt_m: float, v: float, up: float, down: float
) -> float:
    h = math.hypot(b[0] - a[0], b[1] - a[1]) / v
    dz = (b[2] if len(b) > 2 else alt_m) - (a[2] if len(a) > 2 else alt_m)
    return max(h, dz / up if dz > 0 else -dz / down)


def plan_survey(args: argparse.Namespace) -> SurveyPlan:
    """Build the pattern and mission the arguments describe (raises ConfigError)."""
    check_ranges(args)
    scenario = scenario_from_args(args)
    home = home_from_args(args, scenario)
    zones = () if args.no_zones else zones_from_scenario(scenario)
    polygon = area_from_args(args, scenario, home)
    alt, speed = args.alt, args.speed
    swath = sp.footprint_width_m(alt, math.radians(args.hfov_deg))
    center = parse_pairs(args.center, "--center")[0] if args.center else None
    heading = math.radians(args.heading_deg) if args.heading_deg is not None else None
    notes: list[str] = []
    extra: dict[str, Any] = {}
    yaw: tuple[float, ...] | None = None
    roi = None
    gimbal = None if args.gimbal == "none" else sp.GimbalPlan(-90.0, args.gimbal)
    acceptance = 0.0
    pat = args.pattern
    try:
        if pat == "lawnmower":
            if polygon is None:
                raise ConfigError(
                    "--polygon: lawnmower needs an area (--polygon, "
                    "--polygon-latlon or --area-from-scenario)"
                )
            lm = sp.lawnmower(
                polygon,
                swath,
                args.overlap,
                bearing_rad=heading,
                zones=zones,
                margin_m=args.margin,
                turnaround_m=args.turnaround,
            )
            pts: tuple[tuple[float, ...], ...] = lm.waypoints_ne_m
            extra = {
                "area": lm.area,
                "requested_area": polygon,
                "swaths": lm.swaths(),
                "coverage_fraction": lm.coverage_fraction,
                "lines": len(lm.lines_ne_m),
                "line_spacing_m": lm.line_spacing_m,
            }
            notes.append(
                f"{len(lm.lines_ne_m)} lines {lm.line_spacing_m:.2f} m apart, bearing "
                f"{math.degrees(lm.sweep_bearing_rad):.1f}°"
            )
        elif pat == "expanding-square":
            spacing = (
                args.spacing if args.spacing is not None else sp.line_spacing_m(swath, args.overlap)
            )
            datum = center if center is not None else _centroid(polygon)
            pts = sp.expanding_square(
                datum,
                spacing,
                args.legs,
                first_bearing_rad=heading or 0.0,
                clockwise=args.turn != "left",
            )
            notes.append(f"track spacing {spacing:.2f} m, {args.legs} legs")
        elif pat in ("helix", "expanding-helix"):
            growth = args.growth
            if growth is None:
                growth = sp.THESIS_GROWTH_PER_TURN_M if pat == "expanding-helix" else 0.0
            pts = sp.helix(
                center if center is not None else _centroid(polygon),
                radius_m=args.radius,
                turns=args.turns,
                start_alt_m=alt,
                climb_per_turn_m=args.climb,
                points_per_turn=args.points_per_turn,
                growth_per_turn_m=growth,
                clockwise=args.turn == "right",
                thesis_form=args.thesis_form,
            )
            chord = 2.0 * args.radius * math.sin(math.pi / args.points_per_turn)
            acceptance = round(min(2.0, 0.4 * chord), 2)
            notes.append(
                f"r0 {args.radius:g} m, growth {growth:.3f} m/turn, climb "
                f"{args.climb:g} m/turn, {args.points_per_turn} points/turn"
            )
        else:
            fire = _fire(args, polygon)
            orbit = sp.perimeter_orbit(
                fire,
                args.standoff,
                laps=args.laps,
                spacing_m=args.waypoint_spacing,
                clockwise=args.turn != "left",
                start_ne_m=(0.0, 0.0),
            )
            pts = orbit.waypoints_ne_m
            extra = {"fire": fire}
            pitch = -math.degrees(math.atan2(alt, args.standoff))
            if args.pointing == "roi":
                roi = orbit.centroid_ne_m
            else:
                yaw = orbit.yaw_deg
            gimbal = None if args.gimbal == "none" else sp.GimbalPlan(round(pitch, 1), args.gimbal)
            notes.append(
                f"stand-off {args.standoff:g} m, {args.laps} lap(s), camera pitch "
                f"{pitch:.1f}° {'at the centroid (ROI)' if roi else 'toward the edge'}"
            )
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"--pattern {pat}: {exc}") from None
    mission_pts, yaw_full = _route_home_pattern_home(pts, yaw, zones, args.margin)
    blocked = sp.legs_entering([(0.0, 0.0, alt), *mission_pts, (0.0, 0.0, alt)], zones)
    if blocked:
        notes.append(f"WARNING: {len(blocked)} leg(s) still cross a no-fly zone")
    items = sp.to_mission_items(
        mission_pts,
        home,
        alt,
        speed,
        camera=_camera(args, alt),
        gimbal=gimbal,
        roi_ne_m=roi,
        yaw_deg=yaw_full,
        acceptance_m=acceptance,
        route=None,
    )
    from autopilot.params.registry import default_store

    store = default_store()
    items = _vehicle_accepts(items, home, zones, store, args.margin)
    full = [(0.0, 0.0, alt), *mission_pts, (0.0, 0.0, alt)]
    t = flight_time_s(
        full,
        alt,
        speed,
        store.get("MPC_Z_VEL_MAX_UP"),
        store.get("MPC_Z_VEL_MAX_DN"),
        takeoff_m_s=store.get("MPC_TKO_SPEED"),
        rtl_alt_m=store.get("RTL_RETURN_ALT"),
    )
    return SurveyPlan(
        pattern=pat,
        home=home,
        zones=zones,
        margin_m=args.margin,
        pattern_ne=tuple(tuple(p) for p in pts),
        mission_ne=mission_pts,
        items=items,
        altitude_m=alt,
        speed_m_s=speed,
        swath_width_m=swath,
        path_length_m=sp.path_length_m(full),
        flight_time_s=t,
        blocked_legs=blocked,
        notes=tuple(notes),
        **extra,
    )


def _vehicle_accepts(
    items: tuple[MissionItem, ...],
    home: GeoOrigin,
    zones: Sequence[Zone],
    store: ParamStore,
    margin_m: float,
) -> tuple[MissionItem, ...]:
    """The mission as the vehicle's own upload check sees it (navigation/fence_check.py: each
    leg grown by its acceptance radius): a leg the pattern's detours left too close to a
    zone is routed by the planner (reroute_mission); if even that is refused, the tool
    says so instead of writing a plan the vehicle would refuse."""
    from autopilot.navigation.fence_check import check_mission
    from autopilot.navigation.planner import NoRouteError, reroute_mission

    zones_t = tuple(zones)
    fc = check_mission(items, zones_t, home, (0.0, 0.0), store)
    if fc.accepted:
        return items
    try:
        routed = reroute_mission(items, zones_t, home, margin_m=0.5 * margin_m)
    except NoRouteError as exc:
        raise ConfigError(f"--margin: {fc.text}; no detour: {exc}") from None
    again = check_mission(routed, zones_t, home, (0.0, 0.0), store)
    if not again.accepted:
        raise ConfigError(f"--margin: {again.text}")
    return routed


def _centroid(polygon: Polygon | None) -> tuple[float, float]:
    if polygon is None:
        return (0.0, 0.0)
    c = polygon.centroid
    return (float(c.x), float(c.y))


def _fire(args: argparse.Namespace, polygon: Polygon | None) -> Polygon:
    if args.detections is not None:
        if polygon is not None:
            raise ConfigError("--detections: give either detections or a fire polygon")
        try:
            pts = parse_pairs(args.detections, "--detections")
            return sp.fire_polygon(pts, args.fire_buffer)
        except ValueError as exc:
            raise ConfigError(f"--detections: {exc}") from None
    if polygon is None:
        raise ConfigError("--polygon: perimeter needs the fire (--polygon or --detections)")
    return polygon


def _route_home_pattern_home(
    pts: Sequence[Sequence[float]],
    yaw: Sequence[float] | None,
    zones: Sequence[Zone],
    margin_m: float,
) -> tuple[tuple[tuple[float, ...], ...], tuple[float, ...] | None]:
    """Bend the legs home -> pattern -> home around the zones. A detour on the way back
    stays in the mission, ending over home, so RTL's straight return cannot cross a zone.
    Inserted points get the yaw NaN (face the direction of travel)."""
    first_alt = pts[0][2] if len(pts[0]) > 2 else None
    home = (0.0, 0.0) if first_alt is None else (0.0, 0.0, first_alt)
    tagged = [(*home, -1.0), *[(*p, float(i)) for i, p in enumerate(pts)], (*home, -2.0)]
    dim = len(home)
    routed, _ = sp.avoid_exclusions([t[:dim] for t in tagged], zones, margin_m)
    # map routed points back to pattern indices by identity of coordinates
    index = {tuple(float(v) for v in t[:dim]): int(t[dim]) for t in tagged[1:-1]}
    body = list(routed[1:-1])
    if len(routed) > len(tagged) and routed[-2] != tuple(float(v) for v in pts[-1]):
        body.append(routed[-1])  # the way home was bent: end over home, then RTL
    yaw_out = None
    if yaw is not None:
        yaw_out = tuple(yaw[index[p]] if p in index else math.nan for p in body)
    return tuple(body), yaw_out
