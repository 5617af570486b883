"""Which mission, fence and rally items this vehicle accepts, as MAV_MISSION_RESULT codes.

The mission protocol calls :func:`validate_item` for every uploaded item (a bad one NACKs
the upload at that item) and :func:`validate_plan` once the plan is complete (cross-item
rules). Only what the mission executor can fly, or knowingly ignores (camera and gimbal
items without that payload), is accepted; everything else is refused, as PX4 does, so a
plan never fails half-way through the flight.
"""

from __future__ import annotations

import math
from typing import Final

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.msg.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)

ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
UNSUPPORTED_FRAME = mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
UNSUPPORTED = mavlink2.MAV_MISSION_UNSUPPORTED
INVALID = mavlink2.MAV_MISSION_INVALID
INVALID_PARAM1 = mavlink2.MAV_MISSION_INVALID_PARAM1
INVALID_PARAM2 = mavlink2.MAV_MISSION_INVALID_PARAM2
INVALID_PARAM4 = mavlink2.MAV_MISSION_INVALID_PARAM4
INVALID_PARAM5_X = mavlink2.MAV_MISSION_INVALID_PARAM5_X
INVALID_PARAM6_Y = mavlink2.MAV_MISSION_INVALID_PARAM6_Y
INVALID_PARAM7 = mavlink2.MAV_MISSION_INVALID_PARAM7
INVALID_SEQUENCE = mavlink2.MAV_MISSION_INVALID_SEQUENCE

# Frames: global AMSL / relative altitude, float and INT variants; MISSION (2) for DO items.
FRAMES_POSITION = frozenset({0, 3, 5, 6})
FRAMES_ANY = frozenset({0, 2, 3, 5, 6})

# MAV_CMD numbers the executor flies
NAV_WAYPOINT: Final = 16
NAV_LOITER_UNLIM: Final = 17
NAV_LOITER_TIME: Final = 19
NAV_RETURN_TO_LAUNCH: Final = 20
NAV_LAND: Final = 21
NAV_TAKEOFF: Final = 22
NAV_DELAY: Final = 93
CONDITION_DELAY: Final = 112
DO_LAND_START: Final = 189
DO_JUMP: Final = 177
DO_CHANGE_SPEED: Final = 178
DO_SET_HOME: Final = 179

NAV_WITH_POSITION = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND,
                               NAV_TAKEOFF})  # fmt: skip
NAV_COMMANDS = NAV_WITH_POSITION | {NAV_RETURN_TO_LAUNCH, NAV_DELAY}
# Payload items accepted and logged (this airframe carries no camera or gimbal yet):
# ROI 195/197, video 200, digicam 203, mount 205, trigger distance/interval 206/214,
# camera mode/zoom/focus 530-532, gimbal manager 1000/1001, capture and logging 2000-2004,
# video capture and streaming 2500-2503.
PAYLOAD_COMMANDS = frozenset(
    {195, 197, 200, 203, 205, 206, 214, 530, 531, 532, 1000, 1001, 2000, 2001, 2003, 2004,
     2500, 2501, 2502, 2503}
)  # fmt: skip
PAYLOAD_WITH_POSITION = frozenset({195})
DO_COMMANDS = frozenset({DO_JUMP, DO_CHANGE_SPEED, DO_SET_HOME, DO_LAND_START, CONDITION_DELAY})
MISSION_COMMANDS = NAV_COMMANDS | DO_COMMANDS | PAYLOAD_COMMANDS

FENCE_POLYGON_INCLUSION: Final = 5001
FENCE_POLYGON_EXCLUSION: Final = 5002
FENCE_CIRCLE_INCLUSION: Final = 5003
FENCE_CIRCLE_EXCLUSION: Final = 5004
FENCE_RETURN_POINT: Final = 5000
FENCE_COMMANDS = frozenset({FENCE_RETURN_POINT, FENCE_POLYGON_INCLUSION,
                            FENCE_POLYGON_EXCLUSION, FENCE_CIRCLE_INCLUSION,
                            FENCE_CIRCLE_EXCLUSION})  # fmt: skip
RALLY_POINT: Final = 5100

LAT_LIMIT_E7: Final = 900_000_000
LON_LIMIT_E7: Final = 1_800_000_000


def command_name(command: int) -> str:
    entry = mavlink2.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"command {command}"


def result_name(result: int) -> str:
    entry = mavlink2.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name.removeprefix("MAV_MISSION_") if entry is not None else str(result)


def _nonneg_or_nan(v: float) -> bool:
    return math.isnan(v) or (math.isfinite(v) and v >= 0.0)


def _is_int(v: float) -> bool:
    return math.isfinite(v) and v == math.floor(v)


def _check_position(item: MissionItem, *, allow_zero: bool, allow_nan_z: bool) -> int:
    if item.frame not in FRAMES_POSITION:
        return UNSUPPORTED_FRAME
    if not (allow_zero and item.x == 0 and item.y == 0):
        if not -LAT_LIMIT_E7 <= item.x <= LAT_LIMIT_E7:
            return INVALID_PARAM5_X
        if not -LON_LIMIT_E7 <= item.y <= LON_LIMIT_E7:
            return INVALID_PARAM6_Y
    if math.isinf(item.z) or (math.isnan(item.z) and not allow_nan_z):
        return INVALID_PARAM7
    return ACCEPTED


