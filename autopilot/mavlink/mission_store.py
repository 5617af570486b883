"""The stored mission, fence and rally plans, shared by every link (the vehicle owns it)."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Hashable, Iterable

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


class TransferLock:
    """The one mission transfer of the vehicle, across every link and peer.

    As PX4's static ``MavlinkMissionManager::_transfer_in_progress``: while one peer
    uploads (or downloads), a second peer's MISSION_COUNT, MISSION_REQUEST_LIST or
    MISSION_CLEAR_ALL is refused, so two ground stations cannot both be told ACCEPTED
    while the last writer silently wins. A holder that stops talking loses the lock
    ``stale_us`` of wall time after it was last heard (PX4's 5 s protocol timeout), so a
    vanished peer cannot block uploads forever even if its link is never polled again.
    """

    __slots__ = ("_holder", "_touched_us")

    def __init__(self) -> None:
        self._holder: Hashable | None = None
        self._touched_us = 0

    @property
    def holder(self) -> Hashable | None:
        return self._holder

    def acquire(self, holder: Hashable, wall_us: int, stale_us: int) -> bool:
        """Take the lock for ``holder`` unless another live holder has it."""
        if (
            self._holder is not None
            and self._holder != holder
            and wall_us - self._touched_us < stale_us
        ):
            return False
        self._holder = holder
        self._touched_us = wall_us
        return True

    def holds(self, holder: Hashable) -> bool:
        return self._holder is not None and self._holder == holder

    def touch(self, holder: Hashable, wall_us: int) -> None:
        """``holder`` made progress: its lock is fresh again (no-op for anyone else)."""
        if self.holds(holder):
            self._touched_us = wall_us

    def release(self, holder: Hashable) -> None:
        """Free the lock if ``holder`` has it (a lock lost to a stale take-over stays)."""
        if self.holds(holder):
            self._holder = None


class MissionStore:
    """Plans per mission type with their plan ids; replaced whole, never edited in place.

    It also carries the vehicle's one :class:`TransferLock`, since it is the object every
    link shares.
    """

    __slots__ = ("_ids", "_plans", "transfer_lock")

    def __init__(self) -> None:
        self._plans: dict[int, tuple[MissionItem, ...]] = {t: () for t in MISSION_TYPES}
        self._ids: dict[int, int] = {t: 0 for t in MISSION_TYPES}
        self.transfer_lock = TransferLock()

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
