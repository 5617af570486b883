"""``hexsitl bench fire``'s flights: the demo's plan and scenario, the scenario's open variant
(no GPS-degraded area), and one headless flight of a :class:`~autopilot.sitl.vehicle.Vehicle`
in-process with what it leaves behind (:class:`Flight`)."""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from autopilot.lib.config_error import ConfigError
from autopilot.sitl.flight_log import COLUMNS
from autopilot.tools.bench_fire_metrics import FloatArray
from autopilot.tools.detection_truth import ScoredDetection, join_truth
from sim.world import Scenario, ScenarioError, load_scenario

DEMO_PLAN = "fire_survey_demo.plan"
DEMO_SCENARIO = "fire_survey.toml"
DEMO_POLYGON_NE_M: tuple[tuple[float, float], ...] = (
    (100.0, -400.0),
    (100.0, -200.0),
    (300.0, -200.0),
    (300.0, -400.0),
)
"""The demo plan's survey area (``hexsitl plan survey --polygon=100,-400;...``)."""
MAX_SIM_S = 1800.0
"""A flight not landed by then is stopped and reported as not completed."""


def demo_plan_path() -> Path:
    return Path(str(resources.files("gcs_scripts.missions").joinpath(DEMO_PLAN)))


def demo_scenario_path() -> Path:
    return Path(str(resources.files("sim.scenarios").joinpath(DEMO_SCENARIO)))


# ------------------------------------------------------------------------------ variants

_TABLE_RE = re.compile(r"^\s*\[")


def strip_degraded_tables(toml_text: str) -> str:
    """The scenario text without its ``[[gps_degraded]]`` tables (each runs to the next
    table header); comments and everything else are kept."""
    out: list[str] = []
    skipping = False
    for line in toml_text.splitlines(keepends=True):
        if _TABLE_RE.match(line):
            skipping = line.strip().replace(" ", "") == "[[gps_degraded]]"
        if not skipping:
            out.append(line)
    return "".join(out)


def open_variant(scenario: Scenario, path: Path, out_dir: Path) -> tuple[Scenario, Path]:
    """``scenario`` with no GPS-degraded area, and a TOML file of it in ``out_dir`` (the
    flight report reads the map from run.json's scenario path, which must not draw the strip).
    """
    open_sc = replace(scenario, degraded_areas=())
    out_dir.mkdir(parents=True, exist_ok=True)
    dst = out_dir / f"{path.stem}_open.toml"
    dst.write_text(strip_degraded_tables(path.read_text(encoding="utf-8")), encoding="utf-8")
    try:
        written = load_scenario(dst)
    except ScenarioError as exc:  # pragma: no cover - the shipped file always parses
        raise ConfigError(f"--scenario: its open variant does not load: {exc}") from None
    if written != open_sc:
        raise ConfigError(f"--scenario: {dst} differs from the scenario without degraded areas")
    return open_sc, dst


@dataclass(frozen=True)
class Flight:
    """What one headless flight left behind."""

    log: dict[str, FloatArray]
    records: tuple[ScoredDetection, ...]
    """The stack's detection records joined with the simulator's truth of each hot spot."""
    est_eph_m: FloatArray
    """The estimate's eph at every log row (the flight log does not keep it)."""
    sim_s: float
    wall_s: float
    landed: bool
    ignition_s: float
    announced: tuple[tuple[float, int], ...] | None = None
    """(time s, id) of every "Fire N at ..." the vehicle sent (None: not recorded)."""
    merge_log: tuple[tuple[float, int, tuple[int, ...]], ...] = ()
    """(time s, survivor, merged ids) of every merge the ground station was told of."""
    confirmed_ids: frozenset[int] | None = None
    """Ids of the tracks confirmed at the end (None: count detections instead)."""


def fly(
    scenario: Scenario,
    scenario_path: Path,
    plan: Path,
    seed: int,
    *,
    log_dir: Path | None = None,
    max_sim_s: float = MAX_SIM_S,
    clock: Callable[[], float] = time.perf_counter,
) -> Flight:
    """Fly ``plan`` headless with auto-start until landed and disarmed (or ``max_sim_s``);
    write the logs to ``log_dir`` when given. ``clock`` times the flight (wall seconds)."""
    from autopilot.sitl.vehicle import Vehicle, VehicleConfig

    cfg = VehicleConfig(
        home=scenario.home,
        seed=seed,
        auto_start=True,
        scenario=scenario,
        scenario_path=scenario_path,
    )
    v = Vehicle(cfg)
    v.preload_plan(plan)
    rows = v.log.rows
    eph: list[float] = []
    end_us = round(max_sim_s * 1e6)
    tick = v.tick
    t0 = clock()
    while not v.landed_and_disarmed and v.now_us < end_us:
        tick()
        if len(rows) != len(eph):  # a new outer-tick row: keep the estimate's eph with it
            eph.append(v.estimate.eph_m)
    wall = clock() - t0
    if log_dir is not None:
        v.save_logs(log_dir)
    arr = v.log.as_array()
    fire = scenario.fire
    ign = min((i.time_s for i in fire.ignitions), default=math.nan) if fire else math.nan
    return Flight(
        log={c: arr[:, i] for i, c in enumerate(COLUMNS)},
        records=tuple(join_truth(v.payload.tracker.records, v.payload_sim.truth)),
        est_eph_m=np.asarray(eph, dtype=float),
        sim_s=v.now_us * 1e-6,
        wall_s=wall,
        landed=v.landed_and_disarmed,
        ignition_s=ign,
        announced=tuple(v.payload.tracker.announced),
        merge_log=tuple(v.payload.tracker.merge_log),
        confirmed_ids=frozenset(t.track_id for t in v.payload.tracker.confirmed_tracks),
    )
