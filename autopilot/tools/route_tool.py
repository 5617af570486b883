"""``hexsitl plan route``: plan around a scenario's no-fly zones and poor GNSS, offline.

Input: a scenario (default: the shipped one) and either a start and a goal (metres north,
east of home) or a QGC .plan whose blocked legs (or, with ``--all-legs``, every leg) are
routed. Output: a .plan with the routed mission and the no-fly zones as geoFence
exclusions, a picture of the route(s) over the zones, obstacles and the predicted-HDOP map
with the HDOP profile beside it, and three figures on stdout (length, detour ratio, max
predicted HDOP). The planning itself is autopilot.navigation.planner; this module only does I/O.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.lib.config_error import ConfigError
from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation.planner import (
    DETOUR_ACCEPT_M,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    NO_FIX_HDOP,
    GnssCostMap,
    NoRouteError,
    PointNE,
    Route,
    describe_path,
    mission_path_ne,
    obstacle_zones,
    plan_route,
    reroute_mission,
    route_margin_m,
)
from autopilot.navigation.planner_params import PARAMS
from autopilot.navigation.zones import (
    Zone,
    fence_items_from_zones,
    zones_from_fence_items,
)
from autopilot.sitl.maps import nav_map_from_scenario
from autopilot.sitl.qgc_plan import PlanError, load_plan, save_plan
from sim.world import Scenario, ScenarioError, default_scenario, load_scenario, resolve_scenario

_DEFAULTS = {p.name: p.default for p in PARAMS}
DEFAULT_ALT_M = 15.0
DEFAULT_EPH_M = 1.0
"""Open-sky eph of the default receiver (UERE 1 m x HDOP ~1)."""
DEFAULT_T_S = 90.0
"""Sim time of the predicted sky, as the HDOP map in docs/gnss_model.md."""
MIN_SATELLITES = 6
"""EKF2_REQ_NSATS's default: fewer satellites seen count as no fix."""
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_MISSION = 2
_ROUTE_COLOURS = ("tab:orange", "tab:cyan", "tab:pink")


def add_route_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="world: a shipped scenario's name (open_field, urban, fire_survey) or a TOML "
        "file (default: open_field)",
    )
    p.add_argument("--start", default=None, metavar="N,E", help="start, metres north,east of home")
    p.add_argument("--goal", default=None, metavar="N,E", help="goal, metres north,east of home")
    p.add_argument(
        "--alt",
        type=float,
        default=None,
        metavar="M",
        help=f"flight height above home (default {DEFAULT_ALT_M:g} m; with --mission "
        "the lowest waypoint's): obstacles reaching within the margin of it block",
    )
    p.add_argument(
        "--mission",
        type=Path,
        default=None,
        metavar="IN.plan",
        help="route the blocked legs of this QGC .plan instead of --start/--goal",
    )
    p.add_argument(
        "--all-legs",
        action="store_true",
        help="with --mission: route every leg (GNSS cost), not only blocked ones",
    )
    p.add_argument("--out", type=Path, default=None, metavar="OUT.plan", help="routed .plan")
    p.add_argument("--image", type=Path, default=None, metavar="OUT.png", help="route picture")
    p.add_argument(
        "--margin",
        type=float,
        default=_DEFAULTS["PLN_MARGIN_M"],
        metavar="M",
        help="base clearance (PLN_MARGIN_M)",
    )
    p.add_argument(
        "--eph-k",
        type=float,
        default=_DEFAULTS["PLN_EPH_K"],
        metavar="K",
        help="clearance per metre of eph (PLN_EPH_K)",
    )
    p.add_argument(
        "--eph",
        type=float,
        default=DEFAULT_EPH_M,
        metavar="M",
        help=f"horizontal position uncertainty assumed (default {DEFAULT_EPH_M:g} m)",
    )
    p.add_argument(
        "--gnss-weight",
        type=float,
        default=_DEFAULTS["PLN_GNSS_W"],
        metavar="W",
        help="weight of predicted HDOP above --hdop-ok (PLN_GNSS_W; 0: shortest)",
    )
    p.add_argument(
        "--hdop-ok",
        type=float,
        default=_DEFAULTS["PLN_HDOP_OK"],
        metavar="H",
        help="HDOP that costs nothing (PLN_HDOP_OK)",
    )
    p.add_argument(
        "--compare-weight",
        type=float,
        default=None,
        metavar="W",
        help="also plan with this GNSS weight and draw both (start/goal only)",
    )
    p.add_argument(
        "--time",
        type=float,
        default=DEFAULT_T_S,
        metavar="S",
        help=f"sim time of the predicted sky (default {DEFAULT_T_S:g} s)",
    )
    p.add_argument("--map-step", type=float, default=5.0, metavar="M", help="HDOP grid step")
    p.add_argument("--map-extent", type=float, default=500.0, metavar="M",
                   help="HDOP grid half-size about home")  # fmt: skip


