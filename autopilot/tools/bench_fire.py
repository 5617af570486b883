"""``hexsitl bench fire``: the demo's fire survey flown headless, with and without GNSS trouble.

Each run is a :class:`~autopilot.sitl.vehicle.Vehicle` in-process (as ``hexsitl run --speedup max
--auto-start --mission`` would fly it, with no client): the demo's lawnmower
(gcs_scripts/missions/fire_survey_demo.plan, 200 m x 200 m at 40 m and 8 m/s) over the fire
scenario (sim/scenarios/fire_survey.toml, ignition at (200, -300) at t = 0), in two
variants with the same seeds:

* ``degraded``: the scenario as shipped, whose GPS-degraded strip (n 100..450, e -350..-220,
  2.5 m extra receiver error) contains the ignition;
* ``open``: the same scenario with no degraded area (``degraded_areas=()``).

The receiver's error is a 30 s Gauss-Markov process whose *unit* draws do not depend on
the area (sim/gnss_receiver.py): the same seed gives the same error shape, only scaled up
inside the strip, so the two variants are a paired comparison.

Per run: time to the first fire detection and to the first confirmed fire track (after
take-off and after ignition), counts, the detection position error against the true cell
(mean, median, p95, max), the estimate's own eph and its true horizontal error at each
detection, the geolocation residual |(reported - true cell) - (estimate - truth)| (what is
left once the position error is taken out: heading and height error), camera coverage of
the survey polygon achieved (autopilot/tools/coverage.py) vs planned, sim and wall time. Each run's
log directory and flight report go under ``--out``. Docs: docs/fire_detection.md.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from shapely.geometry import Polygon

from autopilot.lib.config_error import ConfigError
from autopilot.sitl.flight_log import COLUMNS
from autopilot.tools.coverage import achieved_coverage, planned_coverage, survey_lines
from autopilot.tools.detection_truth import ScoredDetection, join_truth
from autopilot.tools.eph_honesty import eph_honesty
from sim.world import Scenario, ScenarioError, load_scenario

FloatArray = npt.NDArray[np.float64]
Log = Mapping[str, FloatArray]

DEMO_PLAN = "fire_survey_demo.plan"
DEMO_SCENARIO = "fire_survey.toml"
DEMO_POLYGON_NE_M: tuple[tuple[float, float], ...] = (
    (100.0, -400.0),
    (100.0, -200.0),
    (300.0, -200.0),
    (300.0, -400.0),
)
"""The demo plan's survey area (``hexsitl plan survey --polygon=100,-400;...``)."""
VARIANTS = ("degraded", "open")
MAX_SIM_S = 1800.0
"""A flight not landed by then is stopped and reported as not completed."""
CONFIRM_COUNT = 2
"""Detections that confirm a track (autopilot.payload.fire_detection.DetectionTracker default)."""
_TIME_TOL_S = 1e-3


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


# ------------------------------------------------------------------------------- metrics


@dataclass(frozen=True, slots=True)
class ErrorStats:
    count: int
    mean_m: float
    median_m: float
    p95_m: float
    max_m: float


