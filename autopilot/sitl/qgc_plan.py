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
    """A .plan file that cannot be read; the message names the file and the field
    (as a JSON path: ``mission.items[3].params[4]``)."""


_INT32_MAX = 2**31 - 1


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


class _Reader:
    """Typed access to the parsed JSON: every wrong shape or value becomes one PlanError
    naming the file and the field, never a KeyError/TypeError from deep inside."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def error(self, where: str, what: str) -> PlanError:
        return PlanError(f"{self.path}: {where}: {what}")

    def obj(self, v: Any, where: str) -> dict[str, Any]:
        if not isinstance(v, dict):
            raise self.error(where, f"expected an object, got {_show(v)}")
        return v

    def get_obj(self, parent: dict[str, Any], key: str, where: str) -> dict[str, Any]:
        """An optional sub-object (absent: empty)."""
        return self.obj(parent.get(key, {}), f"{where}{key}")

    def get_list(self, parent: dict[str, Any], key: str, where: str) -> list[Any]:
        """An optional list (absent: empty)."""
        v = parent.get(key, [])
        if not isinstance(v, list):
            raise self.error(f"{where}{key}", f"expected a list, got {_show(v)}")
        return v

    def number(self, v: Any, where: str, null_ok: bool = False) -> float:
        """A JSON number as float; ``null`` is NaN ("vehicle default") where allowed."""
        if v is None and null_ok:
            return math.nan
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.error(where, f"expected a number, got {_show(v)}")
        try:
            return float(v)
        except OverflowError:
            raise self.error(where, f"number out of range: {_show(v)}") from None

    def finite(self, v: Any, where: str, lo: float, hi: float) -> float:
        x = self.number(v, where)
        if not lo <= x <= hi:  # also refuses NaN
            raise self.error(where, f"expected a number in {lo:g}..{hi:g}, got {_show(v)}")
        return x

    def integer(self, v: Any, where: str, lo: int, hi: int) -> int:
        x = self.number(v, where)
        if not (x.is_integer() and lo <= x <= hi):
            raise self.error(where, f"expected an integer in {lo}..{hi}, got {_show(v)}")
        return int(x)

    def lat_lon(self, v: Any, where: str) -> tuple[int, int]:
        """A ``[lat, lon]`` pair (degrees) as degE7."""
        if not isinstance(v, list) or len(v) < 2:
            raise self.error(where, f"expected [lat, lon], got {_show(v)}")
        lat = self.finite(v[0], f"{where}[0]", -90.0, 90.0)
        lon = self.finite(v[1], f"{where}[1]", -180.0, 180.0)
        return _degE7(lat), _degE7(lon)


def _simple_items(r: _Reader, item: Any, where: str) -> list[tuple[str, dict[str, Any]]]:
    """The SimpleItems of one mission item (a ComplexItem's generated ones), with paths."""
    item = r.obj(item, where)
    kind = item.get("type")
    if kind == "SimpleItem":
        return [(where, item)]
    if kind == "ComplexItem":
        ts = r.get_obj(item, "TransectStyleComplexItem", f"{where}.")
        inner_where = f"{where}.TransectStyleComplexItem.Items"
        if "Items" not in ts:
            raise r.error(
                inner_where, f"missing (complex item {_show(item.get('complexItemType'))})"
            )
        inner = r.get_list(ts, "Items", f"{where}.TransectStyleComplexItem.")
        out: list[tuple[str, dict[str, Any]]] = []
        for i, sub in enumerate(inner):
            out.extend(_simple_items(r, sub, f"{inner_where}[{i}]"))
        return out
    raise r.error(f"{where}.type", f"expected 'SimpleItem' or 'ComplexItem', got {_show(kind)}")


def _degE7(v: float) -> int:
    return round(v * 1e7)


def _read_json(path: Path) -> Any:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise PlanError(f"{path}: {exc.strerror or exc}") from None
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise PlanError(f"{path}: not a text file (invalid UTF-8)") from None
    except json.JSONDecodeError as exc:
        raise PlanError(f"{path}: not JSON: {exc}") from None
    except RecursionError:
        raise PlanError(f"{path}: JSON nested too deeply") from None


def _mission_item(r: _Reader, seq: int, where: str, it: dict[str, Any]) -> MissionItem:
    params = it.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise r.error(f"{where}.params", f"expected a list of 7 values, got {_show(params)}")
    p = [r.number(x, f"{where}.params[{i}]", null_ok=True) for i, x in enumerate(params)]
    frame = r.integer(it.get("frame", MAV_FRAME_GLOBAL_RELATIVE_ALT), f"{where}.frame", 0, 255)
    if "command" not in it:
        raise r.error(f"{where}.command", "missing")
    command = r.integer(it["command"], f"{where}.command", 0, 65535)
    auto = it.get("autoContinue", True)
    if not isinstance(auto, bool):
        raise r.error(f"{where}.autoContinue", f"expected true or false, got {_show(auto)}")
    has_pos = frame != MAV_FRAME_MISSION and math.isfinite(p[4]) and math.isfinite(p[5])
    x = y = 0
    if has_pos:
        x = _degE7(r.finite(p[4], f"{where}.params[4]", -90.0, 90.0))
        y = _degE7(r.finite(p[5], f"{where}.params[5]", -180.0, 180.0))
    return MissionItem(
        seq=seq,
        frame=frame,
        command=command,
        current=1 if seq == 0 else 0,
        autocontinue=1 if auto else 0,
        param1=p[0],
        param2=p[1],
        param3=p[2],
        param4=p[3],
        x=x,
        y=y,
        z=p[6] if math.isfinite(p[6]) else 0.0,
        mission_type=MISSION_TYPE_MISSION,
    )


def load_plan(path: Path) -> dict[int, tuple[MissionItem, ...]]:
    """Return {mission_type: items} for the mission, fence and rally parts of a .plan.

    Any problem (unreadable, not UTF-8 JSON, a wrong type or value anywhere) raises
    :class:`PlanError` naming the file and the field; nothing else escapes.
    """
    path = Path(path)
    r = _Reader(path)
    data = r.obj(_read_json(path), "top level")
    if data.get("fileType") != "Plan":
        raise r.error("fileType", f"must be 'Plan', got {_show(data.get('fileType'))}")
    mission = r.get_obj(data, "mission", "")
    raw: list[tuple[str, dict[str, Any]]] = []
    for i, it in enumerate(r.get_list(mission, "items", "mission.")):
        raw.extend(_simple_items(r, it, f"mission.items[{i}]"))
    items = tuple(_mission_item(r, seq, where, it) for seq, (where, it) in enumerate(raw))
    if len(items) > _INT32_MAX:  # pragma: no cover - memory runs out long before
        raise r.error("mission.items", "too many items")
    fence: list[MissionItem] = []
    geo = r.get_obj(data, "geoFence", "")
    for i, poly in enumerate(r.get_list(geo, "polygons", "geoFence.")):
        where = f"geoFence.polygons[{i}]"
        poly = r.obj(poly, where)
        pts = r.get_list(poly, "polygon", f"{where}.")
        inclusion = poly.get("inclusion", True)
        if not isinstance(inclusion, bool):
            raise r.error(f"{where}.inclusion", f"expected true or false, got {_show(inclusion)}")
        cmd = CMD_FENCE_POLYGON_INCLUSION if inclusion else CMD_FENCE_POLYGON_EXCLUSION
        for k, pt in enumerate(pts):
            lat, lon = r.lat_lon(pt, f"{where}.polygon[{k}]")
            fence.append(
                MissionItem(
                    len(fence), MAV_FRAME_GLOBAL, cmd, 0, 1, float(len(pts)), 0, 0, 0,
                    lat, lon, 0.0, MISSION_TYPE_FENCE,
                )
            )  # fmt: skip
    for i, circ in enumerate(r.get_list(geo, "circles", "geoFence.")):
        where = f"geoFence.circles[{i}]"
        circ = r.obj(circ, where)
        c = r.get_obj(circ, "circle", f"{where}.")
        lat, lon = r.lat_lon(c.get("center", [0.0, 0.0]), f"{where}.circle.center")
        radius = r.finite(c.get("radius", 0.0), f"{where}.circle.radius", 0.0, 1e7)
        inclusion = circ.get("inclusion", True)
        if not isinstance(inclusion, bool):
            raise r.error(f"{where}.inclusion", f"expected true or false, got {_show(inclusion)}")
        cmd = CMD_FENCE_CIRCLE_INCLUSION if inclusion else CMD_FENCE_CIRCLE_EXCLUSION
        fence.append(
            MissionItem(
                len(fence), MAV_FRAME_GLOBAL, cmd, 0, 1, radius, 0, 0, 0, lat, lon, 0.0,
                MISSION_TYPE_FENCE,
            )
        )  # fmt: skip
    rally: list[MissionItem] = []
    rally_pts = r.get_list(r.get_obj(data, "rallyPoints", ""), "points", "rallyPoints.")
    for i, pt in enumerate(rally_pts):
        where = f"rallyPoints.points[{i}]"
        if not isinstance(pt, list) or len(pt) != 3:
            raise r.error(where, f"expected [lat, lon, alt], got {_show(pt)}")
        lat, lon = r.lat_lon(pt, where)
        alt = r.finite(pt[2], f"{where}[2]", -1e5, 1e5)
        rally.append(
            MissionItem(
                len(rally), MAV_FRAME_GLOBAL_RELATIVE_ALT, CMD_RALLY_POINT, 0, 1, 0, 0, 0, 0,
                lat, lon, alt, MISSION_TYPE_RALLY,
            )
        )  # fmt: skip
    return {
        MISSION_TYPE_MISSION: items,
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
