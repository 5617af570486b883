"""``hexsitl bench fire``'s metrics, pure functions of a run's detection records and flight log:
error statistics, the times to the first detection and the first confirmed fire, the
track counts, and each detection joined with the log row it was made at."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from shapely.geometry import Polygon

from autopilot.tools.detection_truth import ScoredDetection

FloatArray = npt.NDArray[np.float64]
Log = Mapping[str, FloatArray]

CONFIRM_COUNT = 2
"""Detections that confirm a track (autopilot.payload.fire_detection.DetectionTracker default)."""
_TIME_TOL_S = 1e-3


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


def final_id(track_id: int, merge_log: Sequence[tuple[float, int, tuple[int, ...]]]) -> int:
    """The id an announced track ended the flight as (through the tracker's merges)."""
    into = {gone: keep for _, keep, ids in merge_log for gone in ids}
    seen: set[int] = set()
    while track_id in into and track_id not in seen:
        seen.add(track_id)
        track_id = into[track_id]
    return track_id


def first_confirmed_fire_s(
    records: Sequence[ScoredDetection],
    confirm_count: int = CONFIRM_COUNT,
    announced: Sequence[tuple[float, int]] | None = None,
    merge_log: Sequence[tuple[float, int, tuple[int, ...]]] = (),
) -> float:
    """When the vehicle first reported "Fire N at ..." for a track holding a real fire
    detection (NaN: never). ``announced``: the tracker's (time, id) of each report; without
    it, when a track reached ``confirm_count`` detections (the rule before tracks needed
    several frames)."""
    if announced is not None:
        real = {r.track_id for r in records if not r.false_alarm}
        return min((t for t, i in announced if final_id(i, merge_log) in real), default=math.nan)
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
    """Confirmed tracks holding a real fire detection, at the end of the flight."""
    false_tracks: int
    """Confirmed tracks made only of false alarms: what the ground station wrongly hears."""


def track_counts(
    records: Sequence[ScoredDetection],
    confirm_count: int = CONFIRM_COUNT,
    confirmed_ids: frozenset[int] | None = None,
) -> TrackCounts:
    """Counts by final track id; a track is confirmed when the tracker said so
    (``confirmed_ids``), or, without them, when it holds ``confirm_count`` detections."""
    by_track: dict[int, list[bool]] = {}
    for r in records:
        by_track.setdefault(r.track_id, []).append(r.false_alarm)
    confirmed = [
        fa
        for i, fa in by_track.items()
        if (i in confirmed_ids if confirmed_ids is not None else len(fa) >= confirm_count)
    ]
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


def finite_mean(x: FloatArray) -> float:
    """Mean of the finite values (NaN: none)."""
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if x.size else math.nan