def error_stats(errors_m: Sequence[float] | FloatArray) -> ErrorStats:
    """Mean, median, 95th percentile (linear interpolation) and max of the finite values."""
    x = np.asarray(errors_m, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return ErrorStats(0, math.nan, math.nan, math.nan, math.nan)
    return ErrorStats(
        int(x.size),
        float(np.mean(x)),
        float(np.median(x)),
        float(np.percentile(x, 95.0)),
        float(np.max(x)),
    )


def takeoff_time_s(log: Log) -> float:
    """First row armed and off the ground (NaN: never)."""
    air = np.flatnonzero((log["armed"] > 0.5) & (log["on_ground"] < 0.5))
    return float(log["time_s"][air[0]]) if air.size else math.nan


def first_detection_s(records: Sequence[ScoredDetection]) -> float:
    """Time of the first detection that is a fire, not a false alarm (NaN: none)."""
    return min((r.time_s for r in records if not r.false_alarm), default=math.nan)


def first_confirmed_fire_s(
    records: Sequence[ScoredDetection], confirm_count: int = CONFIRM_COUNT
) -> float:
    """When the first track holding a real fire detection reached ``confirm_count``
    detections: the time the vehicle reports "Fire N at ..." (NaN: never)."""
    by_track: dict[int, list[ScoredDetection]] = {}
    for r in sorted(records, key=lambda r: r.time_s):
        by_track.setdefault(r.track_id, []).append(r)
    times = [
        rs[confirm_count - 1].time_s
        for rs in by_track.values()
        if len(rs) >= confirm_count and any(not r.false_alarm for r in rs)
    ]
    return min(times, default=math.nan)


@dataclass(frozen=True, slots=True)
class TrackCounts:
    detections: int
    """Detections of a real fire."""
    false_alarms: int
    """Detections of no fire (sun-warmed ground)."""
    tracks: int
    """Confirmed tracks (>= confirm_count detections) holding a real fire detection."""
    false_tracks: int
    """Confirmed tracks made only of false alarms: what the ground station wrongly hears."""


def track_counts(
    records: Sequence[ScoredDetection], confirm_count: int = CONFIRM_COUNT
) -> TrackCounts:
    by_track: dict[int, list[bool]] = {}
    for r in records:
        by_track.setdefault(r.track_id, []).append(r.false_alarm)
    confirmed = [fa for fa in by_track.values() if len(fa) >= confirm_count]
    false_tracks = sum(1 for fa in confirmed if all(fa))
    n_false = sum(1 for r in records if r.false_alarm)
    return TrackCounts(len(records) - n_false, n_false, len(confirmed) - false_tracks, false_tracks)


@dataclass(frozen=True)
class DetectionGeometry:
    """The real fire detections of a run, each joined with the log row it was made at."""

    time_s: FloatArray
    error_ne_m: FloatArray
    """(k, 2) reported - true cell centre."""
    est_error_ne_m: FloatArray
    """(k, 2) estimated - true vehicle position at the detection."""
    est_eph_m: FloatArray
    """The estimate's own eph at the detection."""
    receiver_eph_m: FloatArray
    """The GNSS receiver's eph of the fix in use."""
    vehicle_ne_m: FloatArray
    """(k, 2) true vehicle position."""

    @property
    def error_m(self) -> FloatArray:
        return np.hypot(self.error_ne_m[:, 0], self.error_ne_m[:, 1])

    @property
    def est_error_m(self) -> FloatArray:
        return np.hypot(self.est_error_ne_m[:, 0], self.est_error_ne_m[:, 1])

    @property
    def residual_m(self) -> FloatArray:
        """|(reported - true) - (estimate - truth)|: the part a position error does not
        explain (heading error x ground range, height error x ground range / height)."""
        d = self.error_ne_m - self.est_error_ne_m
        return np.hypot(d[:, 0], d[:, 1])

    def inside(self, polygons: Sequence[Polygon]) -> npt.NDArray[np.bool_]:
        """Per detection: the vehicle was inside one of ``polygons`` ((n, e) coordinates)."""
        import shapely

        out = np.zeros(self.time_s.shape, dtype=bool)
        for p in polygons:
            out |= shapely.contains_xy(p, self.vehicle_ne_m[:, 0], self.vehicle_ne_m[:, 1])
        return out


def join_detections(
    records: Sequence[ScoredDetection], log: Log, est_eph_m: FloatArray
) -> DetectionGeometry:
    """Match each real fire detection to the log row with its time (the payload runs in the
    outer tick that logs the row). ``est_eph_m`` has one value per log row. Raises
    ValueError when a detection has no row within 1 ms."""
    real = [r for r in records if not r.false_alarm]
    t_log = log["time_s"]
    if est_eph_m.shape != t_log.shape:
        raise ValueError("est_eph_m needs one value per log row")
    t = np.array([r.time_s for r in real], dtype=float)
    idx = np.clip(np.searchsorted(t_log, t - _TIME_TOL_S), 0, max(t_log.size - 1, 0))
    if t.size and (t_log.size == 0 or np.any(np.abs(t_log[idx] - t) > _TIME_TOL_S)):
        raise ValueError("a detection has no flight-log row at its time")
    rep = np.array([(r.reported_n_m, r.reported_e_m) for r in real], dtype=float).reshape(-1, 2)
    tru = np.array([(r.true_n_m, r.true_e_m) for r in real], dtype=float).reshape(-1, 2)
    veh = np.column_stack((log["n_m"][idx], log["e_m"][idx]))
    est = np.column_stack((log["est_n_m"][idx], log["est_e_m"][idx]))
    return DetectionGeometry(
        time_s=t,
        error_ne_m=rep - tru,
        est_error_ne_m=est - veh,
        est_eph_m=est_eph_m[idx],
        receiver_eph_m=log["gnss_eph_m"][idx],
        vehicle_ne_m=veh,
    )


def _mean(x: FloatArray) -> float:
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if x.size else math.nan


# ------------------------------------------------------------------------------- flights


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
    )


