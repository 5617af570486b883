"""Scoring joins truth afterwards: the stack's detections.csv (what the vehicle made of each
hot spot) with the simulator's detections_truth.csv (what each hot spot really was), on
the key both carry, (frame time, hot-spot index).

The flight stack never holds the truth (autopilot/payload/fire_detection.py); only the
offline tools and the composition root see both files.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from autopilot.payload.fire_detection import DetectionRecord, load_detections_csv
from sim.thermal_camera import HotSpotTruth, load_truth_csv

DETECTIONS_FILE = "detections.csv"
TRUTH_FILE = "detections_truth.csv"


@dataclass(frozen=True, slots=True)
class ScoredDetection:
    """A stack detection record with the truth of its hot spot."""

    record: DetectionRecord
    false_alarm: bool
    """Not a fire (sun-warmed ground)."""
    true_n_m: float
    """The ground point the hot spot really is at."""
    true_e_m: float

    @property
    def time_s(self) -> float:
        return self.record.time_s

    @property
    def track_id(self) -> int:
        return self.record.track_id

    @property
    def reported_n_m(self) -> float:
        return self.record.reported_n_m

    @property
    def reported_e_m(self) -> float:
        return self.record.reported_e_m


def _key(time_s: float, hot_spot: int) -> tuple[int, int]:
    """Frame times are whole microseconds written at full precision: round to the us."""
    return round(time_s * 1e6), hot_spot


def join_truth(
    records: Iterable[DetectionRecord], truth: Iterable[HotSpotTruth]
) -> list[ScoredDetection]:
    """Each record with its hot spot's truth, in the records' order. Truth rows with no
    record (hot spots the stack could not geolocate) are left out. Raises ValueError when
    a record has no truth row (the files are not of the same flight)."""
    by_key = {_key(t.time_s, t.hot_spot): t for t in truth}
    out: list[ScoredDetection] = []
    for r in records:
        t = by_key.get(_key(r.time_s, r.hot_spot))
        if t is None:
            raise ValueError(
                f"detection at t={r.time_s!r} s hot spot {r.hot_spot} has no truth row"
            )
        out.append(ScoredDetection(r, t.false_alarm, t.true_n_m, t.true_e_m))
    return out


def load_scored(log_dir: Path) -> list[ScoredDetection]:
    """detections.csv joined with detections_truth.csv from a log directory."""
    return join_truth(
        load_detections_csv(log_dir / DETECTIONS_FILE), load_truth_csv(log_dir / TRUTH_FILE)
    )