def _validate_mission_item(item: MissionItem) -> int:
    cmd = item.command
    if cmd not in MISSION_COMMANDS:
        return UNSUPPORTED
    if cmd in NAV_WITH_POSITION or cmd in PAYLOAD_WITH_POSITION:
        r = _check_position(
            item,
            allow_zero=cmd in (NAV_TAKEOFF, NAV_LAND),
            allow_nan_z=cmd == NAV_LAND or cmd in PAYLOAD_WITH_POSITION,
        )
        if r != ACCEPTED:
            return r
    elif item.frame not in FRAMES_ANY:
        return UNSUPPORTED_FRAME
    p1, p2 = item.param1, item.param2
    if cmd == NAV_WAYPOINT:
        if not _nonneg_or_nan(p1):
            return INVALID_PARAM1  # hold time
        if not _nonneg_or_nan(p2):
            return INVALID_PARAM2  # acceptance radius
        if math.isinf(item.param4):
            return INVALID_PARAM4  # yaw
    elif cmd in (NAV_LOITER_TIME, CONDITION_DELAY):
        if not (math.isfinite(p1) and p1 >= 0.0):
            return INVALID_PARAM1  # seconds
    elif cmd == NAV_DELAY:
        if p1 == -1.0:
            return UNSUPPORTED  # time-of-day delays need a clock of day the vehicle lacks
        if not (math.isfinite(p1) and p1 >= 0.0):
            return INVALID_PARAM1
    elif cmd == DO_JUMP:
        if not (_is_int(p1) and p1 >= 0.0):
            return INVALID_PARAM1  # target sequence number
        if not (_is_int(p2) and p2 >= -1.0):
            return INVALID_PARAM2  # repeat count, -1 for ever
    elif cmd == DO_CHANGE_SPEED:
        if not (math.isnan(p2) or p2 in (-1.0, -2.0) or (math.isfinite(p2) and 0.0 < p2 <= 50.0)):
            return INVALID_PARAM2
        p4 = item.param4  # hexsitl 4-D extension: the next leg's time in s (0/NaN: none)
        if not (math.isnan(p4) or (math.isfinite(p4) and 0.0 <= p4 <= 86400.0)):
            return INVALID_PARAM4
    elif cmd == DO_SET_HOME:
        if p1 not in (0.0, 1.0):
            return INVALID_PARAM1
        if p1 == 0.0:
            return _check_position(item, allow_zero=False, allow_nan_z=False)
    return ACCEPTED


def _validate_fence_item(item: MissionItem) -> int:
    cmd = item.command
    if cmd not in FENCE_COMMANDS:
        return UNSUPPORTED
    r = _check_position(item, allow_zero=False, allow_nan_z=True)
    if r != ACCEPTED:
        return r
    p1 = item.param1
    if cmd in (FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION) and not (
        _is_int(p1) and p1 >= 3.0
    ):
        return INVALID_PARAM1  # vertex count
    if cmd in (FENCE_CIRCLE_INCLUSION, FENCE_CIRCLE_EXCLUSION) and not (
        math.isfinite(p1) and p1 >= 0.0
    ):
        return INVALID_PARAM1  # radius; 0 is a degenerate but valid circle
    return ACCEPTED


def validate_item(item: MissionItem) -> int:
    """MAV_MISSION_RESULT for one item of its ``mission_type``."""
    if item.mission_type == MISSION_TYPE_MISSION:
        return _validate_mission_item(item)
    if item.mission_type == MISSION_TYPE_FENCE:
        return _validate_fence_item(item)
    if item.mission_type == MISSION_TYPE_RALLY:
        if item.command != RALLY_POINT:
            return UNSUPPORTED
        return _check_position(item, allow_zero=False, allow_nan_z=False)
    return UNSUPPORTED


def _fence_groups(items: tuple[MissionItem, ...]) -> tuple[int, str]:
    i = 0
    n = len(items)
    while i < n:
        it = items[i]
        if it.command not in (FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION):
            i += 1
            continue
        k = int(it.param1)
        run = items[i : i + k]
        if len(run) != k or any(r.command != it.command or int(r.param1) != k for r in run):
            present = 0
            while (
                present < len(run)
                and run[present].command == it.command
                and int(run[present].param1) == k
            ):
                present += 1
            return INVALID_PARAM1, (
                f"Fence item {it.seq}: polygon announces {k} vertices, {present} follow"
            )
        i += k
    return ACCEPTED, ""


def validate_plan(mission_type: int, items: tuple[MissionItem, ...]) -> tuple[int, str]:
    """Whole-plan result and a sentence naming the offending item ("" when accepted)."""
    kind = {MISSION_TYPE_MISSION: "Mission", MISSION_TYPE_FENCE: "Fence",
            MISSION_TYPE_RALLY: "Rally"}.get(mission_type)  # fmt: skip
    if kind is None:
        return UNSUPPORTED, f"Mission type {mission_type} not supported"
    n = len(items)
    for i, it in enumerate(items):
        if it.seq != i:
            return INVALID_SEQUENCE, f"{kind} item {i}: has sequence number {it.seq}"
        if it.mission_type != mission_type:
            return INVALID, f"{kind} item {i}: belongs to mission type {it.mission_type}"
        r = validate_item(it)
        if r != ACCEPTED:
            return r, f"{kind} item {i}: {command_name(it.command)} refused ({result_name(r)})"
    if mission_type == MISSION_TYPE_FENCE:
        return _fence_groups(items)
    if mission_type == MISSION_TYPE_MISSION:
        for it in items:
            if it.command != DO_JUMP:
                continue
            target = int(it.param1)
            if not 0 <= target < n:
                return INVALID_PARAM1, (
                    f"Mission item {it.seq}: DO_JUMP target {target} outside 0..{n - 1}"
                )
            if target == it.seq:
                return INVALID_PARAM1, f"Mission item {it.seq}: DO_JUMP jumps to itself"
    return ACCEPTED, ""