@dataclass(frozen=True)
class RunResult:
    variant: str
    seed: int
    landed: bool
    takeoff_s: float
    first_detection_after_takeoff_s: float
    first_detection_after_ignition_s: float
    first_confirmed_after_takeoff_s: float
    first_confirmed_after_ignition_s: float
    detections: int
    false_alarms: int
    tracks: int
    false_tracks: int
    error: ErrorStats
    """Detection position error vs the true cell, m."""
    error_in_degraded: ErrorStats
    """The same, for detections made with the vehicle inside the scenario's degraded areas
    (the shipped areas, in both variants: same place, with or without the extra error)."""
    error_outside_degraded: ErrorStats
    est_eph_at_detection_mean_m: float
    """The estimate's own eph at the detections (what the vehicle believes)."""
    est_error_at_detection: ErrorStats
    """|estimate - truth| horizontal at the detections (what it really was)."""
    receiver_eph_at_detection_mean_m: float
    residual: ErrorStats
    """|(reported - true) - (estimate - truth)| at the detections, m."""
    eph_ratio_median: float
    """Median over the flight of |estimate - truth| / eph (tools/eph_honesty.py)."""
    eph_within_2x: float
    """Fraction of the flight with |estimate - truth| < 2 eph."""
    coverage_achieved: float
    coverage_planned: float
    sim_s: float
    wall_s: float
    log_dir: str | None = None
    report: str | None = None

    def to_json(self) -> dict[str, Any]:
        return _json_safe(asdict(self))


def score_flight(
    variant: str,
    seed: int,
    flight: Flight,
    area: Polygon,
    planned: float,
    degraded: Sequence[Polygon],
) -> RunResult:
    """The run's figures from its flight (pure: no simulation)."""
    g = join_detections(flight.records, flight.log, flight.est_eph_m)
    inside = g.inside(degraded)
    err = g.error_m
    tk = takeoff_time_s(flight.log)
    t_det = first_detection_s(flight.records)
    t_conf = first_confirmed_fire_s(flight.records)
    counts = track_counts(flight.records)
    cov = achieved_coverage(flight.log, area)
    honesty = eph_honesty(flight.log, flight.est_eph_m)
    return RunResult(
        variant=variant,
        seed=seed,
        landed=flight.landed,
        takeoff_s=tk,
        first_detection_after_takeoff_s=t_det - tk,
        first_detection_after_ignition_s=t_det - flight.ignition_s,
        first_confirmed_after_takeoff_s=t_conf - tk,
        first_confirmed_after_ignition_s=t_conf - flight.ignition_s,
        detections=counts.detections,
        false_alarms=counts.false_alarms,
        tracks=counts.tracks,
        false_tracks=counts.false_tracks,
        error=error_stats(err),
        error_in_degraded=error_stats(err[inside]),
        error_outside_degraded=error_stats(err[~inside]),
        est_eph_at_detection_mean_m=_mean(g.est_eph_m),
        est_error_at_detection=error_stats(g.est_error_m),
        receiver_eph_at_detection_mean_m=_mean(g.receiver_eph_m),
        residual=error_stats(g.residual_m),
        eph_ratio_median=honesty.median_error_over_eph,
        eph_within_2x=honesty.within_2eph_fraction,
        coverage_achieved=cov.fraction,
        coverage_planned=planned,
        sim_s=flight.sim_s,
        wall_s=flight.wall_s,
    )


# ----------------------------------------------------------------------------- summaries


