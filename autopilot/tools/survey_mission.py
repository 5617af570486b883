"""A survey path as a mission: MISSION_ITEM_INT items (take-off, speed, gimbal, ROI, camera
triggering, the waypoints, RTL) that pass autopilot.navigation.mission_validation, the
vehicle's own upload checks."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MISSION_TYPE_MISSION, MissionItem
from autopilot.navigation.mission_validation import ACCEPTED, validate_item, validate_plan
from autopilot.tools.survey_geometry import PointNE

Route = Callable[[tuple[MissionItem, ...]], tuple[MissionItem, ...]]
"""A planner hook: takes a mission, returns it with blocked legs routed around zones."""

# MAV_CMD numbers the missions use
NAV_WAYPOINT = 16
NAV_RETURN_TO_LAUNCH = 20
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178
DO_SET_ROI_LOCATION = 195
DO_SET_ROI_NONE = 197
DO_MOUNT_CONTROL = 205
DO_SET_CAM_TRIGG_DIST = 206
DO_GIMBAL_MANAGER_PITCHYAW = 1000
IMAGE_START_CAPTURE = 2000
IMAGE_STOP_CAPTURE = 2001
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_MOUNT_MODE_MAVLINK_TARGETING = 2


@dataclass(frozen=True)
class CameraPlan:
    """Camera triggering over the pattern: every ``distance_m`` (DO_SET_CAM_TRIGG_DIST
    206) or every ``interval_s`` (IMAGE_START_CAPTURE 2000 / IMAGE_STOP_CAPTURE 2001)."""

    distance_m: float = 0.0
    interval_s: float = 0.0


@dataclass(frozen=True)
class GimbalPlan:
    """Gimbal pitch set before the pattern: ``manager`` = DO_GIMBAL_MANAGER_PITCHYAW 1000,
    ``mount`` = DO_MOUNT_CONTROL 205 (older firmware)."""

    pitch_deg: float = -90.0
    kind: str = "manager"


def _item(
    cmd: int, frame: int, p: Sequence[float], x: int = 0, y: int = 0, z: float = 0.0
) -> MissionItem:
    return MissionItem(0, frame, cmd, 0, 1, p[0], p[1], p[2], p[3], x, y, z, MISSION_TYPE_MISSION)


def _latlon_e7(origin: GeoOrigin, n_m: float, e_m: float) -> tuple[int, int]:
    lat, lon, _ = origin.to_geodetic(n_m, e_m, 0.0)
    return round(lat * 1e7), round(lon * 1e7)


def renumber(items: Sequence[MissionItem]) -> tuple[MissionItem, ...]:
    """seq 0..n-1, the first item current, as the mission protocol expects."""
    return tuple(replace(it, seq=i, current=1 if i == 0 else 0) for i, it in enumerate(items))


def to_mission_items(
    points: Sequence[Sequence[float]],
    origin: GeoOrigin,
    altitude_m: float,
    speed_m_s: float,
    *,
    takeoff: bool = True,
    rtl: bool = True,
    camera: CameraPlan | None = None,
    gimbal: GimbalPlan | None = None,
    roi_ne_m: PointNE | None = None,
    yaw_deg: Sequence[float] | None = None,
    acceptance_m: float = 0.0,
    route: Route | None = None,
) -> tuple[MissionItem, ...]:
    """A mission flying ``points`` ((n, e) at ``altitude_m``, or (n, e, alt)) about home.

    Order: NAV_TAKEOFF at home, DO_CHANGE_SPEED, gimbal pitch, ROI, the first waypoint,
    camera start, the other waypoints, camera stop, ROI none, RETURN_TO_LAUNCH. Positions
    use frame 6 (GLOBAL_RELATIVE_ALT_INT), commands without a position frame 2 (MISSION),
    as QGC writes them. ``acceptance_m`` 0 leaves NAV_ACC_RAD in charge. ``route``, when
    given, gets the finished mission and returns it with blocked legs routed (the
    planner); the result is renumbered and must still validate. Raises ValueError when a
    generated item would be refused.
    """
    if not points:
        raise ValueError("no waypoints")
    if not altitude_m > 0.0:
        raise ValueError(f"altitude {altitude_m:g} m must be > 0")
    if not 0.0 < speed_m_s <= 50.0:
        raise ValueError(f"speed {speed_m_s:g} m/s must be in (0, 50]")
    if yaw_deg is not None and len(yaw_deg) != len(points):
        raise ValueError(f"{len(yaw_deg)} yaw values for {len(points)} waypoints")
    items: list[MissionItem] = []
    rel = FRAME_GLOBAL_RELATIVE_ALT_INT
    nan = math.nan
    first_alt = float(points[0][2]) if len(points[0]) > 2 else altitude_m
    if takeoff:
        hx, hy = _latlon_e7(origin, 0.0, 0.0)
        items.append(_item(NAV_TAKEOFF, rel, (0.0, 0.0, 0.0, nan), hx, hy, first_alt))
    items.append(_item(DO_CHANGE_SPEED, FRAME_MISSION, (1.0, speed_m_s, -1.0, 0.0)))
    if gimbal is not None:
        if gimbal.kind == "manager":
            items.append(
                _item(DO_GIMBAL_MANAGER_PITCHYAW, FRAME_MISSION, (gimbal.pitch_deg, 0.0, nan, nan))
            )
        elif gimbal.kind == "mount":
            items.append(
                _item(
                    DO_MOUNT_CONTROL,
                    FRAME_MISSION,
                    (gimbal.pitch_deg, 0.0, 0.0, 0.0),
                    z=float(MAV_MOUNT_MODE_MAVLINK_TARGETING),
                )
            )
        else:
            raise ValueError(f"gimbal kind {gimbal.kind!r} is neither 'manager' nor 'mount'")
    if roi_ne_m is not None:
        rx, ry = _latlon_e7(origin, *roi_ne_m)
        items.append(_item(DO_SET_ROI_LOCATION, rel, (0.0, 0.0, 0.0, 0.0), rx, ry, 0.0))
    for i, p in enumerate(points):
        x, y = _latlon_e7(origin, float(p[0]), float(p[1]))
        alt = float(p[2]) if len(p) > 2 else altitude_m
        yaw = float(yaw_deg[i]) if yaw_deg is not None else nan
        items.append(_item(NAV_WAYPOINT, rel, (0.0, acceptance_m, 0.0, yaw), x, y, alt))
        if i == 0 and camera is not None:
            items.append(_camera_start(camera))
    if camera is not None:
        stop = DO_SET_CAM_TRIGG_DIST if camera.distance_m > 0 else IMAGE_STOP_CAPTURE
        items.append(_item(stop, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0)))
    if roi_ne_m is not None:
        items.append(_item(DO_SET_ROI_NONE, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0)))
    if rtl:
        items.append(_item(NAV_RETURN_TO_LAUNCH, FRAME_MISSION, (0.0, 0.0, 0.0, 0.0)))
    out = renumber(items)
    if route is not None:
        out = renumber(route(out))
    for it in out:
        r = validate_item(it)
        if r != ACCEPTED:
            raise ValueError(f"mission item {it.seq} (command {it.command}) refused: {r}")
    r, why = validate_plan(MISSION_TYPE_MISSION, out)
    if r != ACCEPTED:
        raise ValueError(why)
    return out


def _camera_start(camera: CameraPlan) -> MissionItem:
    if camera.distance_m > 0.0:
        return _item(DO_SET_CAM_TRIGG_DIST, FRAME_MISSION, (camera.distance_m, 0.0, 1.0, 0.0))
    if camera.interval_s > 0.0:
        return _item(IMAGE_START_CAPTURE, FRAME_MISSION, (0.0, camera.interval_s, 0.0, 0.0))
    raise ValueError("camera plan needs a trigger distance or an interval > 0")
