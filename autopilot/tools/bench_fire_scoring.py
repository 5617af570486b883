"""``hexsitl bench fire``'s scores: one run's figures from its flight (:class:`RunResult`),
a variant's over its runs (:class:`VariantSummary`), and the table that compares variants."""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from shapely.geometry import Polygon

from autopilot.tools.bench_fire_flight import Flight
from autopilot.tools.bench_fire_metrics import (
    ErrorStats,
    FloatArray,
    error_stats,
    finite_mean,
    first_confirmed_fire_s,
    first_detection_s,
    join_detections,
    takeoff_time_s,
    track_counts,
)
from autopilot.tools.coverage import achieved_coverage
from autopilot.tools.eph_honesty import eph_honesty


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
    fires_announced: int = 0
    """"Fire N at ..." texts the vehicle sent (the ground station's count of fires)."""
    merges_reported: int = 0
    """Merge reports sent ("Fire 8 is Fire 4 ...")."""

    def to_json(self) -> dict[str, Any]:
        return json_safe(asdict(self))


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
    t_conf = first_confirmed_fire_s(
        flight.records, announced=flight.announced, merge_log=flight.merge_log
    )
    counts = track_counts(flight.records, confirmed_ids=flight.confirmed_ids)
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
        est_eph_at_detection_mean_m=finite_mean(g.est_eph_m),
        est_error_at_detection=error_stats(g.est_error_m),
        receiver_eph_at_detection_mean_m=finite_mean(g.receiver_eph_m),
        residual=error_stats(g.residual_m),
        eph_ratio_median=honesty.median_error_over_eph,
        eph_within_2x=honesty.within_2eph_fraction,
        coverage_achieved=cov.fraction,
        coverage_planned=planned,
        sim_s=flight.sim_s,
        wall_s=flight.wall_s,
        fires_announced=len(flight.announced or ()),
        merges_reported=len(flight.merge_log),
    )


# ----------------------------------------------------------------------------- summaries


def json_safe(x: Any) -> Any:
    """``x`` with every non-finite float as None (JSON has no NaN or inf)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_safe(v) for v in x]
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
    fires_announced_per_run: float = math.nan
    merges_reported_per_run: float = math.nan

    def to_json(self) -> dict[str, Any]:
        return json_safe(asdict(self))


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
        fires_announced_per_run=sum(r.fires_announced for r in runs) / k,
        merges_reported_per_run=sum(r.merges_reported for r in runs) / k,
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
        ('"Fire N" reports sent per run', lambda s: f(s.fires_announced_per_run)),
        ("merge reports sent per run", lambda s: f(s.merges_reported_per_run)),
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
