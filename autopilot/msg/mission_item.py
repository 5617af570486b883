"""One stored mission, fence or rally item, as carried by MISSION_ITEM_INT."""

from __future__ import annotations

from dataclasses import dataclass

MISSION_TYPE_MISSION = 0
MISSION_TYPE_FENCE = 1
MISSION_TYPE_RALLY = 2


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

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7
