"""Read QGroundControl .plan files (JSON) into mission, fence and rally items.

QGC writes "SimpleItem"s with a MAV_CMD, frame and seven params, and "ComplexItem"s
(surveys, corridor scans) whose generated waypoints are stored in "TransectStyleComplexItem"
.Items; both become plain MISSION_ITEM_INT items here. Fence polygons/circles and rally
points follow QGC's "geoFence" and "rallyPoints" sections.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from autopilot.msg.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)

MAV_FRAME_GLOBAL = 0
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_MISSION = 2
CMD_FENCE_POLYGON_INCLUSION = 5001
CMD_FENCE_POLYGON_EXCLUSION = 5002
CMD_FENCE_CIRCLE_INCLUSION = 5003
CMD_FENCE_CIRCLE_EXCLUSION = 5004
CMD_RALLY_POINT = 5100


class PlanError(ValueError):
    """A .plan file that cannot be read; the message names the file and the field."""


def _num(v: Any) -> float:
    return math.nan if v is None else float(v)


def _simple_items(item: dict[str, Any], path: Path) -> list[dict[str, Any]]:
    kind = item.get("type")
    if kind == "SimpleItem":
        return [item]
    if kind == "ComplexItem":
        inner = item.get("TransectStyleComplexItem", {}).get("Items")
        if inner is None:
            raise PlanError(f"{path}: complex item {item.get('complexItemType')} has no Items")
        out: list[dict[str, Any]] = []
        for sub in inner:
            out.extend(_simple_items(sub, path))
        return out
    raise PlanError(f"{path}: mission item of unknown type {kind!r}")


def _degE7(v: float) -> int:
    return round(v * 1e7)


def load_plan(path: Path) -> dict[int, tuple[MissionItem, ...]]:
    """Return {mission_type: items} for the mission, fence and rally parts of a .plan."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise PlanError(f"{path}: {exc}") from None
    if data.get("fileType") != "Plan":
        raise PlanError(f"{path}: fileType must be 'Plan'")
    mission = data.get("mission", {})
    raw: list[dict[str, Any]] = []
    for it in mission.get("items", []):
        raw.extend(_simple_items(it, path))
    items: list[MissionItem] = []
    for seq, it in enumerate(raw):
        params = list(it.get("params", []))
        if len(params) != 7:
            raise PlanError(f"{path}: mission item {seq}: params must have 7 values")
        p = [_num(x) for x in params]
        frame = int(it.get("frame", MAV_FRAME_GLOBAL_RELATIVE_ALT))
        has_pos = frame != MAV_FRAME_MISSION and math.isfinite(p[4]) and math.isfinite(p[5])
        items.append(
            MissionItem(
                seq=seq,
                frame=frame,
                command=int(it["command"]),
                current=1 if seq == 0 else 0,
                autocontinue=1 if it.get("autoContinue", True) else 0,
                param1=p[0],
                param2=p[1],
                param3=p[2],
                param4=p[3],
                x=_degE7(p[4]) if has_pos else 0,
                y=_degE7(p[5]) if has_pos else 0,
                z=p[6] if math.isfinite(p[6]) else 0.0,
                mission_type=MISSION_TYPE_MISSION,
            )
        )
    fence: list[MissionItem] = []
    geo = data.get("geoFence", {})
    for poly in geo.get("polygons", []):
        pts = poly.get("polygon", [])
        cmd = (
            CMD_FENCE_POLYGON_INCLUSION
            if poly.get("inclusion", True)
            else (CMD_FENCE_POLYGON_EXCLUSION)
        )
        for lat, lon in pts:
            fence.append(
                MissionItem(
                    len(fence),
                    MAV_FRAME_GLOBAL,
                    cmd,
                    0,
                    1,
                    float(len(pts)),
                    0,
                    0,
                    0,
                    _degE7(lat),
                    _degE7(lon),
                    0.0,
                    MISSION_TYPE_FENCE,
                )
            )
    for circ in geo.get("circles", []):
        c = circ.get("circle", {})
        lat, lon = c.get("center", [0.0, 0.0])
        cmd = (
            CMD_FENCE_CIRCLE_INCLUSION
            if circ.get("inclusion", True)
            else (CMD_FENCE_CIRCLE_EXCLUSION)
        )
        fence.append(
            MissionItem(
                len(fence),
                MAV_FRAME_GLOBAL,
                cmd,
                0,
                1,
                float(c.get("radius", 0.0)),
                0,
                0,
                0,
                _degE7(lat),
                _degE7(lon),
                0.0,
                MISSION_TYPE_FENCE,
            )
        )
    rally: list[MissionItem] = []
    for pt in data.get("rallyPoints", {}).get("points", []):
        lat, lon, alt = pt
        rally.append(
            MissionItem(
                len(rally),
                MAV_FRAME_GLOBAL_RELATIVE_ALT,
                CMD_RALLY_POINT,
                0,
                1,
                0,
                0,
                0,
                0,
                _degE7(lat),
                _degE7(lon),
                float(alt),
                MISSION_TYPE_RALLY,
            )
        )
    return {
        MISSION_TYPE_MISSION: tuple(items),
        MISSION_TYPE_FENCE: tuple(fence),
        MISSION_TYPE_RALLY: tuple(rally),
    }


