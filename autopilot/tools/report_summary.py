"""The flight report's numbers: how long, how far, how well tracked, what GNSS had, what
was detected and how far off it was.

Everything is computed from :class:`autopilot.tools.report_inputs.ReportInputs` with numpy on
whole columns. Detection error is set against where the vehicle was and what its receiver
reported at the moment of the detection, because the issue's claim to show is that the
error grows in a GNSS-degraded area: the camera geolocates with the *estimated* position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from autopilot.commander.px4_modes import decode_custom_mode, mode_from_main_sub
from autopilot.tools.report_inputs import BURNED, BURNING, Detections, ReportInputs
from sim.world import Scenario

FIX_3D = 3
NO_FIX_EPH_M = 100.0
"""An eph at or above this is a receiver saying "no fix" (it sends 999), not an error."""


@dataclass(frozen=True, slots=True)
class DetectionStats:
    count: int
    false_alarms: int
    first_s: float
    """Time of the first detection that is not a false alarm (NaN: none)."""
    first_any_s: float
    error_mean_m: float
    error_max_m: float
    tracks: int
    """Distinct track_id values >= 0."""
    error_mean_degraded_m: float
    """Mean error of detections made while the vehicle was inside a GPS-degraded area."""
    error_mean_open_m: float
    count_degraded: int


@dataclass(frozen=True, slots=True)
class Summary:
    log_s: float
    flight_s: float
    """Time armed."""
    distance_m: float
    """Horizontal path length of the truth while armed."""
    max_alt_m: float
    track_err_mean_m: float
    """Horizontal |truth - position setpoint| while airborne with a setpoint."""
    track_err_max_m: float
    alt_err_max_m: float
    est_err_mean_m: float
    """Horizontal |estimate - truth| while airborne."""
    est_err_max_m: float
    landing_from_home_m: float
    sats_min: int
    eph_max_m: float
    """Largest eph with a 3D fix (NaN: never a fix)."""
    no_fix_s: float
    """Time airborne without a 3D fix."""
    degraded_s: float
    """Time airborne inside a GPS-degraded area."""
    modes: tuple[str, ...]
    """Flight modes in order of first appearance."""
    detections: DetectionStats | None
    fire_start_s: float
    """Earliest arrival time of the fire (NaN: no fire file or nothing burns)."""
    fire_burned_m2: float
    """Burning + burned area at the last snapshot."""


def mode_label(value: float) -> str:
    mode = mode_from_main_sub(*decode_custom_mode(int(value)))
    return mode.label if mode is not None else str(int(value))


def _masked_stats(x: np.ndarray) -> tuple[float, float]:
    x = x[np.isfinite(x)]
    return (float(np.mean(x)), float(np.max(x))) if x.size else (math.nan, math.nan)


def in_degraded_area(scenario: Scenario, n_m: np.ndarray, e_m: np.ndarray) -> np.ndarray:
    """Boolean per point: inside any GPS-degraded area of the scenario."""
    out = np.zeros(n_m.shape, dtype=bool)
    for area in scenario.degraded_areas:
        out |= shapely.contains_xy(Polygon(area.polygon_ne_m), n_m, e_m)  # x = north
    return out


def vehicle_at(log: dict[str, np.ndarray], name: str, t_s: np.ndarray) -> np.ndarray:
    """A log column linearly interpolated at the times ``t_s``."""
    return np.interp(t_s, log["time_s"], log[name])


def summarize(inputs: ReportInputs) -> Summary:
    lg = inputs.log
    t = lg["time_s"]
    dt = np.diff(t, append=t[-1])
    armed = lg["armed"] > 0.5
    if not np.any(armed):
        armed = np.ones_like(armed)  # a log that never armed (a replay): measure all of it
    air = (lg["on_ground"] < 0.5) & armed
    n, e = lg["n_m"], lg["e_m"]
    step = np.hypot(np.diff(n), np.diff(e))
    distance = float(np.sum(step[armed[:-1] & armed[1:]]))
    has_sp = air & np.isfinite(lg["sp_n_m"]) & np.isfinite(lg["sp_e_m"])
    terr = np.where(has_sp, np.hypot(n - lg["sp_n_m"], e - lg["sp_e_m"]), np.nan)
    aerr = np.where(air & np.isfinite(lg["sp_d_m"]), np.abs(lg["d_m"] - lg["sp_d_m"]), np.nan)
    eerr = np.where(air, np.hypot(lg["est_n_m"] - n, lg["est_e_m"] - e), np.nan)
    fixed = lg["gnss_fix_type"] >= FIX_3D
    eph = lg["gnss_eph_m"]
    eph_ok = eph[fixed & np.isfinite(eph) & (eph < NO_FIX_EPH_M)]
    sats = lg["gnss_satellites"][air] if np.any(air) else lg["gnss_satellites"]
    deg = in_degraded_area(inputs.scenario, n, e)
    tm, tx = _masked_stats(terr)
    em, ex = _masked_stats(eerr)
    fire_start, burned = math.nan, math.nan
    if inputs.fire is not None:
        arr = inputs.fire.arrival_s[np.isfinite(inputs.fire.arrival_s)]
        fire_start = float(np.min(arr)) if arr.size else math.nan
        burned = float(inputs.fire.area_m2(BURNING)[-1] + inputs.fire.area_m2(BURNED)[-1])
    return Summary(
        log_s=float(t[-1] - t[0]),
        flight_s=float(np.sum(dt[armed])),
        distance_m=distance,
        max_alt_m=float(np.max(-lg["d_m"])),
        track_err_mean_m=tm,
        track_err_max_m=tx,
        alt_err_max_m=_masked_stats(aerr)[1],
        est_err_mean_m=em,
        est_err_max_m=ex,
        landing_from_home_m=float(math.hypot(n[-1], e[-1])),
        sats_min=int(np.min(sats)),
        eph_max_m=float(np.max(eph_ok)) if eph_ok.size else math.nan,
        no_fix_s=float(np.sum(dt[air & ~fixed])),
        degraded_s=float(np.sum(dt[air & deg])),
        modes=tuple(mode_label(m) for m in dict.fromkeys(lg["custom_mode"][armed].tolist())),
        detections=None if inputs.detections is None else detection_stats(inputs),
        fire_start_s=fire_start,
        fire_burned_m2=burned,
    )


def detections_in_degraded(inputs: ReportInputs, dets: Detections) -> np.ndarray:
    """Per detection: was the vehicle inside a GPS-degraded area when it was made?"""
    t = dets["time_s"]
    return in_degraded_area(
        inputs.scenario, vehicle_at(inputs.log, "n_m", t), vehicle_at(inputs.log, "e_m", t)
    )


def detection_stats(inputs: ReportInputs) -> DetectionStats:
    dets = inputs.detections
    assert dets is not None
    fa = dets.false_alarm
    err = dets.error_m
    t = dets["time_s"]
    real = ~fa
    deg = detections_in_degraded(inputs, dets)
    mean, mx = _masked_stats(err)
    ids = dets["track_id"]
    return DetectionStats(
        count=len(dets),
        false_alarms=int(np.count_nonzero(fa)),
        first_s=float(t[real][0]) if np.any(real) else math.nan,
        first_any_s=float(t[0]) if t.size else math.nan,
        error_mean_m=mean,
        error_max_m=mx,
        tracks=int(np.unique(ids[np.isfinite(ids) & (ids >= 0)]).size),
        error_mean_degraded_m=_masked_stats(err[deg])[0],
        error_mean_open_m=_masked_stats(err[~deg])[0],
        count_degraded=int(np.count_nonzero(deg & real)),
    )