def _json_safe(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    return x


def _median(values: Sequence[float]) -> float:
    v = [x for x in values if math.isfinite(x)]
    return float(statistics.median(v)) if v else math.nan


@dataclass(frozen=True)
class VariantSummary:
    variant: str
    runs: int
    landed: int
    first_detection_after_takeoff_s: float
    """Median over runs."""
    first_detection_after_ignition_s: float
    first_confirmed_after_takeoff_s: float
    first_confirmed_after_ignition_s: float
    detections_per_run: float
    false_alarms_per_run: float
    tracks_per_run: float
    false_tracks_per_run: float
    error: ErrorStats
    """Pooled over every real detection of every run."""
    error_run_means_m: tuple[float, ...]
    est_eph_at_detection_m: float
    """Mean over runs of the per-run mean."""
    est_error_at_detection_m: float
    receiver_eph_at_detection_m: float
    residual: ErrorStats
    """Pooled residual statistics."""
    eph_ratio_median: float
    """Median over runs of the per-run median |estimate - truth| / eph."""
    eph_within_2x: float
    """Mean over runs of the fraction of the flight with |estimate - truth| < 2 eph."""
    coverage_achieved: float
    """Mean over runs."""
    coverage_planned: float
    sim_s: float
    wall_s: float
    """Mean over runs."""

    def to_json(self) -> dict[str, Any]:
        return _json_safe(asdict(self))


def summarize_variant(
    variant: str, runs: Sequence[RunResult], errors: FloatArray, residuals: FloatArray
) -> VariantSummary:
    """Medians of the times, means of the counts, pooled error statistics."""
    k = max(len(runs), 1)

    def med(name: str) -> float:
        return _median([float(getattr(r, name)) for r in runs])

    def mean(values: Sequence[float]) -> float:
        v = [x for x in values if math.isfinite(x)]
        return float(np.mean(v)) if v else math.nan

    return VariantSummary(
        variant=variant,
        runs=len(runs),
        landed=sum(1 for r in runs if r.landed),
        first_detection_after_takeoff_s=med("first_detection_after_takeoff_s"),
        first_detection_after_ignition_s=med("first_detection_after_ignition_s"),
        first_confirmed_after_takeoff_s=med("first_confirmed_after_takeoff_s"),
        first_confirmed_after_ignition_s=med("first_confirmed_after_ignition_s"),
        detections_per_run=sum(r.detections for r in runs) / k,
        false_alarms_per_run=sum(r.false_alarms for r in runs) / k,
        tracks_per_run=sum(r.tracks for r in runs) / k,
        false_tracks_per_run=sum(r.false_tracks for r in runs) / k,
        error=error_stats(errors),
        error_run_means_m=tuple(r.error.mean_m for r in runs),
        est_eph_at_detection_m=mean([r.est_eph_at_detection_mean_m for r in runs]),
        est_error_at_detection_m=mean([r.est_error_at_detection.mean_m for r in runs]),
        receiver_eph_at_detection_m=mean([r.receiver_eph_at_detection_mean_m for r in runs]),
        residual=error_stats(residuals),
        eph_ratio_median=med("eph_ratio_median"),
        eph_within_2x=mean([r.eph_within_2x for r in runs]),
        coverage_achieved=mean([r.coverage_achieved for r in runs]),
        coverage_planned=mean([r.coverage_planned for r in runs]),
        sim_s=mean([r.sim_s for r in runs]),
        wall_s=mean([r.wall_s for r in runs]),
    )


def format_table(summaries: Sequence[VariantSummary]) -> str:
    """One column per variant, one row per figure."""

    def f(x: float, spec: str = ".1f") -> str:
        return "-" if not math.isfinite(x) else format(x, spec)

    rows: list[tuple[str, Callable[[VariantSummary], str]]] = [
        ("runs (landed)", lambda s: f"{s.runs} ({s.landed})"),
        ("first detection after take-off, s", lambda s: f(s.first_detection_after_takeoff_s)),
        ("first detection after ignition, s", lambda s: f(s.first_detection_after_ignition_s)),
        ("first confirmed fire after take-off, s", lambda s: f(s.first_confirmed_after_takeoff_s)),
        (
            "first confirmed fire after ignition, s",
            lambda s: f(s.first_confirmed_after_ignition_s),
        ),
        ("fire detections per run", lambda s: f(s.detections_per_run)),
        ("confirmed fire tracks per run", lambda s: f(s.tracks_per_run)),
        ("false-alarm detections per run", lambda s: f(s.false_alarms_per_run)),
        ("false tracks per run", lambda s: f(s.false_tracks_per_run)),
        ("detection error mean, m", lambda s: f(s.error.mean_m, ".2f")),
        ("detection error median, m", lambda s: f(s.error.median_m, ".2f")),
        ("detection error p95, m", lambda s: f(s.error.p95_m, ".2f")),
        ("detection error max, m", lambda s: f(s.error.max_m, ".2f")),
        (
            "  per-run means, m",
            lambda s: " ".join(f(x, ".2f") for x in s.error_run_means_m),
        ),
        ("estimate's eph at detection, m", lambda s: f(s.est_eph_at_detection_m, ".2f")),
        ("|estimate - truth| at detection, m", lambda s: f(s.est_error_at_detection_m, ".2f")),
        ("receiver eph at detection, m", lambda s: f(s.receiver_eph_at_detection_m, ".2f")),
        ("flight |estimate - truth| / eph, median", lambda s: f(s.eph_ratio_median, ".2f")),
        ("flight share with error < 2 eph, %", lambda s: f(100.0 * s.eph_within_2x)),
        ("geolocation residual mean, m", lambda s: f(s.residual.mean_m, ".2f")),
        ("geolocation residual p95, m", lambda s: f(s.residual.p95_m, ".2f")),
        ("coverage achieved, %", lambda s: f(100.0 * s.coverage_achieved)),
        ("coverage planned, %", lambda s: f(100.0 * s.coverage_planned)),
        ("sim time per run, s", lambda s: f(s.sim_s)),
        ("wall time per run, s", lambda s: f(s.wall_s)),
    ]
    width = max(len(name) for name, _ in rows)
    head = " " * width + "".join(f"  {s.variant:>14}" for s in summaries)
    lines = [head]
    for name, get in rows:
        lines.append(name.ljust(width) + "".join(f"  {get(s):>14}" for s in summaries))
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- runs


@dataclass(frozen=True)
class BenchResult:
    runs: tuple[RunResult, ...]
    summaries: tuple[VariantSummary, ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "summaries": [s.to_json() for s in self.summaries],
            "runs": [r.to_json() for r in self.runs],
        }


def run_bench(
    seeds: Sequence[int],
    out_dir: Path | None,
    *,
    scenario_path: Path | None = None,
    plan: Path | None = None,
    area: Polygon | None = None,
    variants: Sequence[str] = VARIANTS,
    report: bool = True,
    max_sim_s: float = MAX_SIM_S,
    say: Callable[[str], None] = lambda line: None,
) -> BenchResult:
    """Fly every (variant, seed); logs and reports under ``out_dir`` (None: none, and the
    open variant's scenario file goes to a temporary directory)."""
    import tempfile

    from autopilot.sitl.qgc_plan import PlanError, load_plan

    sc_path = scenario_path if scenario_path is not None else demo_scenario_path()
    plan_path = plan if plan is not None else demo_plan_path()
    shipped = load_scenario(sc_path)
    poly = area if area is not None else Polygon(DEMO_POLYGON_NE_M)
    # the demo plan's waypoints pair into lines (the lawnmower's own coverage figure);
    # another plan may hold detours around no-fly zones, so all its legs are counted
    lines = survey_lines(load_plan(plan_path).get(0, ()), shipped.home, legs=plan is not None)
    planned = planned_coverage(lines.lines_ne_m, lines.swath_width_m(), poly)
    degraded = [Polygon(a.polygon_ne_m) for a in shipped.degraded_areas]
    runs: list[RunResult] = []
    summaries: list[VariantSummary] = []
    with tempfile.TemporaryDirectory() as tmp:
        base = out_dir if out_dir is not None else Path(tmp)
        for variant in variants:
            if variant == "degraded":
                sc, path = shipped, sc_path
            else:
                sc, path = open_variant(shipped, sc_path, base)
            v_runs: list[RunResult] = []
            errs: list[FloatArray] = []
            resid: list[FloatArray] = []
            for seed in seeds:
                log_dir = out_dir / variant / f"seed{seed}" if out_dir is not None else None
                try:
                    flight = fly(sc, path, plan_path, seed, log_dir=log_dir, max_sim_s=max_sim_s)
                except PlanError as exc:
                    raise ConfigError(f"--plan: the vehicle refuses it: {exc}") from None
                res = score_flight(variant, seed, flight, poly, planned, degraded)
                g = join_detections(flight.records, flight.log, flight.est_eph_m)
                errs.append(g.error_m)
                resid.append(g.residual_m)
                page = None
                if log_dir is not None:
                    np.savez_compressed(
                        log_dir / "estimate_eph.npz",
                        time_s=flight.log["time_s"],
                        eph_m=flight.est_eph_m,
                    )
                    if report:
                        from autopilot.tools.report import write_report

                        page = write_report(log_dir)
                    res = replace(res, log_dir=str(log_dir), report=str(page) if page else None)
                    (log_dir / "bench_fire_run.json").write_text(
                        json.dumps(res.to_json(), indent=2) + "\n"
                    )
                say(
                    f"{variant} seed {seed}: {res.detections} detections, error mean "
                    f"{res.error.mean_m:.2f} m, {res.sim_s:.0f} s sim in {res.wall_s:.1f} s wall"
                )
                v_runs.append(res)
            runs += v_runs
            e = np.concatenate(errs) if errs else np.zeros(0)
            r = np.concatenate(resid) if resid else np.zeros(0)
            summaries.append(summarize_variant(variant, v_runs, e, r))
    result = BenchResult(tuple(runs), tuple(summaries))
    if out_dir is not None:
        (out_dir / "bench_fire.json").write_text(json.dumps(result.to_json(), indent=2) + "\n")
    return result


# ----------------------------------------------------------------------------------- CLI


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Fly the demo fire survey headless on the fire scenario as shipped (fire inside the "
        "GPS-degraded strip) and without the strip, over several seeds, and compare time to "
        "detection, detection error and coverage."
    )
    parser.add_argument("--runs", type=int, default=3, help="seeds 0..N-1 (default 3)")
    parser.add_argument(
        "--seeds", type=int, nargs="+", default=None, help="these seeds instead of --runs"
    )
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("hexsitl-bench-fire"),
        help="log directories and reports: OUT/VARIANT/seedN (default hexsitl-bench-fire)",
    )
    parser.add_argument(
        "--variants",
        default=",".join(VARIANTS),
        help="comma-separated: degraded (as shipped), open (no degraded area)",
    )
    parser.add_argument(
        "--plan",
        type=Path,
        default=None,
        help="a lawnmower .plan from 'hexsitl plan survey' (default: the demo's)",
    )
    parser.add_argument(
        "--polygon",
        default=None,
        help="N,E;N,E;... the plan's survey area for coverage (default: the demo's)",
    )
    parser.add_argument("--no-report", action="store_true", help="logs only, no flight reports")
    parser.add_argument(
        "--max-sim-s", type=float, default=MAX_SIM_S, help="stop a flight after this sim time"
    )


