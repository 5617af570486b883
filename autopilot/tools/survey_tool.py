"""``hexsitl plan survey``: generate a survey / search / tracking mission as a QGC .plan.

Patterns come from autopilot/tools/survey_patterns.py; home and the no-fly zones come from the
scenario. The tool clips coverage areas by the zones (grown by --margin), bends transit
legs around them, writes the mission (and the zones as the plan's geofence), draws the
pattern, and prints the waypoints, path length, estimated flight time and planned
coverage. The mission always passes autopilot.navigation.mission_validation, the vehicle's own
upload checks.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import shapely
from shapely.geometry import LineString, Polygon
from shapely.geometry.base import BaseGeometry

from autopilot.lib.config_error import ConfigError
from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MissionItem
from autopilot.navigation.zones import (
    Zone,
    fence_items_from_zones,
    union_of_exclusions,
    zones_from_scenario,
)
from autopilot.params.registry import ParamStore
from autopilot.sitl.qgc_plan import save_plan
from autopilot.tools import survey_patterns as sp
from sim.world import Scenario, ScenarioError, default_scenario, load_scenario, resolve_scenario

PATTERNS = ("lawnmower", "expanding-square", "helix", "expanding-helix", "perimeter")
FRAME_MISSION = 2


# --- argument parsing -------------------------------------------------------------------


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = "Generate a survey, search or fire-tracking mission (QGC .plan)."
    p.add_argument("--pattern", required=True, choices=PATTERNS)
    area = p.add_argument_group("area (lawnmower; perimeter: the fire)")
    area.add_argument("--polygon", default=None, help="N,E;N,E;... metres about home")
    area.add_argument("--polygon-latlon", default=None, help="LAT,LON;LAT,LON;... degrees")
    area.add_argument(
        "--area-from-scenario",
        default=None,
        metavar="NAME",
        help="a named polygon of the scenario (fuel area, GPS-degraded area or obstacle)",
    )
    area.add_argument("--detections", default=None, help="perimeter: fire detections N,E;...")
    area.add_argument("--fire-buffer", type=float, default=5.0, help="m around the detections")
    p.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="world (home, no-fly zones): a shipped scenario's name (open_field, urban, "
        "fire_survey) or a TOML file (default: open_field)",
    )
    p.add_argument(
        "--no-zones",
        action="store_true",
        help="ignore the scenario's no-fly zones (plan over open ground)",
    )
    p.add_argument("--home", default=None, help="LAT,LON,ALT_M (default: the scenario's)")
    p.add_argument("--alt", type=float, default=30.0, help="altitude above home, m")
    p.add_argument("--speed", type=float, default=5.0, help="cruise speed, m/s")
    p.add_argument("--overlap", type=float, default=0.2, help="side overlap fraction [0, 1)")
    p.add_argument("--hfov-deg", type=float, default=45.0, help="camera cross-track FOV")
    p.add_argument("--vfov-deg", type=float, default=36.0, help="camera along-track FOV")
    p.add_argument(
        "--front-overlap", type=float, default=0.5, help="along-track overlap (trigger distance)"
    )
    p.add_argument(
        "--heading-deg",
        type=float,
        default=None,
        help="lawnmower line / first search leg bearing (default: fewest lines)",
    )
    p.add_argument("--turnaround", type=float, default=0.0, help="line extension, m")
    p.add_argument("--margin", type=float, default=10.0, help="clearance from no-fly zones, m")
    p.add_argument("--spacing", type=float, default=None, help="expanding square track spacing")
    p.add_argument("--legs", type=int, default=12, help="expanding square legs")
    p.add_argument("--center", default=None, help="N,E datum / helix centre (default: home)")
    p.add_argument("--radius", type=float, default=sp.THESIS_HELIX_RADIUS_M, help="helix r0, m")
    p.add_argument("--turns", type=float, default=3.0, help="helix turns")
    p.add_argument("--climb", type=float, default=2.0, help="helix climb per turn, m")
    p.add_argument(
        "--growth",
        type=float,
        default=None,
        help="radius growth per turn, m (expanding-helix default: the thesis's "
        f"{sp.THESIS_GROWTH_PER_TURN_M:.3f})",
    )
    p.add_argument("--points-per-turn", type=int, default=12, help="helix waypoints per turn")
    p.add_argument(
        "--thesis-form",
        action="store_true",
        help="helix loops through --center (x = r(1 - cos), y = r sin) instead of around it",
    )
    p.add_argument("--standoff", type=float, default=30.0, help="perimeter stand-off, m")
    p.add_argument("--laps", type=int, default=1, help="perimeter laps")
    p.add_argument("--waypoint-spacing", type=float, default=10.0, help="perimeter, m")
    p.add_argument(
        "--turn",
        choices=("left", "right"),
        default=None,
        help="turn direction (default: right for the square and the perimeter, "
        "left for the helix, as in the thesis)",
    )
    p.add_argument(
        "--pointing",
        choices=("yaw", "roi"),
        default="yaw",
        help="perimeter camera: yaw toward the fire, or ROI at its centroid",
    )
    p.add_argument("--camera", choices=("distance", "interval", "none"), default="distance")
    p.add_argument("--interval", type=float, default=2.0, help="camera interval, s")
    p.add_argument("--gimbal", choices=("manager", "mount", "none"), default="manager")
    p.add_argument("--no-fence", action="store_true", help="leave the zones out of the .plan")
    p.add_argument("--out", type=Path, default=None, help="write the mission as a QGC .plan")
    p.add_argument("--image", type=Path, default=None, help="draw the pattern (PNG)")
    p.add_argument(
        "--json",
        action="store_true",
        help="print the summary as one JSON object (for scripts) instead of the table",
    )


def parse_pairs(text: str, flag: str) -> list[tuple[float, float]]:
    """``"A,B;A,B;..."`` -> [(A, B), ...]; ConfigError naming ``flag`` otherwise."""
    out: list[tuple[float, float]] = []
    for part in text.replace(" ", "").strip(";").split(";"):
        vals = part.split(",")
        if len(vals) != 2:
            raise ConfigError(f"{flag}: {part!r} is not a pair 'A,B'")
        try:
            a, b = float(vals[0]), float(vals[1])
        except ValueError:
            raise ConfigError(f"{flag}: {part!r} is not two numbers") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ConfigError(f"{flag}: {part!r} is not finite")
        out.append((a, b))
    return out


def area_polygon(pts: Sequence[tuple[float, float]], flag: str) -> Polygon:
    """A simple polygon with an area from its corners; ConfigError naming ``flag``."""
    if len(pts) < 3:
        raise ConfigError(f"{flag}: an area needs at least 3 corners, got {len(pts)}")
    poly = Polygon(pts)
    if not poly.is_valid or poly.area <= 0.0:
        raise ConfigError(f"{flag}: the area is self-intersecting or has no extent")
    return poly


def _scenario(args: argparse.Namespace) -> Scenario:
    if args.scenario is None:
        return default_scenario()
    try:
        if not resolve_scenario(args.scenario).is_file():
            raise ConfigError(f"--scenario: no such file {args.scenario}")
        return load_scenario(args.scenario)
    except ScenarioError as exc:
        raise ConfigError(f"--scenario: {exc}") from None


def _home(args: argparse.Namespace, scenario: Scenario) -> GeoOrigin:
    if args.home is None:
        return scenario.home
    vals = args.home.split(",")
    try:
        lat, lon, alt = (float(v) for v in vals)
    except ValueError:
        raise ConfigError(f"--home: expected LAT,LON,ALT_M, got {args.home!r}") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ConfigError(f"--home: {args.home!r} out of range")
    return GeoOrigin(lat, lon, alt)


def scenario_area(scenario: Scenario, name: str) -> Polygon:
    """A named polygon of the scenario: a fuel area (when the scenario has them), a
    GPS-degraded area or an obstacle footprint."""
    fire = getattr(scenario, "fire", None)
    fuels = tuple(getattr(fire, "fuels", ())) if fire is not None else ()
    groups = [fuels, scenario.degraded_areas, scenario.obstacles]
    names: list[str] = []
    for group in groups:
        for obj in group:
            poly = getattr(obj, "polygon_ne_m", None)
            if poly is None:
                continue
            names.append(str(obj.name))
            if obj.name == name:
                return Polygon(poly)
    raise ConfigError(f"--area-from-scenario: no area {name!r} (have: {', '.join(names)})")


def _area(args: argparse.Namespace, scenario: Scenario, home: GeoOrigin) -> Polygon | None:
    given = [
        f
        for f in ("polygon", "polygon_latlon", "area_from_scenario")
        if getattr(args, f) is not None
    ]
    if len(given) > 1:
        flags = ", ".join("--" + g.replace("_", "-") for g in given)
        raise ConfigError(f"--polygon: give one of {flags}")
    if args.polygon is not None:
        return area_polygon(parse_pairs(args.polygon, "--polygon"), "--polygon")
    if args.polygon_latlon is not None:
        ll = parse_pairs(args.polygon_latlon, "--polygon-latlon")
        if any(not (-90 <= a <= 90 and -180 <= b <= 180) for a, b in ll):
            raise ConfigError("--polygon-latlon: latitude/longitude out of range")
        ne = [home.to_ned(a, b, home.alt_m)[:2] for a, b in ll]
        return area_polygon(ne, "--polygon-latlon")
    if args.area_from_scenario is not None:
        return scenario_area(scenario, args.area_from_scenario)
    return None


def _check_ranges(args: argparse.Namespace) -> None:
    checks = [
        ("--alt", args.alt, 0.0 < args.alt <= 1000.0, "in (0, 1000] m"),
        ("--speed", args.speed, 0.0 < args.speed <= 50.0, "in (0, 50] m/s"),
        ("--overlap", args.overlap, 0.0 <= args.overlap < 1.0, "in [0, 1)"),
        ("--front-overlap", args.front_overlap, 0.0 <= args.front_overlap < 1.0, "in [0, 1)"),
        ("--hfov-deg", args.hfov_deg, 0.0 < args.hfov_deg < 180.0, "in (0, 180)"),
        ("--vfov-deg", args.vfov_deg, 0.0 < args.vfov_deg < 180.0, "in (0, 180)"),
        ("--turnaround", args.turnaround, 0.0 <= args.turnaround <= 500.0, "in [0, 500] m"),
        ("--margin", args.margin, 0.0 < args.margin <= 1000.0, "in (0, 1000] m"),
        ("--legs", args.legs, 1 <= args.legs <= 200, "in 1..200"),
        ("--radius", args.radius, 0.0 < args.radius <= 1000.0, "in (0, 1000] m"),
        ("--turns", args.turns, 0.0 < args.turns <= 100.0, "in (0, 100]"),
        ("--points-per-turn", args.points_per_turn, 3 <= args.points_per_turn <= 360, "in 3..360"),
        ("--standoff", args.standoff, 0.0 < args.standoff <= 1000.0, "in (0, 1000] m"),
        ("--laps", args.laps, 1 <= args.laps <= 50, "in 1..50"),
        (
            "--waypoint-spacing",
            args.waypoint_spacing,
            1.0 <= args.waypoint_spacing <= 1000.0,
            "in [1, 1000] m",
        ),
        ("--interval", args.interval, 0.0 < args.interval <= 3600.0, "in (0, 3600] s"),
        ("--fire-buffer", args.fire_buffer, 0.0 <= args.fire_buffer <= 1000.0, "in [0, 1000] m"),
    ]
    for flag, value, ok, what in checks:
        if not (ok and math.isfinite(value)):
            raise ConfigError(f"{flag}: {value:g} must be {what}")
    if args.spacing is not None and not 0.0 < args.spacing <= 1000.0:
        raise ConfigError(f"--spacing: {args.spacing:g} must be in (0, 1000] m")
    if args.climb is not None and not abs(args.climb) <= 100.0:
        raise ConfigError(f"--climb: {args.climb:g} must be within ±100 m per turn")
    if args.growth is not None and not abs(args.growth) <= 100.0:
        raise ConfigError(f"--growth: {args.growth:g} must be within ±100 m per turn")


# --- planning ---------------------------------------------------------------------------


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
    _check_ranges(args)
    scenario = _scenario(args)
    home = _home(args, scenario)
    zones = () if args.no_zones else zones_from_scenario(scenario)
    polygon = _area(args, scenario, home)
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


# --- output -----------------------------------------------------------------------------


def _num(v: float) -> float | None:
    return None if math.isnan(v) else float(v)


def write_plan(path: Path, plan: SurveyPlan, *, fence: bool = True) -> None:
    home = plan.home
    fence_items = fence_items_from_zones(plan.zones if fence else (), home)
    try:
        save_plan(Path(path), tuple(plan.items), (home.lat_deg, home.lon_deg, home.alt_m),
                  fence_items, cruise_speed_m_s=plan.speed_m_s)  # fmt: skip
    except OSError as exc:
        raise ConfigError(f"--out: {exc}") from None


def summary_lines(plan: SurveyPlan) -> list[str]:
    lines = [
        f"pattern {plan.pattern}: {len(plan.mission_ne)} waypoints, {len(plan.items)} mission items"
    ]
    lines.append(" #        N m       E m   alt m      lat deg       lon deg")
    for i, p in enumerate(plan.mission_ne):
        alt = p[2] if len(p) > 2 else plan.altitude_m
        lat, lon, _ = plan.home.to_geodetic(p[0], p[1], 0.0)
        lines.append(f"{i:2d} {p[0]:9.1f} {p[1]:9.1f} {alt:7.1f} {lat:12.7f} {lon:13.7f}")
    lines.append(f"path length {plan.path_length_m:.0f} m (home -> pattern -> home)")
    m, s = divmod(plan.flight_time_s, 60.0)
    lines.append(f"estimated flight time {int(m)} min {s:02.0f} s at {plan.speed_m_s:g} m/s")
    lines.append(f"swath {plan.swath_width_m:.2f} m at {plan.altitude_m:g} m")
    if plan.coverage_fraction is not None:
        lines.append(f"planned coverage {100.0 * plan.coverage_fraction:.1f} % of the area")
    lines.extend(plan.notes)
    return lines


def summary_json(plan: SurveyPlan) -> dict[str, Any]:
    """The summary for a script (gcs_scripts/survey_plan.py reads it), SI units, null where
    the pattern has no such figure: a ground station parses this, not the table."""
    return {
        "pattern": plan.pattern,
        "home": [plan.home.lat_deg, plan.home.lon_deg, plan.home.alt_m],
        "waypoints": len(plan.mission_ne),
        "items": len(plan.items),
        "altitude_m": plan.altitude_m,
        "speed_m_s": plan.speed_m_s,
        "swath_width_m": plan.swath_width_m,
        "lines": plan.lines,
        "line_spacing_m": plan.line_spacing_m,
        "path_length_m": plan.path_length_m,
        "flight_time_s": plan.flight_time_s,
        "coverage_fraction": plan.coverage_fraction,
        "blocked_legs": list(plan.blocked_legs),
        "notes": list(plan.notes),
    }


def run(args: argparse.Namespace) -> int:
    plan = plan_survey(args)
    if args.out is not None:
        write_plan(args.out, plan, fence=not args.no_fence)
    if args.image is not None:
        write_pattern_png(plan, args.image)
    if args.json:
        sys.stdout.write(json.dumps(summary_json(plan)) + "\n")
        return 0
    out = summary_lines(plan)
    if args.out is not None:
        out.append(f"wrote {args.out}")
    if args.image is not None:
        out.append(f"wrote {args.image}")
    sys.stdout.write("\n".join(out) + "\n")
    return 0


# --- figure -----------------------------------------------------------------------------

_TITLES = {
    "lawnmower": "Lawnmower coverage",
    "expanding-square": "Expanding square search",
    "helix": "Helix",
    "expanding-helix": "Expanding helix",
    "perimeter": "Perimeter tracking",
}


def _patch(ax: Any, geom: BaseGeometry, **kw: Any) -> None:
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    for g in getattr(geom, "geoms", [geom]):
        if not isinstance(g, Polygon) or g.is_empty:
            continue
        verts: list[tuple[float, float]] = []
        codes: list[int] = []
        for ring in (g.exterior, *g.interiors):
            xy = [(e, n) for n, e in ring.coords]  # map view: x = east, y = north
            verts.extend(xy)
            mid = [int(MplPath.LINETO)] * (len(xy) - 2)
            codes.extend([int(MplPath.MOVETO), *mid, int(MplPath.CLOSEPOLY)])
        ax.add_patch(PathPatch(MplPath(verts, codes), **kw))


def write_pattern_png(plan: SurveyPlan, path: Path, *, dpi: int = 110) -> None:
    """The pattern over its area, the swaths shaded, the no-fly zones and their margin."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    three_d = any(len(p) > 2 for p in plan.mission_ne)
    fig = plt.figure(figsize=(12.0 if three_d else 7.5, 6.6), layout="constrained")
    ax = fig.add_subplot(1, 2, 1) if three_d else fig.add_subplot()
    route = [(0.0, 0.0), *[(p[0], p[1]) for p in plan.mission_ne], (0.0, 0.0)]
    swaths = plan.swaths
    if swaths is None and plan.pattern != "perimeter":
        swaths = LineString([(p[0], p[1]) for p in plan.pattern_ne]).buffer(
            0.5 * plan.swath_width_m, cap_style="flat"
        )
    handles: list[Any] = []
    if plan.requested_area is not None:
        _patch(ax, plan.requested_area, facecolor="none", edgecolor="k", lw=1.2, ls="--")
        handles.append(Line2D([], [], color="k", ls="--", label="requested area"))
    if plan.area is not None:
        _patch(ax, plan.area, facecolor="#e8e8e8", edgecolor="none")
        handles.append(Patch(facecolor="#e8e8e8", label="area covered"))
    if swaths is not None:
        _patch(ax, swaths, facecolor="tab:blue", alpha=0.18, edgecolor="none")
        handles.append(
            Patch(
                facecolor="tab:blue", alpha=0.18, label=f"camera swath ({plan.swath_width_m:.1f} m)"
            )
        )
    if plan.fire is not None:
        _patch(ax, plan.fire, facecolor="tab:orange", alpha=0.6, edgecolor="tab:red")
        handles.append(Patch(facecolor="tab:orange", alpha=0.6, label="fire"))
    excl = [z for z in plan.zones if not z.inclusion]
    bbox = shapely.box(*LineString(route).buffer(plan.swath_width_m + 20.0).bounds)
    near = [z for z in excl if z.geometry.buffer(plan.margin_m).intersects(bbox)]
    if near:
        _patch(
            ax,
            union_of_exclusions(near, plan.margin_m),
            facecolor="none",
            edgecolor="tab:red",
            ls=":",
            lw=1.0,
        )
        for z in near:
            _patch(ax, z.geometry, facecolor="tab:red", alpha=0.25, edgecolor="tab:red", hatch="//")
        handles.append(Patch(facecolor="tab:red", alpha=0.25, hatch="//", label="no-fly zone"))
        handles.append(
            Line2D([], [], color="tab:red", ls=":", label=f"+{plan.margin_m:g} m margin")
        )
    e = [p[1] for p in route]
    n = [p[0] for p in route]
    ax.plot(e[:2], n[:2], color="0.45", ls="--", lw=1.0)
    ax.plot(e[-2:], n[-2:], color="0.45", ls="--", lw=1.0)
    handles.append(Line2D([], [], color="0.45", ls="--", label="transit / RTL"))
    if three_d:
        alts = [p[2] for p in plan.mission_ne]
        ax.plot(e[1:-1], n[1:-1], color="0.3", lw=0.8, zorder=3)
        sc = ax.scatter(e[1:-1], n[1:-1], c=alts, cmap="viridis", s=18, zorder=4)
        ax3 = fig.add_subplot(1, 2, 2, projection="3d")
        ax3.plot(e[1:-1], n[1:-1], alts, color="0.3", lw=0.8)
        ax3.scatter(e[1:-1], n[1:-1], alts, c=alts, cmap="viridis", s=14)
        ax3.set_xlabel("east (m)")
        ax3.set_ylabel("north (m)")
        ax3.set_zlabel("altitude (m)")
        ax3.set_title("3-D view", fontsize=10)
        fig.colorbar(sc, ax=ax3, label="altitude above home (m)", shrink=0.6, pad=0.1)
    else:
        ax.plot(e[1:-1], n[1:-1], color="tab:blue", lw=1.4, marker=".", ms=4, zorder=3)
    handles.append(
        Line2D([], [], color="tab:blue" if not three_d else "0.3", lw=1.4, label="mission path")
    )
    step = max(1, (len(route) - 2) // 12)
    for i in range(1, len(route) - 2, step):
        (n0, e0), (n1, e1) = route[i], route[i + 1]
        if math.hypot(n1 - n0, e1 - e0) > 1e-6:
            ax.annotate(
                "",
                xy=(0.5 * (e0 + e1) + 0.05 * (e1 - e0), 0.5 * (n0 + n1) + 0.05 * (n1 - n0)),
                xytext=(0.5 * (e0 + e1), 0.5 * (n0 + n1)),
                arrowprops={"arrowstyle": "-|>", "color": "tab:blue", "lw": 1.2},
                zorder=5,
            )
    ax.plot(route[1][1], route[1][0], "^", color="tab:green", ms=9, zorder=6)
    ax.plot(route[-2][1], route[-2][0], "s", color="tab:red", ms=7, zorder=6)
    ax.plot(0.0, 0.0, "kP", ms=10, zorder=6)
    handles += [
        Line2D([], [], marker="^", color="tab:green", ls="", label="first waypoint"),
        Line2D([], [], marker="s", color="tab:red", ls="", label="last waypoint"),
        Line2D([], [], marker="P", color="k", ls="", label="home"),
    ]
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east of home (m)")
    ax.set_ylabel("north of home (m)")
    ax.grid(alpha=0.3)
    m, s = divmod(plan.flight_time_s, 60.0)
    cov = (
        f", coverage {100 * plan.coverage_fraction:.1f} %"
        if plan.coverage_fraction is not None
        else ""
    )
    ax.set_title(
        f"{_TITLES[plan.pattern]} at {plan.altitude_m:g} m: {len(plan.mission_ne)} "
        f"waypoints, {plan.path_length_m:.0f} m, ~{int(m)} min {s:02.0f} s{cov}",
        fontsize=10,
    )
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=4,
        fontsize=8,
        frameon=False,
    )
    try:
        fig.savefig(str(path), dpi=dpi)
    except OSError as exc:
        raise ConfigError(f"--image: {exc}") from None
    finally:
        plt.close(fig)
