"""4-D missions: waypoints with arrival times -> standard mission items (see
docs/timed_missions.md).

Each timed leg becomes DO_CHANGE_SPEED (param1 1 = ground speed, param2 = leg length /
leg time, param3 -1 = throttle unchanged, param4 = the leg time in s) followed by the
NAV_WAYPOINT. Any MAVLink vehicle flies the legs at the mean speed (late by its
acceleration phases); hexsitl reads param4 and adapts its speed in flight to arrive on time.
Arrival times count from the start of the first timed leg (after the takeoff).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MissionItem

FRAME_MISSION: Final = 2
FRAME_GLOBAL_RELATIVE_ALT_INT: Final = 6
NAV_WAYPOINT: Final = 16
NAV_RETURN_TO_LAUNCH: Final = 20
NAV_TAKEOFF: Final = 22
DO_CHANGE_SPEED: Final = 178
SPEED_TYPE_GROUND: Final = 1.0


class TimedMissionError(ValueError):
    """Arrival times that are not increasing, or a leg faster than the vehicle can fly."""


@dataclass(frozen=True, slots=True)
class TimedWaypoint:
    n_m: float
    e_m: float
    alt_m: float
    """Above home."""
    arrival_s: float
    """Seconds after the first timed leg starts."""


def timed_mission_items(
    origin: GeoOrigin,
    waypoints: Sequence[TimedWaypoint],
    takeoff_alt_m: float,
    *,
    start_ne_m: tuple[float, float] = (0.0, 0.0),
    acceptance_m: float = 1.0,
    rtl: bool = True,
    max_speed_m_s: float = 12.0,
) -> tuple[MissionItem, ...]:
    """Takeoff, then DO_CHANGE_SPEED + NAV_WAYPOINT per timed leg, then RTL."""
    items: list[MissionItem] = []

    def add(frame: int, cmd: int, p: tuple[float, float, float, float],
            ne_alt: tuple[float, float, float] | None) -> None:  # fmt: skip
        x = y = 0
        z = 0.0
        if ne_alt is not None:
            lat, lon, _ = origin.to_geodetic(ne_alt[0], ne_alt[1], 0.0)
            x, y, z = round(lat * 1e7), round(lon * 1e7), ne_alt[2]
        items.append(MissionItem(len(items), frame, cmd, 0, 1, *p, x, y, z))

    nan = math.nan
    sn, se = start_ne_m
    add(FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_TAKEOFF, (0.0, 0.0, 0.0, nan), (sn, se, takeoff_alt_m))
    prev = (sn, se, takeoff_alt_m)
    prev_t = 0.0
    for k, wp in enumerate(waypoints):
        leg_s = wp.arrival_s - prev_t
        if not leg_s > 0.0:
            raise TimedMissionError(
                f"waypoint {k + 1}: arrival {wp.arrival_s:g} s is not after {prev_t:g} s"
            )
        length = math.dist(prev, (wp.n_m, wp.e_m, wp.alt_m))
        speed = length / leg_s
        if speed > max_speed_m_s:
            raise TimedMissionError(
                f"waypoint {k + 1}: {length:.0f} m in {leg_s:g} s needs {speed:.1f} m/s "
                f"(max {max_speed_m_s:g})"
            )
        add(FRAME_MISSION, DO_CHANGE_SPEED, (SPEED_TYPE_GROUND, max(speed, 0.1), -1.0, leg_s),
            None)  # fmt: skip
        add(FRAME_GLOBAL_RELATIVE_ALT_INT, NAV_WAYPOINT, (0.0, acceptance_m, 0.0, nan),
            (wp.n_m, wp.e_m, wp.alt_m))  # fmt: skip
        prev = (wp.n_m, wp.e_m, wp.alt_m)
        prev_t = wp.arrival_s
    if rtl:
        add(FRAME_MISSION, NAV_RETURN_TO_LAUNCH, (0.0, 0.0, 0.0, 0.0), None)
    return tuple(items)


def leg_times_s(items: Sequence[MissionItem]) -> list[tuple[int, float]]:
    """(waypoint seq, leg time) of every timed leg in a mission (for display and checks)."""
    out: list[tuple[int, float]] = []
    pending = math.nan
    for it in items:
        if it.command == DO_CHANGE_SPEED and it.param4 > 0.0:
            pending = it.param4
        elif it.command == NAV_WAYPOINT and pending > 0.0:
            out.append((it.seq, pending))
            pending = math.nan
    return out
