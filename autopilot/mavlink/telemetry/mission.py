"""Mission progress as the commander has it: MISSION_CURRENT, MISSION_ITEM_REACHED."""

from __future__ import annotations

from typing import Final

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.telemetry.view import TelemetryView

_MAIN_AUTO: Final = 4
_SUB_MISSION: Final = 4
"""PX4 custom mode AUTO.MISSION (main 4, sub 4)."""


class MissionTelemetry:
    """Builders of the mission progress messages over one view."""

    __slots__ = ("_commander",)

    def __init__(self, view: TelemetryView) -> None:
        self._commander = view.commander

    def mission_current(self, sim_us: int) -> mav.MAVLink_message:
        c = self._commander
        return mav.MAVLink_mission_current_message(
            c.mission_seq_current,
            c.mission_total,
            c.mission_state,
            1 if c.main_mode == _MAIN_AUTO and c.sub_mode == _SUB_MISSION else 0,
        )

    @staticmethod
    def mission_item_reached(seq: int) -> mav.MAVLink_message:
        return mav.MAVLink_mission_item_reached_message(seq)
