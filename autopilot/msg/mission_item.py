"""One stored mission, fence or rally item, as carried by MISSION_ITEM_INT."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

MISSION_TYPE_MISSION: Final = 0
MISSION_TYPE_FENCE: Final = 1
MISSION_TYPE_RALLY: Final = 2


@dataclass(frozen=True, slots=True)
class MissionItem:
    """Fields of MISSION_ITEM_INT; ``x``/``y`` are degE7 for global frames, ``z`` metres."""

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
    mission_type: int = MISSION_TYPE_MISSION

    def _key(self) -> tuple[int | float | None, ...]:
        """The fields, NaN as None: NaN params ("unset", e.g. param4 yaw) compare equal."""
        return (
            self.seq, self.frame, self.command, self.current, self.autocontinue,
            _nan_none(self.param1), _nan_none(self.param2), _nan_none(self.param3),
            _nan_none(self.param4), self.x, self.y, _nan_none(self.z), self.mission_type,
        )  # fmt: skip

    def __eq__(self, other: object) -> bool:
        # explicit: the generated field comparison made two copies of an item with a NaN
        # param equal only while they shared the NaN object (interpreted), never compiled
        if not isinstance(other, MissionItem):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7


def _nan_none(v: float) -> float | None:
    return None if math.isnan(v) else v