# --- argument checks --------------------------------------------------------------------------


def _point(text: str, flag: str) -> PointNE:
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        n, e = float(parts[0]), float(parts[1])
    except ValueError:
        raise ConfigError(f"{flag}: expected N,E in metres about home, got {text!r}") from None
    if not (math.isfinite(n) and math.isfinite(e) and abs(n) <= 1e5 and abs(e) <= 1e5):
        raise ConfigError(f"{flag}: {text!r} must be finite and within 100 km of home")
    return (n, e)


def _check_range(value: float, flag: str, lo: float, hi: float, *, open_lo: bool = False) -> None:
    bad = not math.isfinite(value) or value > hi or (value <= lo if open_lo else value < lo)
    if bad:
        lo_txt = f"> {lo:g}" if open_lo else f">= {lo:g}"
        raise ConfigError(f"{flag}: {value:g} must be {lo_txt} and <= {hi:g}")


def _scenario(path: Path | None) -> Scenario:
    if path is None:
        return default_scenario()
    try:
        if not resolve_scenario(path).is_file():
            raise ConfigError(f"--scenario: no such file {path}")
        return load_scenario(path)
    except ScenarioError as exc:
        raise ConfigError(f"--scenario: {exc}") from None


# --- .plan output -----------------------------------------------------------------------------


def _waypoint(seq: int, home: GeoOrigin, p: PointNE, alt_m: float, accept_m: float,
              command: int = NAV_WAYPOINT) -> MissionItem:  # fmt: skip
    lat, lon, _ = home.to_geodetic(p[0], p[1], 0.0)
    return MissionItem(seq, MAV_FRAME_GLOBAL_RELATIVE_ALT, command, 1 if seq == 0 else 0, 1,
                       0.0, accept_m if command == NAV_WAYPOINT else 0.0, 0.0, math.nan,
                       round(lat * 1e7), round(lon * 1e7), alt_m)  # fmt: skip


# --- the tool ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Planned:
    label: str
    route: Route


