"""``hexsitl plan survey``'s arguments: the options, and their reading into a scenario, a
home, an area and checked ranges (every error a ConfigError naming the option)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

from shapely.geometry import Polygon

from autopilot.lib.config_error import ConfigError
from autopilot.lib.geodesy import GeoOrigin
from autopilot.tools import survey_patterns as sp
from sim.world import Scenario, ScenarioError, default_scenario, load_scenario, resolve_scenario

PATTERNS = ("lawnmower", "expanding-square", "helix", "expanding-helix", "perimeter")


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


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """--scenario loaded (the default scenario without it)."""
    if args.scenario is None:
        return default_scenario()
    try:
        if not resolve_scenario(args.scenario).is_file():
            raise ConfigError(f"--scenario: no such file {args.scenario}")
        return load_scenario(args.scenario)
    except ScenarioError as exc:
        raise ConfigError(f"--scenario: {exc}") from None


def home_from_args(args: argparse.Namespace, scenario: Scenario) -> GeoOrigin:
    """--home as LAT,LON,ALT_M, else the scenario's home."""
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


def area_from_args(args: argparse.Namespace, scenario: Scenario, home: GeoOrigin) -> Polygon | None:
    """The area (n, e metres) of whichever one of --polygon, --polygon-latlon and
    --area-from-scenario is given; None without any."""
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


def check_ranges(args: argparse.Namespace) -> None:
    """Every numeric option within its range (finite), else ConfigError naming it."""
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
