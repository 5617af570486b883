"""Fly the issue-3 comparison missions in-process and measure them (docs/gnss_model.md,
docs/estimator_and_wind.md).

Three figures, each a function a CLI or a test can call:

* :func:`write_hdop_map_png` — predicted HDOP and satellite count over a scenario at
  two antenna heights, with obstacles, no-fly zones and GPS-degraded areas drawn;
* :func:`fly_leg` / :func:`leg_comparison` — the same 360 m north-south leg flown at
  5 m/s on the EKF, once in open sky and once along the urban scenario's street canyon;
  cross-track error of the truth against the leg, the estimate's error against the truth,
  and what the receiver had (satellites, HDOP, fix) along the way;
* :func:`fly_wind_survey` — the benchmark's standard survey (autopilot/tools/bench.py) in
  8 m/s of wind with moderate Dryden turbulence: does it complete, and how well are the
  legs tracked.

Everything runs :class:`autopilot.sitl.vehicle.Vehicle` in-process (no sockets, no peer), so a
run is a pure function of its seeds: ~60x faster than real time on one core.
``python -m autopilot.tools.gnss_figures`` prints every table in docs/ (``--help``).
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from autopilot.commander.px4_modes import (
    MAIN_AUTO,
    SUB_AUTO_MISSION,
    custom_mode,
    decode_custom_mode,
    mode_from_main_sub,
)
from autopilot.lib.geodesy import GeoOrigin
from autopilot.navigation.mission_executor import COMPLETE
from autopilot.params.registry import default_store
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.bench import standard_mission
from sim.gnss_receiver import hdop_map
from sim.world import Scenario, Wind, World, load_scenario

PointNE = tuple[float, float]

CRUISE_M_S = 5.0
LEG_ALT_M = 12.0
"""Default leg altitude (and the map's second height): inside the canyon. When the legs are
flown (t ~ 70-130 s) the receiver sees 5 satellites mid-street at 12 m, one fewer than
EKF2_REQ_NSATS, so the GNSS failsafe lands; 18 m is flown by every seed (the measured
figures for 12, 15 and 18 m are in docs/gnss_model.md)."""
APPROACH_NE_M: PointNE = (-150.0, 50.0)
"""First waypoint after take-off: clear of the depot and the lab on the way from home,
and south of the canyon's blocks."""
STREET_LEG: tuple[PointNE, PointNE] = ((-130.0, 150.0), (230.0, 150.0))
"""Mid-street of the urban scenario's canyon (street e 140..160, blocks n -100..200),
30 m of open approach at each end."""
OPEN_LEG: tuple[PointNE, PointNE] = ((-130.0, 300.0), (230.0, 300.0))
"""The same leg 150 m further east: nothing taller than the antenna within 120 m."""
WINDOW_M: tuple[float, float] = (40.0, 320.0)
"""Along-track part of the leg that is measured: 10 m inside the canyon at each end (the
same distances in open sky), so turns and the canyon entrances are left out."""
SAMPLE_HZ = 50
SAMPLE_TICKS = 5
"""Fast ticks (250 Hz) between samples: 50 Hz, the outer-loop rate."""

AUTO_MISSION = float(custom_mode(MAIN_AUTO, SUB_AUTO_MISSION))
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3

WIND_SPEED_M_S = 8.0
WIND_FROM_DEG = 240.0
"""The urban scenario's wind direction (its speed is 0 there): across the survey legs."""


# --- missions ------------------------------------------------------------------------------


def write_leg_plan(
    path: Path,
    home: GeoOrigin,
    leg: tuple[PointNE, PointNE],
    *,
    alt_m: float = LEG_ALT_M,
    approach_ne_m: PointNE = APPROACH_NE_M,
    cruise_m_s: float = CRUISE_M_S,
) -> Path:
    """A QGC .plan: take off over home, the approach point, the leg's two ends, RTL."""
    items: list[dict[str, object]] = []

    def add(cmd: int, frame: int, p: list[float | None]) -> None:
        items.append(
            {"type": "SimpleItem", "autoContinue": True, "command": cmd,
             "doJumpId": len(items) + 1, "frame": frame, "params": p}
        )  # fmt: skip

    add(MAV_CMD_NAV_TAKEOFF, MAV_FRAME_GLOBAL_RELATIVE_ALT,
        [0, 0, 0, None, home.lat_deg, home.lon_deg, alt_m])  # fmt: skip
    for n, e in (approach_ne_m, leg[0], leg[1]):
        lat, lon, _ = home.to_geodetic(n, e, 0.0)
        add(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT, [0, 0, 0, None, lat, lon, alt_m])
    add(MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_MISSION, [0, 0, 0, 0, 0, 0, 0])
    plan = {
        "fileType": "Plan", "version": 1, "groundStation": "hexsitl",
        "mission": {
            "version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": cruise_m_s,
            "hoverSpeed": cruise_m_s, "items": items,
            "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m],
        },
        "geoFence": {"version": 2, "polygons": [], "circles": []},
        "rallyPoints": {"version": 2, "points": []},
    }  # fmt: skip
    path.write_text(json.dumps(plan, indent=1))
    return path


# --- flying --------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Track:
    """What a flight did, sampled at 50 Hz (arrays of equal length)."""

    time_s: np.ndarray
    truth_ned_m: np.ndarray
    """(k, 3)"""
    est_ned_m: np.ndarray
    """(k, 3)"""
    satellites: np.ndarray
    hdop: np.ndarray
    fix_type: np.ndarray
    mission_seq: np.ndarray
    custom_mode: np.ndarray
    local_position_valid: np.ndarray
    mission_complete: bool
    """MISSION_STATE was COMPLETE at some sample."""
    landed_and_disarmed: bool


def figure_scenario() -> Scenario:
    """The world of these figures: the shipped urban scenario (the default world until
    issue 10), whose canyon and GPS-only receiver the documented figures were made in."""
    return load_scenario("urban")


def fly(
    plan: Path,
    *,
    seed: int = 0,
    scenario: Scenario | None = None,
    params: dict[str, float] | None = None,
    max_s: float = 900.0,
    stop_after_seq: int | None = None,
) -> Track:
    """Fly a .plan from home with ``auto_start`` until landed and disarmed, ``max_s`` of sim
    time, or (``stop_after_seq``) the first sample whose current mission item is past it."""
    sc = scenario if scenario is not None else figure_scenario()
    store = default_store()
    for name, value in (params or {}).items():
        store.set(name, value)  # before the vehicle is built: the EKF reads them at start
    cfg = VehicleConfig(home=sc.home, seed=seed, links=0, auto_start=True, scenario=sc)
    v = Vehicle(cfg, params=store)
    v.preload_plan(plan)
    rows: list[tuple[float, ...]] = []
    end_us = round(max_s * 1e6)
    tick = v.tick
    while v.now_us < end_us:
        for _ in range(SAMPLE_TICKS):
            tick()
        s, est, fix, c = v.plant, v.estimate, v.gnss, v.commander
        rows.append(
            (
                v.now_us * 1e-6, *s.pos_ned_m, *est.pos_ned_m,
                fix.satellites if fix is not None else 0,
                fix.hdop if fix is not None and fix.fix_type >= 3 else math.nan,
                fix.fix_type if fix is not None else 0,
                c.mission_seq_current, c.custom_mode,
                1.0 if est.local_position_valid else 0.0, c.mission_state,
            )
        )  # fmt: skip
        if v.landed_and_disarmed:
            break
        if stop_after_seq is not None and c.mission_seq_current > stop_after_seq:
            break
    a = np.asarray(rows, dtype=float)
    return Track(
        time_s=a[:, 0],
        truth_ned_m=a[:, 1:4],
        est_ned_m=a[:, 4:7],
        satellites=a[:, 7],
        hdop=a[:, 8],
        fix_type=a[:, 9],
        mission_seq=a[:, 10],
        custom_mode=a[:, 11],
        local_position_valid=a[:, 12],
        mission_complete=bool(np.any(a[:, 13] == COMPLETE)),
        landed_and_disarmed=v.landed_and_disarmed,
    )


# --- statistics ----------------------------------------------------------------------------


def leg_coordinates(
    n_m: np.ndarray, e_m: np.ndarray, start: PointNE, end: PointNE
) -> tuple[np.ndarray, np.ndarray]:
    """(along-track, cross-track) metres of points against the leg start -> end; cross is
    positive to the right of the direction of travel."""
    dn, de = end[0] - start[0], end[1] - start[1]
    length = math.hypot(dn, de)
    un, ue = dn / length, de / length
    rn, re = n_m - start[0], e_m - start[1]
    return rn * un + re * ue, -rn * ue + re * un


@dataclass(frozen=True, slots=True)
class LegStats:
    """One measured leg (the WINDOW_M part, while the leg is the current mission item)."""

    samples: int
    cross_mean_abs_m: float
    cross_rms_m: float
    cross_max_m: float
    est_err_rms_m: float
    """Horizontal |estimate - truth|."""
    est_err_max_m: float
    sats_min: int
    sats_mean: float
    hdop_median: float
    """Over the samples with a 3D fix (NaN if none)."""
    hdop_max: float
    fix_fraction: float
    """Share of samples whose newest fix is 3D."""
    local_valid_fraction: float
    speed_median_m_s: float


def leg_stats(
    track: Track,
    start: PointNE,
    end: PointNE,
    leg_seq: int,
    window_m: tuple[float, float] = WINDOW_M,
) -> LegStats:
    """Statistics of ``track`` over the window of the leg flown as mission item ``leg_seq``
    in AUTO.MISSION (a failsafe's landing is not tracking; :class:`LegRun` reports it)."""
    t = track.truth_ned_m
    along, cross = leg_coordinates(t[:, 0], t[:, 1], start, end)
    sel = (
        (track.mission_seq == leg_seq)
        & (track.custom_mode == AUTO_MISSION)
        & (along >= window_m[0])
        & (along <= window_m[1])
    )
    k = int(np.count_nonzero(sel))
    if k < 2:
        raise ValueError(f"leg {leg_seq}: only {k} samples in the window {window_m}")
    x = np.abs(cross[sel])
    err = np.hypot(*(track.est_ned_m[sel, :2] - t[sel, :2]).T)
    dt = np.diff(track.time_s[sel])
    dist = np.hypot(*np.diff(t[sel, :2], axis=0).T)
    ok = dt > 0
    fixed = track.fix_type[sel] >= 3
    hd = track.hdop[sel][fixed]
    sats = track.satellites[sel]
    return LegStats(
        samples=k,
        cross_mean_abs_m=float(np.mean(x)),
        cross_rms_m=float(np.sqrt(np.mean(x * x))),
        cross_max_m=float(np.max(x)),
        est_err_rms_m=float(np.sqrt(np.mean(err * err))),
        est_err_max_m=float(np.max(err)),
        sats_min=int(np.min(sats)),
        sats_mean=float(np.mean(sats)),
        hdop_median=float(np.median(hd)) if hd.size else math.nan,
        hdop_max=float(np.max(hd)) if hd.size else math.nan,
        fix_fraction=float(np.mean(fixed)),
        local_valid_fraction=float(np.mean(track.local_position_valid[sel])),
        speed_median_m_s=float(np.median(dist[ok] / dt[ok])) if np.any(ok) else math.nan,
    )


# --- the open-sky / street comparison ------------------------------------------------------

LEG_SEQ = 3
"""Mission item index of the leg's end (0 take-off, 1 approach, 2 leg start, 3 leg end)."""


@dataclass(frozen=True, slots=True)
class LegRun:
    where: str
    seed: int
    stats: LegStats | None
    """None when fewer than two samples of the window were flown in AUTO.MISSION."""
    completed: bool
    """The leg's end was reached in AUTO.MISSION (the mission went on to the next item)."""
    left_mission_along_m: float
    """Along-track position where a failsafe took the vehicle out of AUTO.MISSION on the
    leg (NaN if it did not)."""
    modes: tuple[str, ...]
    """Flight modes seen on the leg, in order of first appearance."""


def fly_leg(
    where: str, seed: int, *, alt_m: float = LEG_ALT_M, params: dict[str, float] | None = None
) -> LegRun:
    """Fly the comparison leg ('open' or 'street') at 5 m/s on the EKF and measure it."""
    leg = {"open": OPEN_LEG, "street": STREET_LEG}[where]
    sc = figure_scenario()
    with tempfile.TemporaryDirectory() as d:
        plan = write_leg_plan(Path(d) / f"{where}.plan", sc.home, leg, alt_m=alt_m)
        track = fly(
            plan, seed=seed, scenario=sc, params=params, max_s=300.0, stop_after_seq=LEG_SEQ
        )
    on_leg = track.mission_seq == LEG_SEQ
    modes = tuple(_mode_label(m) for m in dict.fromkeys(track.custom_mode[on_leg].tolist()))
    completed = bool(np.any(track.mission_seq > LEG_SEQ))
    left = on_leg & (track.custom_mode != AUTO_MISSION)
    along, _ = leg_coordinates(track.truth_ned_m[:, 0], track.truth_ned_m[:, 1], *leg)
    left_at = float(along[np.argmax(left)]) if np.any(left) else math.nan
    try:
        stats: LegStats | None = leg_stats(track, leg[0], leg[1], LEG_SEQ)
    except ValueError:
        stats = None
    return LegRun(where, seed, stats, completed, left_at, modes)


def _mode_label(value: float) -> str:
    mode = mode_from_main_sub(*decode_custom_mode(int(value)))
    return mode.label if mode is not None else str(int(value))


def leg_comparison(
    seeds: Sequence[int], *, alt_m: float = LEG_ALT_M, params: dict[str, float] | None = None
) -> list[LegRun]:
    """Open sky and street for every seed."""
    return [fly_leg(w, s, alt_m=alt_m, params=params) for s in seeds for w in ("open", "street")]


# --- wind ----------------------------------------------------------------------------------


def windy_scenario(
    speed_m_s: float = WIND_SPEED_M_S,
    turbulence: str = "moderate",
    *,
    open_field: bool = True,
    base: Scenario | None = None,
) -> Scenario:
    """The urban scenario (home, seed, areas, GPS-only receiver) with this wind;
    ``open_field`` removes the obstacles, because the standard survey's last leg (e = 120 m)
    runs 2 m beside the canyon's 24 m west block and loses GNSS there in calm air too
    (docs/estimator_and_wind.md)."""
    sc = base if base is not None else figure_scenario()
    wind = Wind(speed_m_s=speed_m_s, from_deg=WIND_FROM_DEG, turbulence=turbulence)
    return replace(sc, wind=wind, obstacles=() if open_field else sc.obstacles)


SURVEY_LEG_M = 240.0
SURVEY_SPACING_M = 30.0
SURVEY_ALT_M = 20.0
SURVEY_LAST_SEQ = 11
"""autopilot.tools.bench.standard_mission: 0 take-off, 1..10 the lawnmower, 11 RTL."""


@dataclass(frozen=True, slots=True)
class SurveyRun:
    seed: int
    wind_m_s: float
    turbulence: str
    open_field: bool
    mission_complete: bool
    """MISSION_STATE reached COMPLETE (the RTL item landed)."""
    landed_and_disarmed: bool
    flight_s: float
    """Sim time at the end of the run (landed and disarmed, or the time limit)."""
    landing_error_m: float
    """Horizontal distance from home at the end."""
    modes: tuple[str, ...]
    legs: tuple[LegStats | None, ...]
    """The five 240 m survey legs, 10 m from each end (None: not flown in AUTO.MISSION)."""


def survey_legs() -> list[tuple[PointNE, PointNE]]:
    """The legs of autopilot.tools.bench.standard_mission (north-south, e = 30 k m)."""
    legs = []
    for i in range(5):
        e = i * SURVEY_SPACING_M
        s, n = (20.0, e), (20.0 + SURVEY_LEG_M, e)
        legs.append((s, n) if i % 2 == 0 else (n, s))
    return legs


def fly_wind_survey(
    seed: int,
    *,
    wind_m_s: float = WIND_SPEED_M_S,
    turbulence: str = "moderate",
    open_field: bool = True,
) -> SurveyRun:
    """The standard survey (take-off, five 240 m legs at 20 m, RTL) in wind, on the EKF."""
    sc = windy_scenario(wind_m_s, turbulence, open_field=open_field)
    with tempfile.TemporaryDirectory() as d:
        plan = standard_mission(Path(d) / "survey.plan", alt_m=SURVEY_ALT_M)
        track = fly(plan, seed=seed, scenario=sc, max_s=900.0)
    legs: list[LegStats | None] = []
    for k, (a, b) in enumerate(survey_legs()):
        # leg k runs from item 2k + 1 to item 2k + 2
        try:
            legs.append(leg_stats(track, a, b, 2 * k + 2, (10.0, SURVEY_LEG_M - 10.0)))
        except ValueError:
            legs.append(None)
    n, e = track.truth_ned_m[-1, 0], track.truth_ned_m[-1, 1]
    modes = tuple(_mode_label(m) for m in dict.fromkeys(track.custom_mode.tolist()))
    return SurveyRun(
        seed, wind_m_s, turbulence, open_field, track.mission_complete,
        track.landed_and_disarmed, float(track.time_s[-1]), float(math.hypot(n, e)), modes,
        tuple(legs),
    )  # fmt: skip


# --- tables (the figures in docs/) ---------------------------------------------------------


def _f(x: float, nd: int = 2) -> str:
    return "–" if not math.isfinite(x) else f"{x:.{nd}f}"


def leg_table(runs: Sequence[LegRun]) -> str:
    """Markdown: one row per run of :func:`leg_comparison`."""
    out = [
        "| where | seed | leg flown | cross-track mean / RMS / max (m) | est. error RMS / max (m)"
        " | satellites min / mean | HDOP median / max | modes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        st = r.stats
        flown = "yes" if r.completed else f"failsafe at {r.left_mission_along_m:.0f} m"
        if st is None:
            cells = "– | – | – | –"
        else:
            cells = (
                f"{_f(st.cross_mean_abs_m)} / {_f(st.cross_rms_m)} / {_f(st.cross_max_m)} | "
                f"{_f(st.est_err_rms_m)} / {_f(st.est_err_max_m)} | "
                f"{st.sats_min} / {st.sats_mean:.1f} | {_f(st.hdop_median)} / {_f(st.hdop_max)}"
            )
        out.append(f"| {r.where} | {r.seed} | {flown} | {cells} | {' → '.join(r.modes)} |")
    return "\n".join(out)


def survey_table(runs: Sequence[SurveyRun]) -> str:
    """Markdown: one row per windy survey."""
    out = [
        "| seed | completed | landed + disarmed | end (s) | landing error (m) | cross-track RMS"
        " per leg (m) | worst max (m) | est. error RMS worst leg (m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        legs = [x for x in r.legs if x is not None]
        rms = " / ".join(_f(x.cross_rms_m) if x is not None else "–" for x in r.legs)
        worst = max((x.cross_max_m for x in legs), default=math.nan)
        est = max((x.est_err_rms_m for x in legs), default=math.nan)
        out.append(
            f"| {r.seed} | {'yes' if r.mission_complete else 'no'} | "
            f"{'yes' if r.landed_and_disarmed else 'no'} | {r.flight_s:.0f} | "
            f"{r.landing_error_m:.2f} | {rms} | {_f(worst)} | {_f(est)} |"
        )
    return "\n".join(out)


# --- the HDOP map --------------------------------------------------------------------------

MAP_HEIGHTS_M = (2.0, LEG_ALT_M)
MAP_T_S = 90.0
"""Sim time of the map: when the comparison legs are flown (the sky moves ~1 degree per
100 s, so one instant stands for the whole leg)."""
MAP_FIGSIZE_IN = (13.0, 11.0)
MAP_DPI = 100


def write_hdop_map_png(
    path: Path | str,
    world: World | None = None,
    *,
    t_s: float = MAP_T_S,
    extent_m: float = 500.0,
    step_m: float = 5.0,
    heights_m: Sequence[float] = MAP_HEIGHTS_M,
    legs: Sequence[tuple[str, tuple[PointNE, PointNE]]] = (
        ("street leg", STREET_LEG),
        ("open-sky leg", OPEN_LEG),
    ),
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted HDOP (left) and satellites (right), one row per antenna height, with the
    scenario's obstacles, no-fly zones, GPS-degraded areas and ``legs`` drawn; the image is
    MAP_FIGSIZE_IN x MAP_DPI pixels. Returns the (HDOP, count) grids of the last height.
    Needs matplotlib (the ``test`` extra), imported here only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Polygon

    w = world if world is not None else World(figure_scenario())
    sc = w.scenario
    rows = len(heights_m)
    fig, axes = plt.subplots(
        rows, 2, figsize=(MAP_FIGSIZE_IN[0], MAP_FIGSIZE_IN[1] * rows / 2.0), squeeze=False
    )
    ext = (-extent_m, extent_m, -extent_m, extent_m)  # x = east, y = north
    hd = count = np.zeros((0, 0))
    cmap_h = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
    cmap_c = matplotlib.colormaps["magma"]
    for r, h in enumerate(heights_m):
        hd, count = hdop_map(w, t_s, extent_m, step_m, height_agl_m=h)
        top = int(max(4, count.max()))
        norm_c = BoundaryNorm(np.arange(-0.5, top + 1.5), cmap_c.N)
        ax_h, ax_c = axes[r]
        im = ax_h.imshow(hd, origin="lower", extent=ext, cmap=cmap_h, vmin=0.8, vmax=4.0)
        fig.colorbar(im, ax=ax_h, shrink=0.85, label="HDOP (grey: no fix, < 4 satellites)")
        im = ax_c.imshow(count, origin="lower", extent=ext, cmap=cmap_c, norm=norm_c)
        fig.colorbar(im, ax=ax_c, shrink=0.85, label="satellites seen (GPS)", ticks=range(top + 1))
        for ax, what in ((ax_h, "HDOP"), (ax_c, "satellites")):
            draw_world(ax, w, Polygon, Circle)
            for k, (_, (a, b)) in enumerate(legs):
                ax.plot([a[1], b[1]], [a[0], b[0]], color="tab:cyan" if k else "tab:orange",
                        lw=1.2, ls=(0, (4, 3)))  # fmt: skip
            ax.plot([0.0], [0.0], marker="P", color="red", ms=9, ls="none")
            ax.set_xlim(-extent_m, extent_m)
            ax.set_ylim(-extent_m, extent_m)
            ax.set_aspect("equal")
            ax.set_xlabel("east of home (m)")
            ax.set_ylabel("north of home (m)")
            ax.set_title(f"{what}, antenna {h:g} m above ground")
    handles = [
        Line2D([], [], color="black", lw=1.5, label="building / ridge (blocks)"),
        Line2D([], [], color="darkgreen", lw=1.5, ls="--", label="tree canopy (attenuates)"),
        Line2D([], [], color="magenta", lw=1.5, ls=":", label="GPS-degraded area"),
        Line2D([], [], color="red", lw=1.5, label="no-fly zone"),
        Line2D([], [], color="red", marker="P", ls="none", label="home"),
    ] + [
        Line2D([], [], color="tab:cyan" if k else "tab:orange", lw=1.2, ls=(0, (4, 3)), label=name)
        for k, (name, _) in enumerate(legs)
    ]
    fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False)
    fig.suptitle(
        f"Predicted GNSS over scenario '{sc.name}' at sim time {t_s:g} s "
        f"(GPS only, mask 10°, {step_m:g} m grid)"
    )
    fig.tight_layout(rect=(0.0, 0.05, 1.0, 0.97), h_pad=2.0)
    fig.savefig(str(path), dpi=MAP_DPI)
    plt.close(fig)
    return hd, count


def draw_world(ax: object, w: World, polygon: type, circle: type) -> None:
    """Outline the scenario's features on a map axis (matplotlib classes passed in so that
    matplotlib stays an import of write_hdop_map_png only)."""
    sc = w.scenario
    for ob in sc.obstacles:
        xy = [(e, n) for n, e in ob.polygon_ne_m]
        if ob.kind == "canopy":
            patch = polygon(xy, closed=True, fill=False, ec="darkgreen", lw=1.5, ls="--")
        else:
            patch = polygon(xy, closed=True, fill=False, ec="black", lw=1.5)
        ax.add_patch(patch)  # type: ignore[attr-defined]
        cn = sum(v[0] for v in ob.polygon_ne_m) / len(ob.polygon_ne_m)
        ce = sum(v[1] for v in ob.polygon_ne_m) / len(ob.polygon_ne_m)
        if ob.name not in ("canyon west block", "canyon east block"):
            ax.annotate(  # type: ignore[attr-defined]
                f"{ob.name} {ob.height_m:g} m", (ce, cn), fontsize=7, ha="center",
                va="center", color="black",
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.6, "lw": 0},
            )  # fmt: skip
    for a in sc.degraded_areas:
        xy = [(e, n) for n, e in a.polygon_ne_m]
        ax.add_patch(polygon(xy, closed=True, fill=False, ec="magenta", lw=1.5, ls=":"))  # type: ignore[attr-defined]
    for z in sc.no_fly_zones:
        if z.polygon_ne_m is not None:
            xy = [(e, n) for n, e in z.polygon_ne_m]
            ax.add_patch(polygon(xy, closed=True, fill=False, ec="red", lw=1.5))  # type: ignore[attr-defined]
        elif z.center_ne_m is not None:
            c = circle((z.center_ne_m[1], z.center_ne_m[0]), z.radius_m, fill=False, ec="red")
            ax.add_patch(c)  # type: ignore[attr-defined]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m autopilot.tools.gnss_figures",
        description="Print the GNSS / wind figures of docs/ (or write the HDOP map).",
    )
    ap.add_argument("what", choices=("legs", "wind", "map"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--alt", type=float, default=LEG_ALT_M, help="leg altitude (m)")
    ap.add_argument("--param", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"))
    ap.add_argument("--wind", type=float, default=WIND_SPEED_M_S, help="wind speed (m/s)")
    ap.add_argument("--turbulence", default="moderate")
    ap.add_argument("--with-obstacles", action="store_true", help="wind: keep the obstacles")
    ap.add_argument("--out", type=Path, default=Path("docs/images/hdop_map.png"))
    args = ap.parse_args(argv)
    if args.what == "legs":
        params = {k: float(v) for k, v in args.param}
        print(leg_table(leg_comparison(args.seeds, alt_m=args.alt, params=params)))
    elif args.what == "wind":
        runs = [
            fly_wind_survey(s, wind_m_s=args.wind, turbulence=args.turbulence,
                            open_field=not args.with_obstacles)
            for s in args.seeds
        ]  # fmt: skip
        print(survey_table(runs))
    else:
        write_hdop_map_png(args.out)
        print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
