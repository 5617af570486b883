"""Missions for the integration tests, as waypoint lists and as the files clients load.

The 10-waypoint circuit comes from gcs_scripts/missions/ten_waypoints.plan when present
(a decagon of ~9.9 m legs north of home); the survey is a 10-waypoint lawnmower with 40 m
legs, long enough to measure cross-track error away from the corners.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from autopilot.lib.geodesy import PX4_SITL_HOME

HOME = PX4_SITL_HOME  # 47.397742, 8.545594, 488 m
REPO = Path(__file__).resolve().parents[2]
TEN_WAYPOINTS_PLAN = REPO / "gcs_scripts" / "missions" / "ten_waypoints.plan"
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3


@dataclass(frozen=True, slots=True)
class Waypoint:
    lat_deg: float
    lon_deg: float
    rel_alt_m: float

    @property
    def ne_m(self) -> tuple[float, float]:
        n, e, _ = HOME.to_ned(self.lat_deg, self.lon_deg, HOME.alt_m)
        return n, e


def _from_ne(points_ne_m: list[tuple[float, float]], alt_m: float) -> list[Waypoint]:
    out = []
    for n, e in points_ne_m:
        lat, lon, _ = HOME.to_geodetic(n, e, 0.0)
        out.append(Waypoint(lat, lon, alt_m))
    return out


def ten_waypoints() -> list[Waypoint]:
    """The shared 10-waypoint circuit at 20 m (from the .plan, or the same decagon)."""
    if TEN_WAYPOINTS_PLAN.is_file():
        items = json.loads(TEN_WAYPOINTS_PLAN.read_text())["mission"]["items"]
        wps = [
            Waypoint(float(it["params"][4]), float(it["params"][5]), float(it["params"][6]))
            for it in items
            if it.get("command") == MAV_CMD_NAV_WAYPOINT
        ]
        if len(wps) == 10:
            return wps
    # Decagon of radius 16 m centred 20 m north of home, starting at its south vertex.
    pts = [
        (20.0 - 16.0 * math.cos(2 * math.pi * k / 10), -16.0 * math.sin(2 * math.pi * k / 10))
        for k in range(10)
    ]
    return _from_ne(pts, 20.0)


def survey_waypoints(alt_m: float = 20.0) -> list[Waypoint]:
    """Lawnmower: five 40 m north-south legs, 15 m apart, joined by 15 m east steps."""
    pts: list[tuple[float, float]] = []
    for k in range(5):
        e = 15.0 * k
        south, north = (10.0, e), (50.0, e)
        pts += [south, north] if k % 2 == 0 else [north, south]
    return _from_ne(pts, alt_m)


def write_plan(
    path: Path, wps: list[Waypoint], *, acceptance_m: float, rtl: bool, cruise_m_s: float = 5.0
) -> Path:
    """A QGC .plan (JSON) with the waypoints and optionally a final RETURN_TO_LAUNCH."""
    items: list[dict[str, object]] = [
        {
            "type": "SimpleItem", "autoContinue": True, "command": MAV_CMD_NAV_WAYPOINT,
            "doJumpId": i + 1, "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
            "params": [0, acceptance_m, 0, None, w.lat_deg, w.lon_deg, w.rel_alt_m],
        }
        for i, w in enumerate(wps)
    ]  # fmt: skip
    if rtl:
        items.append(
            {
                "type": "SimpleItem", "autoContinue": True,
                "command": MAV_CMD_NAV_RETURN_TO_LAUNCH, "doJumpId": len(wps) + 1,
                "frame": MAV_FRAME_MISSION, "params": [0, 0, 0, 0, 0, 0, 0],
            }
        )  # fmt: skip
    plan = {
        "fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
        "mission": {
            "cruiseSpeed": cruise_m_s, "hoverSpeed": cruise_m_s, "firmwareType": 12,
            "vehicleType": 2, "version": 2, "globalPlanAltitudeMode": 1, "items": items,
            "plannedHomePosition": [HOME.lat_deg, HOME.lon_deg, HOME.alt_m],
        },
    }  # fmt: skip
    path.write_text(json.dumps(plan, indent=2))
    return path


def write_qgc_wpl(path: Path, wps: list[Waypoint], *, acceptance_m: float) -> Path:
    """QGC WPL 110 text: seq current frame command p1 p2 p3 p4 lat lon alt autocontinue.

    PX4 has no home item 0 in its mission, so line 0 is the first real waypoint (MAVProxy
    sends every line as an item).
    """
    lines = ["QGC WPL 110"]
    for i, w in enumerate(wps):
        lines.append(
            "\t".join(
                str(v)
                for v in (
                    i, 1 if i == 0 else 0, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_WAYPOINT,
                    0, acceptance_m, 0, 0, f"{w.lat_deg:.7f}", f"{w.lon_deg:.7f}",
                    w.rel_alt_m, 1,
                )
            )
        )  # fmt: skip
    path.write_text("\n".join(lines) + "\n")
    return path
