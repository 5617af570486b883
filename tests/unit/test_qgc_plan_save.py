"""save_plan writes a .plan that load_plan (and QGC) read back as the same items."""

from __future__ import annotations

import json
import math
from pathlib import Path

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.msg.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from autopilot.navigation.timed_mission import TimedWaypoint, timed_mission_items
from autopilot.sitl.qgc_plan import load_plan, save_plan

HOME = (PX4_SITL_HOME.lat_deg, PX4_SITL_HOME.lon_deg, PX4_SITL_HOME.alt_m)


def fence_item(seq: int, cmd: int, p1: float, lat: float, lon: float) -> MissionItem:
    return MissionItem(seq, 0, cmd, 0, 1, p1, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 0.0,
                       MISSION_TYPE_FENCE)  # fmt: skip


def same(a: MissionItem, b: MissionItem) -> bool:
    def eq(x: float, y: float) -> bool:
        return (math.isnan(x) and math.isnan(y)) or x == y

    pa = (a.param1, a.param2, a.param3, a.param4)
    pb = (b.param1, b.param2, b.param3, b.param4)
    fields_a = (a.command, a.frame, a.x, a.y, a.z, a.autocontinue)
    fields_b = (b.command, b.frame, b.x, b.y, b.z, b.autocontinue)
    return fields_a == fields_b and all(eq(x, y) for x, y in zip(pa, pb, strict=True))


def test_mission_fence_and_rally_round_trip(tmp_path: Path) -> None:
    mission = timed_mission_items(PX4_SITL_HOME, [TimedWaypoint(60.0, 0.0, 20.0, 15.0)], 20.0)
    lat, lon = HOME[0], HOME[1]
    fence = (
        *(fence_item(i, 5002, 3.0, lat + d, lon + e)
          for i, (d, e) in enumerate([(0.001, 0.001), (0.001, 0.002), (0.002, 0.001)])),
        fence_item(3, 5004, 60.0, lat - 0.002, lon + 0.003),
    )  # fmt: skip
    rally = (MissionItem(0, 3, 5100, 0, 1, 0, 0, 0, 0, round(lat * 1e7), round(lon * 1e7), 15.0,
                         MISSION_TYPE_RALLY),)  # fmt: skip
    path = save_plan(tmp_path / "x.plan", mission, HOME, fence, rally)
    doc = json.loads(path.read_text())
    assert doc["fileType"] == "Plan" and doc["mission"]["plannedHomePosition"] == list(HOME)
    # NaN yaw of the waypoint is written as null, as QGC does
    assert doc["mission"]["items"][2]["params"][3] is None
    back = load_plan(path)
    assert len(back[MISSION_TYPE_MISSION]) == len(mission)
    assert all(same(a, b) for a, b in zip(mission, back[MISSION_TYPE_MISSION], strict=True))
    assert all(same(a, b) for a, b in zip(fence, back[MISSION_TYPE_FENCE], strict=True))
    assert all(same(a, b) for a, b in zip(rally, back[MISSION_TYPE_RALLY], strict=True))