def _latlon(it: MissionItem) -> list[float]:
    return [it.x * 1e-7, it.y * 1e-7]


def plan_document(
    mission: tuple[MissionItem, ...],
    home: tuple[float, float, float],
    fence: tuple[MissionItem, ...] = (),
    rally: tuple[MissionItem, ...] = (),
    cruise_speed_m_s: float = 5.0,
) -> dict[str, Any]:
    """The QGC .plan JSON (fileType Plan, version 1) for these items; home is (lat, lon, alt).

    Mission items become SimpleItems (x/y as degrees, NaN params as null, as QGC writes
    them); fence polygons and circles go into ``geoFence`` and rally points into
    ``rallyPoints``, so that :func:`load_plan` reads back the same items.
    """

    def num(v: float) -> float | None:
        return None if math.isnan(v) else v

    items: list[dict[str, Any]] = []
    for it in mission:
        has_pos = it.frame != MAV_FRAME_MISSION and not (it.x == 0 and it.y == 0)
        lat, lon = _latlon(it) if has_pos else [0.0, 0.0]
        items.append({
            "type": "SimpleItem",
            "autoContinue": bool(it.autocontinue),
            "command": it.command,
            "doJumpId": it.seq + 1,
            "frame": it.frame,
            "params": [num(it.param1), num(it.param2), num(it.param3), num(it.param4),
                       lat, lon, it.z],
        })  # fmt: skip
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_POLYGON_EXCLUSION):
            k = max(int(it.param1), 1)
            run = fence[i : i + k]
            polygons.append({
                "inclusion": it.command == CMD_FENCE_POLYGON_INCLUSION,
                "polygon": [_latlon(v) for v in run],
                "version": 1,
            })  # fmt: skip
            i += k
            continue
        if it.command in (CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_CIRCLE_EXCLUSION):
            circles.append({
                "inclusion": it.command == CMD_FENCE_CIRCLE_INCLUSION,
                "circle": {"center": _latlon(it), "radius": it.param1},
                "version": 1,
            })  # fmt: skip
        i += 1
    return {
        "fileType": "Plan",
        "groundStation": "hexsitl",
        "version": 1,
        "mission": {
            "cruiseSpeed": cruise_speed_m_s,
            "firmwareType": 12,  # MAV_AUTOPILOT_PX4
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": cruise_speed_m_s,
            "items": items,
            "plannedHomePosition": list(home),
            "vehicleType": 13,  # MAV_TYPE_HEXAROTOR
            "version": 2,
        },
        "geoFence": {"circles": circles, "polygons": polygons, "version": 2},
        "rallyPoints": {
            "points": [[*_latlon(r), r.z] for r in rally],
            "version": 2,
        },
    }


def save_plan(
    path: Path,
    mission: tuple[MissionItem, ...],
    home: tuple[float, float, float],
    fence: tuple[MissionItem, ...] = (),
    rally: tuple[MissionItem, ...] = (),
    cruise_speed_m_s: float = 5.0,
) -> Path:
    """Write a QGC .plan that QGroundControl, MAVSDK's import and :func:`load_plan` read."""
    doc = plan_document(mission, home, fence, rally, cruise_speed_m_s)
    Path(path).write_text(json.dumps(doc, indent=4) + "\n")
    return Path(path)
