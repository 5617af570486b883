"""One campaign run: a :class:`~autopilot.sitl.vehicle.Vehicle` built and ticked in-process
(no UDP, as ``hexsitl bench fire`` flies it), then scored into one table row.

The stack flies on its own sensors; this tool reads the simulator's truth only to score
(the true track against the plan, the true hot spots against the reports), as
bench_fire_scoring does. What the stack told the ground station (STATUSTEXT, MISSION_ITEM_
REACHED) is observed where the vehicle hands it to its links. An exception anywhere in the
run becomes a failed row carrying its error: a campaign goes on past a crashing run.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from autopilot.tools.campaign_spec import RunSpec

if TYPE_CHECKING:
    from autopilot.lib.geodesy import GeoOrigin
    from autopilot.msg.mission_item import MissionItem
    from autopilot.sitl.vehicle import Vehicle

ROW_FILE = "row.json"
LOG_DIR = "log"
NONDETERMINISTIC = ("wall_s",)
"""Columns that differ between two flights of the same spec (everything else is equal)."""
_NAV_WITH_POSITION = frozenset({16, 17, 18, 19, 21, 22})
"""NAV_WAYPOINT, LOITER_UNLIM / TURNS / TIME, LAND, TAKEOFF: items with a place."""
_NAV_RTL = 20
_NAV_LAND = 21
_GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})


def failed_row(run: RunSpec, error: str) -> dict[str, Any]:
    """The row of a run whose worker failed outside :func:`fly_run` (a killed process)."""
    row = _blank_row(run)
    row["error"] = error
    return row


def _blank_row(run: RunSpec) -> dict[str, Any]:
    nan = math.nan
    row: dict[str, Any] = {"run_id": run.run_id, "index": run.index}
    row.update(dict(run.labels))
    row.update(
        {
            "seed_index": run.seed_index,
            "vehicle_seed": run.vehicle_seed,
            "status": "failed",
            "mission_success": False,
            "items_reached": 0,
            "items_total": 0,
            "max_cross_track_m": nan,
            "landing_error_m": nan,
            "battery_used_mah": nan,
            "battery_used_frac": nan,
            "failsafes": 0,
            "failsafe_texts": "",
            "first_detection_s": nan,
            "detection_error_m": nan,
            "detections": 0,
            "false_reports": 0,
            "sim_s": nan,
            "wall_s": nan,
            "error": None,
            "log_dir": f"runs/{run.run_id}/{LOG_DIR}",
        }
    )
    return row


def _build(run: RunSpec) -> Vehicle:
    """The run's vehicle, with the spec's scenario variant, parameters and plan."""
    from autopilot.params.registry import default_store
    from autopilot.sitl.vehicle import Vehicle, VehicleConfig
    from sim.world import Wind, load_scenario

    sc = load_scenario(run.scenario_path)
    if run.wind is not None:
        w = dict(run.wind)
        sc = replace(
            sc,
            wind=Wind(
                float(w.get("speed_m_s", 0.0)),
                float(w.get("from_deg", 0.0)),
                str(w.get("turbulence", "none")),
                float(w.get("gust_m_s", 0.0)),
                float(w.get("gust_interval_s", 0.0)),
            ),
        )
    if run.constellations is not None:
        sc = replace(sc, gnss_constellations=run.constellations)
    store = default_store()
    for name, value in run.params:
        store.set(name, value)
    cfg = VehicleConfig(
        home=sc.home,
        seed=run.vehicle_seed,
        auto_start=True,
        scenario=sc,
        scenario_path=Path(run.scenario_path),
    )
    v = Vehicle(cfg, store)
    v.preload_plan(Path(run.plan_path))
    return v


def fly_run(run: RunSpec, clock: Callable[[], float] = time.perf_counter) -> dict[str, Any]:
    """Fly and score ``run``, writing its logs under ``run.run_dir``; the caller writes the
    row (:func:`write_row`: a Ray task's node may not share the driver's disk). Never
    raises for a failure of the run itself: the row's ``status`` is "failed" and ``error``
    holds the exception (its last traceback line tells where)."""
    row = _blank_row(run)
    t0 = clock()
    try:
        row.update(_fly_and_score(run))
        row["status"] = "ok"
    except Exception as exc:  # a crashing run is a result, not an abort
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
        row["error"] = f"{type(exc).__name__}: {exc}{where}"
    row["wall_s"] = clock() - t0
    return row


def write_row(run_dir: Path, row: dict[str, Any]) -> None:
    """row.json, written atomically: a row on disk is a finished run (resume skips it)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    tmp = run_dir / f".{ROW_FILE}.{os.getpid()}"
    tmp.write_text(json.dumps(_json_safe(row), indent=1) + "\n")
    tmp.replace(run_dir / ROW_FILE)


def read_row(run_dir: Path) -> dict[str, Any] | None:
    """A finished run's row (None: not run yet, or its file is unreadable)."""
    try:
        data = json.loads((run_dir / ROW_FILE).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict):
        return None
    return {k: (math.nan if v is None and k not in ("error",) else v) for k, v in data.items()}


def _json_safe(row: dict[str, Any]) -> dict[str, Any]:
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()
    }


