"""The stored mission, fence and rally plans, shared by every link (the vehicle owns it)."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable

from autopilot.msg.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)

MISSION_TYPES = (MISSION_TYPE_MISSION, MISSION_TYPE_FENCE, MISSION_TYPE_RALLY)

_ITEM = struct.Struct("<HBHBBffffiifB")


def plan_id(items: Iterable[MissionItem]) -> int:
    """CRC32 over the packed items (PX4 style); 0 means "no plan", so a zero CRC becomes 1.

    It goes out as MISSION_ACK.opaque_id after an upload, MISSION_COUNT.opaque_id on a
    download and MISSION_CURRENT.mission_id/fence_id/rally_points_id, so a client can tell
    whether the plan on board is the one it holds.
    """
    crc = 0
    n = 0
    for it in items:
        n += 1
        crc = zlib.crc32(
            _ITEM.pack(
                it.seq & 0xFFFF,
                it.frame & 0xFF,
                it.command & 0xFFFF,
                it.current & 0xFF,
                it.autocontinue & 0xFF,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x,
                it.y,
                it.z,
                it.mission_type & 0xFF,
            ),
            crc,
        )
    if n == 0:
        return 0
    return crc or 1


class MissionStore:
    """Plans per mission type with their plan ids; replaced whole, never edited in place."""

    __slots__ = ("_ids", "_plans")

    def __init__(self) -> None:
        self._plans: dict[int, tuple[MissionItem, ...]] = {t: () for t in MISSION_TYPES}
        self._ids: dict[int, int] = {t: 0 for t in MISSION_TYPES}

    @staticmethod
    def _check(mission_type: int) -> None:
        if mission_type not in MISSION_TYPES:
            raise ValueError(f"mission_type {mission_type} is not 0, 1 or 2")

    def get(self, mission_type: int) -> tuple[MissionItem, ...]:
        self._check(mission_type)
        return self._plans[mission_type]

    def replace(self, mission_type: int, items: Iterable[MissionItem]) -> int:
        """Store ``items`` as the plan of ``mission_type``; returns the new plan id."""
        self._check(mission_type)
        plan = tuple(items)
        for i, it in enumerate(plan):
            if it.seq != i or it.mission_type != mission_type:
                raise ValueError(f"item {i} has seq {it.seq} / type {it.mission_type}")
        self._plans[mission_type] = plan
        self._ids[mission_type] = plan_id(plan)
        return self._ids[mission_type]

    def clear(self, mission_type: int) -> None:
        self._check(mission_type)
        self._plans[mission_type] = ()
        self._ids[mission_type] = 0

    def plan_id(self, mission_type: int) -> int:
        self._check(mission_type)
        return self._ids[mission_type]