def run_route(args: argparse.Namespace) -> int:
    """``hexsitl plan route``."""
    sc = _scenario(args.scenario)
    have_pts = args.start is not None or args.goal is not None
    if have_pts and args.mission is not None:
        raise ConfigError("--mission: give either --mission or --start/--goal, not both")
    if not have_pts and args.mission is None:
        raise ConfigError("--start: give --start and --goal (or --mission)")
    if have_pts and (args.start is None or args.goal is None):
        flag = "--goal" if args.goal is None else "--start"
        raise ConfigError(f"{flag}: --start and --goal go together")
    start = _point(args.start, "--start") if args.start is not None else (0.0, 0.0)
    goal = _point(args.goal, "--goal") if args.goal is not None else (0.0, 0.0)
    for flag, v, lo, hi in (("--margin", args.margin, 0.0, 200.0),
                            ("--eph-k", args.eph_k, 0.0, 20.0), ("--eph", args.eph, 0.0, 100.0),
                            ("--gnss-weight", args.gnss_weight, 0.0, 50.0),
                            ("--time", args.time, 0.0, 1e7)):  # fmt: skip
        _check_range(v, flag, lo, hi)
    _check_range(args.hdop_ok, "--hdop-ok", 0.5, 10.0)
    _check_range(args.map_extent, "--map-extent", 10.0, 5000.0)
    _check_range(args.map_step, "--map-step", 0.0, args.map_extent, open_lo=True)
    if args.compare_weight is not None:
        _check_range(args.compare_weight, "--compare-weight", 0.0, 50.0)
        if args.mission is not None:
            raise ConfigError("--compare-weight: only with --start/--goal")
    if args.alt is not None:
        _check_range(args.alt, "--alt", 0.0, 1000.0, open_lo=True)
    for flag, path in (("--out", args.out), ("--image", args.image)):
        if path is not None and not path.parent.is_dir():
            raise ConfigError(f"{flag}: directory {path.parent} does not exist")

    home = sc.home
    margin = route_margin_m(args.eph, args.margin, args.eph_k)
    mission_items: tuple[MissionItem, ...] = ()
    fence_items: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    cruise = 5.0
    if args.mission is not None:
        if not args.mission.is_file():
            raise ConfigError(f"--mission: no such file {args.mission}")
        try:
            plan = load_plan(args.mission)
            doc = json.loads(args.mission.read_text())
        except PlanError as exc:
            raise ConfigError(f"--mission: {exc}") from None
        mission_items = plan[MISSION_TYPE_MISSION]
        fence_items = plan[MISSION_TYPE_FENCE]
        rally = plan[2]
        cruise = float(doc["mission"].get("cruiseSpeed", 5.0))
        if not mission_items:
            raise ConfigError(f"--mission: {args.mission} has no mission items")
    alt = args.alt if args.alt is not None else _lowest_alt(mission_items, home)
    nav_map = nav_map_from_scenario(sc)
    fence_zones = nav_map.zones + zones_from_fence_items(fence_items, home)
    zones = fence_zones + obstacle_zones(nav_map, alt, args.margin)
    cost = GnssCostMap.predict(nav_map, args.time, [alt], extent_m=args.map_extent,
                               step_m=args.map_step, hdop_ok=args.hdop_ok,
                               min_satellites=MIN_SATELLITES)  # fmt: skip
    plan_margin = margin + DETOUR_ACCEPT_M
    planned: list[_Planned] = []
    if args.mission is None:
        weights = [args.gnss_weight]
        if args.compare_weight is not None:
            weights.append(args.compare_weight)
        for w in weights:
            try:
                r = plan_route(start, goal, zones, margin_m=plan_margin, altitude_m=alt,
                               gnss_cost=cost, weight=w)  # fmt: skip
            except NoRouteError as exc:
                msg = str(exc)
                raise ConfigError(f"{'--start' if msg.startswith('start') else '--goal'}: "
                                  f"{msg}") from None  # fmt: skip
            planned.append(_Planned(f"GNSS weight {w:g}", r))
        main = planned[0].route
        items = [_waypoint(0, home, start, alt, 0.0, NAV_TAKEOFF)]
        for k, corner in enumerate(main.points_ne[1:], start=1):
            last = k == len(main.points_ne) - 1
            items.append(_waypoint(k, home, corner, alt, 0.0 if last else DETOUR_ACCEPT_M))
        out_items = tuple(items)
        original = [start, goal]
    else:
        try:
            out_items = reroute_mission(
                mission_items, zones, home, margin_m=margin, gnss_cost=cost,
                weight=args.gnss_weight,
                legs=[it.seq for it in mission_items] if args.all_legs else None,
            )  # fmt: skip
        except NoRouteError as exc:
            raise ConfigError(f"--mission: {exc}") from None
        original = mission_path_ne(mission_items, home)
        path = mission_path_ne(out_items, home)
        inserted = len(out_items) - len(mission_items)
        planned.append(_Planned(f"routed mission (+{inserted} waypoints)",
                                describe_path(path, gnss_cost=cost, altitude_m=alt)))  # fmt: skip
    for p in planned:
        r = p.route
        straight = describe_path(original, gnss_cost=None).length_m
        print(f"{p.label}: length {r.length_m:.1f} m, straight {straight:.1f} m, detour ratio "
              f"{r.length_m / straight if straight > 0 else 1.0:.3f}, max predicted HDOP "
              f"{r.max_hdop:.2f}, {len(r.points_ne) - 2} corners")  # fmt: skip
    print(
        f"margin {margin:.1f} m (+{DETOUR_ACCEPT_M:g} m acceptance), altitude {alt:g} m, "
        f"{len(zones)} zones ({len(fence_zones)} no-fly / fence)"
    )
    if args.out is not None:
        home_lla = (home.lat_deg, home.lon_deg, home.alt_m)
        fence_items = fence_items_from_zones(fence_zones, home)
        try:
            save_plan(args.out, tuple(out_items), home_lla, fence_items, tuple(rally), cruise)
        except OSError as exc:
            raise ConfigError(f"--out: {exc}") from None
        print(f"wrote {args.out}")
    if args.image is not None:
        write_route_png(args.image, sc, zones, cost, planned, original, alt=alt, margin_m=margin,
                        clearance_m=args.margin,
                        title=f"Route over scenario '{sc.name}' at {alt:g} m "
                        f"(margin {margin:.1f} m, sky at t = {args.time:g} s)")  # fmt: skip
        print(f"wrote {args.image}")
    return 0


