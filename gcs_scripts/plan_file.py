"""Read a QGroundControl ``.plan`` mission into MISSION_ITEM_INT fields, on the client side.

The ground scripts are clients over the wire, so they carry their own small reader instead
of importing the vehicle's. QGC stores each "SimpleItem" as a MAV_CMD, a frame and seven
params (``null`` for NaN, meaning "vehicle default"); a "ComplexItem" (survey, corridor
scan) keeps its generated simple items under ``TransectStyleComplexItem.Items``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11
GLOBAL_FRAMES = frozenset(
    {
        MAV_FRAME_GLOBAL,
        MAV_FRAME_GLOBAL_RELATIVE_ALT,
        MAV_FRAME_GLOBAL_INT,
        MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        MAV_FRAME_GLOBAL_TERRAIN_ALT,
        MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
# The *_INT frames only say "x/y are degE7", which MISSION_ITEM_INT always does.
_FRAME_CANON = {
    MAV_FRAME_GLOBAL_INT: MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: MAV_FRAME_GLOBAL_TERRAIN_ALT,
}

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
# Items that leave the vehicle on the ground (or on its way there) when the mission ends.
MISSION_END_COMMANDS = frozenset({MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_LAND})


class PlanFileError(ValueError):
    """A .plan that cannot be read; the message names the file and the item."""


@dataclass(frozen=True, slots=True)
class PlanItem:
    """The fields of one MISSION_ITEM_INT (``x``/``y`` degE7 in global frames)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = 0


@dataclass(frozen=True, slots=True)
class Plan:
    """The mission part of a .plan, with the planned home (lat deg, lon deg, alt m AMSL)."""

    items: tuple[PlanItem, ...]
    planned_home: tuple[float, float, float] | None
    cruise_speed_m_s: float | None
    hover_speed_m_s: float | None

    @property
    def ends_on_ground(self) -> bool:
        """True when the last item is a land or RTL, so no extra RTL is needed."""
        return bool(self.items) and self.items[-1].command in MISSION_END_COMMANDS


def _num(v: Any, where: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise PlanFileError(f"{where}: {v!r} is not a number")
    return float(v)


def _flatten(item: Any, where: str) -> list[dict[str, Any]]:
    if not isinstance(item, dict):
        raise PlanFileError(f"{where}: item is not an object")
    kind = item.get("type")
    if kind == "SimpleItem":
        return [item]
    if kind == "ComplexItem":
        ts = item.get("TransectStyleComplexItem", {})
        inner = ts.get("Items") if isinstance(ts, dict) else None
        if not isinstance(inner, list):
            raise PlanFileError(
                f"{where}: complex item {item.get('complexItemType')!r} has no generated Items"
            )
        out: list[dict[str, Any]] = []
        for k, sub in enumerate(inner):
            out.extend(_flatten(sub, f"{where}.Items[{k}]"))
        return out
    raise PlanFileError(f"{where}: unknown item type {kind!r}")


def _item(seq: int, raw: dict[str, Any], where: str) -> PlanItem:
    params = raw.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise PlanFileError(f"{where}: 'params' must be a list of 7 values")
    p = [_num(v, f"{where}.params[{i}]") for i, v in enumerate(params)]
    try:
        command = int(raw["command"])
        frame = int(raw.get("frame", MAV_FRAME_GLOBAL_RELATIVE_ALT))
    except (KeyError, TypeError, ValueError, OverflowError):
        raise PlanFileError(f"{where}: needs an integer 'command' and 'frame'") from None
    if frame in GLOBAL_FRAMES:
        lat, lon = (0.0 if math.isnan(v) else v for v in (p[4], p[5]))
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            raise PlanFileError(f"{where}: latitude/longitude {lat}, {lon} out of range")
        x, y = round(lat * 1e7), round(lon * 1e7)
    else:
        if not all(math.isnan(v) or abs(v) < 2**31 for v in (p[4], p[5])):
            raise PlanFileError(f"{where}: params[4..5] {p[4]}, {p[5]} out of int32 range")
        x, y = (0 if math.isnan(v) else round(v) for v in (p[4], p[5]))
    return PlanItem(
        seq=seq,
        frame=frame,
        command=command,
        current=1 if seq == 0 else 0,
        autocontinue=1 if raw.get("autoContinue", True) else 0,
        param1=p[0],
        param2=p[1],
        param3=p[2],
        param4=p[3],
        x=x,
        y=y,
        z=0.0 if math.isnan(p[6]) else p[6],
    )


def parse_plan(text: str, source: str = "<plan>") -> Plan:
    """Parse the JSON text of a .plan; ``source`` names it in error messages."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanFileError(f"{source}: not JSON ({exc})") from None
    except RecursionError:
        raise PlanFileError(f"{source}: JSON nested too deeply") from None
    if not isinstance(data, dict) or data.get("fileType") != "Plan":
        raise PlanFileError(f"{source}: fileType must be 'Plan'")
    mission = data.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise PlanFileError(f"{source}: no mission.items list")
    raw: list[dict[str, Any]] = []
    for k, it in enumerate(mission["items"]):
        raw.extend(_flatten(it, f"{source}: mission.items[{k}]"))
    items = tuple(_item(seq, it, f"{source}: mission item {seq}") for seq, it in enumerate(raw))
    home = mission.get("plannedHomePosition")
    planned_home = None
    if isinstance(home, list) and len(home) == 3:
        lat, lon, alt = (_num(v, f"{source}: plannedHomePosition") for v in home)
        planned_home = (lat, lon, alt)
    cruise = mission.get("cruiseSpeed")
    hover = mission.get("hoverSpeed")
    return Plan(
        items=items,
        planned_home=planned_home,
        cruise_speed_m_s=float(cruise) if isinstance(cruise, int | float) else None,
        hover_speed_m_s=float(hover) if isinstance(hover, int | float) else None,
    )


def load_plan(path: Path | str) -> Plan:
    """Read and parse a .plan file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanFileError(f"{path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise PlanFileError(f"{path}: not a text file (invalid UTF-8)") from None
    return parse_plan(text, str(path))


def _same_float(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    # MISSION_ITEM_INT carries float32: allow its rounding (2^-23 relative).
    return abs(a - b) <= 1e-6 * max(1.0, abs(a), abs(b))


def item_differences(sent: PlanItem, got: PlanItem) -> list[str]:
    """Fields in which a downloaded item differs from the uploaded one (empty: same)."""
    diffs: list[str] = []
    if sent.command != got.command:
        diffs.append(f"command {sent.command} != {got.command}")
    if _FRAME_CANON.get(sent.frame, sent.frame) != _FRAME_CANON.get(got.frame, got.frame):
        diffs.append(f"frame {sent.frame} != {got.frame}")
    for name in ("param1", "param2", "param3", "param4", "z"):
        a, b = getattr(sent, name), getattr(got, name)
        if not _same_float(a, b):
            diffs.append(f"{name} {a!r} != {b!r}")
    if sent.frame in GLOBAL_FRAMES and (sent.x, sent.y) != (got.x, got.y):
        diffs.append(f"x,y {sent.x},{sent.y} != {got.x},{got.y}")
    if sent.autocontinue != got.autocontinue:
        diffs.append(f"autocontinue {sent.autocontinue} != {got.autocontinue}")
    return diffs
