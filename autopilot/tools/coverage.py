"""How much of a survey area the thermal camera actually saw, and how much the plan meant to.

Achieved: the camera's ground footprint (:func:`sim.thermal_camera.footprint`, flat ground,
the earth-stabilised gimbal's pitch, nadir by default) from the *true* position and heading
in a flight log, sampled at the camera's frame rate while airborne (the payload takes frames
only then); the union of those footprints intersected with the area, over the area's area.
The log does not record the gimbal, so its pitch is an argument; the survey missions set it
to nadir, which is also the gimbal's power-on pitch.

Planned: the union of the plan's survey lines buffered to the nadir swath (flat ends), as
:func:`autopilot.tools.survey_patterns.lawnmower` reports its ``coverage_fraction``
(:func:`autopilot.tools.survey_patterns.swath_union`); the lines of a QGC plan written by
``hexsitl plan survey --pattern lawnmower`` are its waypoints taken in pairs.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MissionItem
from autopilot.tools import survey_patterns as sp
from sim.thermal_camera import CameraPose, ThermalCameraParams, footprint

PointNE = tuple[float, float]
Line = tuple[PointNE, PointNE]
GroundHeight = Callable[[float, float], float]
"""Ground height (m up from home's ground) at (north_m, east_m)."""

NADIR_RAD = -0.5 * math.pi
NAV_WAYPOINT = 16
_CAMERA_START = frozenset({206, 214, 2000})  # DO_SET_CAM_TRIGG_DIST / _INTERVAL, IMAGE_START
_CAMERA_STOP = 2001  # IMAGE_STOP_CAPTURE (206 / 214 with 0 also stop)


@dataclass(frozen=True)
class Coverage:
    """What the camera saw of an area."""

    fraction: float
    """Area of (union of footprints ∩ area) / area of the area, in [0, 1]."""
    covered: BaseGeometry
    """The union of footprints ∩ area."""
    frames: int
    """Footprints that went into the union (samples with ground in view)."""
    area_m2: float


def frame_rows(
    time_s: npt.NDArray[np.float64], airborne: npt.NDArray[np.bool_], interval_s: float
) -> npt.NDArray[np.intp]:
    """Indices of the log rows at which a camera taking a frame every ``interval_s`` while
    ``airborne`` would have fired: the first airborne row of every interval-long slot,
    slots counted from the first airborne row."""
    if not interval_s > 0.0:
        raise ValueError(f"frame interval {interval_s:g} s must be > 0")
    rows = np.flatnonzero(airborne)
    if rows.size == 0:
        return rows
    slot = np.floor((time_s[rows] - time_s[rows[0]]) / interval_s + 1e-9).astype(np.int64)
    first = np.concatenate(([True], slot[1:] != slot[:-1]))
    return rows[first]


def camera_footprints(
    log: Mapping[str, npt.NDArray[np.float64]],
    camera: ThermalCameraParams | None = None,
    *,
    pitch_rad: float = NADIR_RAD,
    ground_up_m: GroundHeight | float = 0.0,
    interval_s: float | None = None,
) -> list[Polygon]:
    """The footprint of every frame of a flight log (columns time_s, n_m, e_m, d_m, yaw_rad,
    armed, on_ground; autopilot/sitl/flight_log.py), every ``interval_s`` (default: the
    camera's frame interval) while armed and off the ground."""
    cam = camera if camera is not None else ThermalCameraParams()
    dt = interval_s if interval_s is not None else cam.frame_interval_us * 1e-6
    airborne = (log["armed"] > 0.5) & (log["on_ground"] < 0.5)
    idx = frame_rows(log["time_s"], airborne, dt)
    ground = ground_up_m if callable(ground_up_m) else None
    flat = 0.0 if callable(ground_up_m) else float(ground_up_m)
    out: list[Polygon] = []
    for n, e, d, yaw in zip(
        log["n_m"][idx].tolist(),
        log["e_m"][idx].tolist(),
        log["d_m"][idx].tolist(),
        log["yaw_rad"][idx].tolist(),
        strict=True,
    ):
        h = ground(n, e) if ground is not None else flat
        fp = footprint(CameraPose((n, e, d), yaw, pitch_rad), h, cam)
        if len(fp.polygon_ne_m) >= 3:
            out.append(Polygon(fp.polygon_ne_m))
    return out


def achieved_coverage(
    log: Mapping[str, npt.NDArray[np.float64]],
    area: BaseGeometry,
    camera: ThermalCameraParams | None = None,
    *,
    pitch_rad: float = NADIR_RAD,
    ground_up_m: GroundHeight | float = 0.0,
    interval_s: float | None = None,
) -> Coverage:
    """Share of ``area`` ((north, east) metres about home) inside at least one footprint."""
    if area.is_empty or not area.area > 0.0:
        raise ValueError("the coverage area has no extent")
    fps = camera_footprints(
        log, camera, pitch_rad=pitch_rad, ground_up_m=ground_up_m, interval_s=interval_s
    )
    seen = shapely.union_all(fps).intersection(area) if fps else Polygon()
    return Coverage(float(seen.area / area.area), seen, len(fps), float(area.area))


def planned_coverage(lines: Sequence[Line], swath_width_m: float, area: BaseGeometry) -> float:
    """Share of ``area`` inside the swaths of ``lines`` (the lawnmower's own definition)."""
    if area.is_empty or not area.area > 0.0:
        raise ValueError("the coverage area has no extent")
    if not swath_width_m > 0.0:
        raise ValueError(f"swath width {swath_width_m:g} m must be > 0")
    if not lines:
        return 0.0
    return float(sp.swath_union(lines, swath_width_m).intersection(area).area / area.area)


@dataclass(frozen=True)
class SurveyLines:
    """The survey lines of a mission and the altitude they are flown at."""

    lines_ne_m: tuple[Line, ...]
    altitude_m: float
    """Relative altitude of the first survey waypoint (lawnmowers fly one altitude)."""

    def swath_width_m(self, camera: ThermalCameraParams | None = None) -> float:
        """Nadir cross-track footprint at the survey altitude: 2 h tan(hfov / 2)."""
        cam = camera if camera is not None else ThermalCameraParams()
        return sp.footprint_width_m(self.altitude_m, cam.hfov_rad)


def survey_lines(
    items: Sequence[MissionItem], origin: GeoOrigin, *, legs: bool = False
) -> SurveyLines:
    """A lawnmower mission's lines: its waypoints while the camera is triggering (all of
    them if it has no camera items), in pairs (start, end), as ``hexsitl plan survey``
    writes them. Raises ValueError for an odd number or no waypoints.

    ``legs=True``: every leg between consecutive such waypoints instead (connecting legs
    and detours around no-fly zones included, which break the pairing): what the camera
    would see if the path were flown exactly."""
    has_camera = any(it.command in _CAMERA_START for it in items)
    pts: list[PointNE] = []
    alts: list[float] = []
    on = not has_camera
    for it in items:
        if it.command in _CAMERA_START:
            on = it.param1 > 0.0 or it.command == 2000
        elif it.command == _CAMERA_STOP:
            on = False
        elif it.command == NAV_WAYPOINT and on:
            n, e, _ = origin.to_ned(it.x * 1e-7, it.y * 1e-7, origin.alt_m)
            pts.append((n, e))
            alts.append(float(it.z))
    if has_camera and pts:  # the waypoint that starts the camera opens the first line
        first = _waypoint_before_camera(items, origin)
        if first is not None:
            pts.insert(0, first[0])
            alts.insert(0, first[1])
    if legs:
        if len(pts) < 2:
            raise ValueError(f"{len(pts)} survey waypoints: a path needs two")
        return SurveyLines(tuple(itertools.pairwise(pts)), alts[0])
    if not pts or len(pts) % 2:
        raise ValueError(f"{len(pts)} survey waypoints: a lawnmower has an even number")
    lines = tuple((pts[i], pts[i + 1]) for i in range(0, len(pts), 2))
    return SurveyLines(lines, alts[0])


def _waypoint_before_camera(
    items: Sequence[MissionItem], origin: GeoOrigin
) -> tuple[PointNE, float] | None:
    last: MissionItem | None = None
    for it in items:
        if it.command in _CAMERA_START:
            break
        if it.command == NAV_WAYPOINT:
            last = it
    if last is None:
        return None
    n, e, _ = origin.to_ned(last.x * 1e-7, last.y * 1e-7, origin.alt_m)
    return (n, e), float(last.z)