def parse_polygon(text: str) -> Polygon:
    """``N,E;N,E;...`` (metres about home, at least three corners) as a valid polygon."""
    try:
        pts = [tuple(float(v) for v in p.split(",")) for p in text.split(";") if p.strip()]
    except ValueError:
        raise ConfigError(f"--polygon: {text!r} is not N,E;N,E;... numbers") from None
    if len(pts) < 3 or any(len(p) != 2 or not all(map(math.isfinite, p)) for p in pts):
        raise ConfigError(f"--polygon: {text!r} needs at least three N,E corners")
    poly = Polygon(pts)
    if not poly.is_valid or poly.area <= 0.0:
        raise ConfigError(f"--polygon: {text!r} is not a simple polygon with an area")
    return poly


def run(args: argparse.Namespace) -> int:
    if args.seeds is not None:
        seeds = list(args.seeds)
        if any(s < 0 for s in seeds):
            raise ConfigError("--seeds: seeds must be >= 0")
    else:
        if not 1 <= args.runs <= 100:
            raise ConfigError(f"--runs: {args.runs} must be within 1..100")
        seeds = list(range(args.runs))
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    bad = [v for v in variants if v not in VARIANTS]
    if bad or not variants:
        raise ConfigError(f"--variants: choose from {', '.join(VARIANTS)}, got {args.variants!r}")
    if not (math.isfinite(args.max_sim_s) and 60.0 <= args.max_sim_s <= 7200.0):
        raise ConfigError("--max-sim-s: must be within 60..7200 s")
    plan = args.plan
    if plan is not None and not plan.is_file():
        raise ConfigError(f"--plan: no such file {plan}")
    if (plan is None) != (args.polygon is None):
        raise ConfigError("--polygon: give it with --plan (the area the plan surveys)")
    area = parse_polygon(args.polygon) if args.polygon is not None else None
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out: cannot create {args.out}: {exc.strerror or exc}") from None
    say: Callable[[str], None] = (lambda line: None) if args.json else print
    result = run_bench(
        seeds,
        args.out,
        plan=plan,
        area=area,
        variants=variants,
        report=not args.no_report,
        max_sim_s=args.max_sim_s,
        say=say,
    )
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
        return 0
    print(f"hexsitl bench fire: seeds {', '.join(map(str, seeds))}; logs in {args.out}")
    print(format_table(result.summaries))
    return 0