def _lowest_alt(items: Sequence[MissionItem], home: GeoOrigin) -> float:
    alts = [it.z - home.alt_m if it.frame in (0, 5) else it.z
            for it in items if it.command == NAV_WAYPOINT]  # fmt: skip
    alts = [a for a in alts if math.isfinite(a) and a > 0.0]
    return min(alts) if alts else DEFAULT_ALT_M


# --- picture ----------------------------------------------------------------------------------


def write_route_png(
    path: Path,
    scenario: Scenario,
    zones: Sequence[Zone],
    cost: GnssCostMap,
    routes: Sequence[_Planned],
    original: Sequence[PointNE],
    *,
    alt: float,
    margin_m: float,
    clearance_m: float,
    title: str,
) -> None:
    """Map (HDOP, zones, obstacles, routes) on the left, HDOP profiles on the right."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Polygon as MplPolygon

    fig, (ax, axp) = plt.subplots(1, 2, figsize=(14.0, 7.2),
                                  gridspec_kw={"width_ratios": [1.15, 1.0]})  # fmt: skip
    layer = int(np.argmin(np.abs(cost.heights_m - alt)))
    grid = np.ma.masked_greater_equal(cost.hdop_grid[layer], NO_FIX_HDOP)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.75")
    step = float(cost.east_m[1] - cost.east_m[0]) if cost.east_m.size > 1 else 1.0
    ext = (cost.east_m[0] - step / 2, cost.east_m[-1] + step / 2,
           cost.north_m[0] - step / 2, cost.north_m[-1] + step / 2)  # fmt: skip
    im = ax.imshow(grid, origin="lower", extent=ext, cmap=cmap, vmin=0.8, vmax=4.0)
    fig.colorbar(im, ax=ax, shrink=0.8,
                 label=f"predicted HDOP at {alt:g} m (grey: no usable fix)")  # fmt: skip
    blocking = {z.name for z in zones}
    for ob in scenario.obstacles:
        xy = [(e, n) for n, e in ob.polygon_ne_m]
        blocks = f"obstacle {ob.name}" in blocking
        ax.add_patch(MplPolygon(xy, closed=True, fill=blocks, fc="0.25" if blocks else "none",
                                ec="darkgreen" if ob.kind == "canopy" else "black",
                                alpha=0.55 if blocks else 1.0, lw=1.2))  # fmt: skip
    for a in scenario.degraded_areas:
        xy = [(e, n) for n, e in a.polygon_ne_m]
        ax.add_patch(MplPolygon(xy, closed=True, fill=False, ec="magenta", lw=1.5, ls=":"))
    for z in zones:
        if z.source == "obstacle":
            continue
        ring = np.asarray(z.geometry.exterior.coords)
        ax.plot(ring[:, 1], ring[:, 0], color="red", lw=1.6)
        grown = np.asarray(z.geometry.buffer(margin_m).exterior.coords)
        ax.plot(grown[:, 1], grown[:, 0], color="red", lw=0.9, ls="--")
    o = np.asarray(original)
    ax.plot(o[:, 1], o[:, 0], color="silver", lw=1.2, ls=(0, (2, 2)))
    for k, p in enumerate(routes):
        rxy = np.asarray(p.route.points_ne)
        c = _ROUTE_COLOURS[k % len(_ROUTE_COLOURS)]
        ax.plot(rxy[:, 1], rxy[:, 0], color=c, lw=2.2, marker="o", ms=3.5)
        prof = np.asarray(p.route.predicted_hdop_profile)
        axp.plot(prof[:, 0], prof[:, 1], color=c, lw=1.8,
                 label=f"{p.label}: {p.route.length_m:.0f} m, max HDOP "
                 f"{p.route.max_hdop:.2f}")  # fmt: skip
    ax.plot(o[0, 1], o[0, 0], marker="^", color="lime", mec="black", ms=11, ls="none")
    ax.plot(o[-1, 1], o[-1, 0], marker="*", color="gold", mec="black", ms=15, ls="none")
    ax.plot([0.0], [0.0], marker="P", color="red", ms=9, ls="none")
    pts = np.vstack([o] + [np.asarray(p.route.points_ne) for p in routes])
    lo, hi = pts.min(axis=0) - 90.0, pts.max(axis=0) + 90.0
    half = max(hi - lo) / 2.0
    mid = (lo + hi) / 2.0
    ax.set_xlim(mid[1] - half, mid[1] + half)
    ax.set_ylim(mid[0] - half, mid[0] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("east of home (m)")
    ax.set_ylabel("north of home (m)")
    handles = [
        Line2D([], [], color="black", lw=6, alpha=0.5,
               label=f"obstacle over {alt - clearance_m:g} m (flown round)"),
        Line2D([], [], color="black", lw=1.2, label="lower obstacle"),
        Line2D([], [], color="magenta", lw=1.5, ls=":", label="GPS-degraded area"),
        Line2D([], [], color="red", lw=1.6, label="no-fly zone"),
        Line2D([], [], color="red", lw=0.9, ls="--", label=f"no-fly zone + {margin_m:.1f} m"),
        Line2D([], [], color="silver", lw=1.2, ls=(0, (2, 2)), label="straight / original"),
        Line2D([], [], marker="^", color="lime", mec="black", ls="none", label="start"),
        Line2D([], [], marker="*", color="gold", mec="black", ms=12, ls="none", label="goal"),
        Line2D([], [], marker="P", color="red", ls="none", label="home"),
    ] + [Line2D([], [], color=_ROUTE_COLOURS[k % 3], lw=2.2, label=p.label)
         for k, p in enumerate(routes)]  # fmt: skip
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=8, frameon=False)
    ax.set_title("route over zones, obstacles and predicted HDOP")
    axp.axhline(cost.hdop_ok, color="0.4", ls="--", lw=1.0,
                label=f"HDOP free of cost ({cost.hdop_ok:g})")  # fmt: skip
    axp.set_ylim(0.0, NO_FIX_HDOP + 0.5)
    axp.set_xlabel("distance along the route (m)")
    axp.set_ylabel(f"predicted HDOP ({NO_FIX_HDOP:g}: no usable fix)")
    axp.set_title("predicted HDOP profile")
    axp.grid(True, alpha=0.3)
    axp.legend(loc="center", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 1.0))
    fig.savefig(str(path), dpi=100)
    plt.close(fig)