def _fly_and_score(run: RunSpec) -> dict[str, Any]:
    from autopilot.msg.commander_events import ItemReached

    v = _build(run)
    texts: list[str] = []
    reached: set[int] = set()

    def on_item(item: object) -> None:
        if isinstance(item, ItemReached):
            reached.add(item.seq)

    # the ground station's view: what the vehicle hands its links
    v.text_listeners.append(lambda _severity, text: texts.append(text))
    v.outbox_listeners.append(on_item)
    events = list(run.events)
    end_us = round(run.max_sim_s * 1e6)
    tick = v.tick
    while not v.landed_and_disarmed and v.now_us < end_us:
        next_us = events[0].at_us if events else end_us
        while v.now_us < next_us and v.now_us < end_us and not v.landed_and_disarmed:
            tick()
        while events and events[0].at_us <= v.now_us:
            e = events.pop(0)
            if not v.failures.inject(e.unit, e.failure_type, e.instance):
                raise RuntimeError(f"the simulator cannot produce failure {e}")
    v.save_logs(run.run_dir / LOG_DIR)
    return score(v, texts, reached)


def score(v: Vehicle, texts: list[str], reached: set[int]) -> dict[str, Any]:
    """The row's figures from a flown vehicle (truth read for scoring only)."""
    from autopilot.commander.px4_modes import MAIN_AUTO, SUB_AUTO_MISSION, custom_mode
    from autopilot.navigation.mission_executor import COMPLETE
    from autopilot.sitl.flight_log import COLUMNS
    from autopilot.tools.bench_fire_metrics import first_detection_s, takeoff_time_s, track_counts
    from autopilot.tools.detection_truth import join_truth

    arr = v.log.as_array()
    log = {c: arr[:, i] for i, c in enumerate(COLUMNS)}
    home = v.config.home
    items = v.uploaded_mission
    path_ne = planned_path_ne(items, home)
    in_mission = (log["custom_mode"] == float(custom_mode(MAIN_AUTO, SUB_AUTO_MISSION))) & (
        log["on_ground"] < 0.5
    )
    xt = cross_track_m(path_ne, log["n_m"][in_mission], log["e_m"][in_mission])
    landed = bool(v.landed_and_disarmed)
    land_ne = landing_point_ne(items, path_ne)
    n_end, e_end = (float(log["n_m"][-1]), float(log["e_m"][-1])) if arr.size else (0.0, 0.0)
    land_err = (
        math.hypot(n_end - land_ne[0], e_end - land_ne[1])
        if landed and land_ne is not None
        else math.nan
    )
    used_mah = battery_used_mah(log["time_s"], log["battery_a"])
    cap_mah = v.config.vehicle.battery.capacity_ah * 1000.0
    records = join_truth(v.payload.tracker.records, v.payload_sim.truth)
    real = [r for r in records if not r.false_alarm]
    err = [math.hypot(r.reported_n_m - r.true_n_m, r.reported_e_m - r.true_e_m) for r in real]
    counts = track_counts(
        records, confirmed_ids=frozenset(t.track_id for t in v.payload.tracker.confirmed_tracks)
    )
    failsafes = [t for t in texts if t.startswith("Failsafe")]
    return {
        "mission_success": landed and v.commander.mission_state == COMPLETE,
        "items_reached": len(reached),
        "items_total": len(items),
        "max_cross_track_m": xt,
        "landing_error_m": land_err,
        "battery_used_mah": used_mah,
        "battery_used_frac": used_mah / cap_mah,
        "failsafes": len(failsafes),
        "failsafe_texts": " | ".join(failsafes),
        "first_detection_s": first_detection_s(records) - takeoff_time_s(log),
        "detection_error_m": float(np.mean(err)) if err else math.nan,
        "detections": len(real),
        "false_reports": counts.false_tracks,
        "sim_s": v.now_us * 1e-6,
    }


def planned_path_ne(items: Sequence[MissionItem], home: GeoOrigin) -> list[tuple[float, float]]:
    """The plan's horizontal path about home (m): home, then every item with a place, and
    home again at an RTL item (which the mission flies in AUTO.MISSION)."""
    path_ne = [(0.0, 0.0)]  # the vehicle starts at home
    for it in items:
        if it.command in _NAV_WITH_POSITION and it.frame in _GLOBAL_FRAMES and (it.x or it.y):
            n, e, _ = home.to_ned(it.lat_deg, it.lon_deg, home.alt_m)
            path_ne.append((n, e))
        elif it.command == _NAV_RTL:
            path_ne.append((0.0, 0.0))
    return path_ne


def cross_track_m(path_ne: list[tuple[float, float]], n_m: np.ndarray, e_m: np.ndarray) -> float:
    """Largest horizontal distance of the points from the polyline ``path_ne`` (NaN: no
    points; a one-point path measures the distance from that point)."""
    import shapely

    if n_m.size == 0:
        return math.nan
    geom = shapely.LineString(path_ne) if len(path_ne) > 1 else shapely.Point(path_ne[0])
    return float(np.max(shapely.distance(geom, shapely.points(n_m, e_m))))


def landing_point_ne(items: Any, path_ne: list[tuple[float, float]]) -> tuple[float, float] | None:
    """Where the plan means to land: home after an RTL, a LAND item's place (or, when it
    has none, the last place before it); None when the plan does not end in a landing."""
    nav = [it for it in items if it.command in _NAV_WITH_POSITION or it.command == _NAV_RTL]
    if not nav:
        return None
    last = nav[-1]
    if last.command == _NAV_RTL:
        return (0.0, 0.0)
    if last.command == _NAV_LAND:
        return path_ne[-1]
    return None


def battery_used_mah(time_s: np.ndarray, current_a: np.ndarray) -> float:
    """Charge drawn: the trapezoid integral of the current, in mAh (A s / 3.6)."""
    if time_s.size < 2:
        return 0.0
    return float(np.sum(0.5 * (current_a[1:] + current_a[:-1]) * np.diff(time_s)) / 3.6)
