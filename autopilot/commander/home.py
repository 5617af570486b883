"""The home position: where Return flies to and what relative altitudes are measured from.

Its own small state (PX4's ``home_position`` topic): set from the estimate at the first
global fix and at arming, by DO_SET_HOME, and by a mission's DO_SET_HOME item.
"""

from __future__ import annotations

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.estimate import Estimate
from autopilot.navigation.mission_executor import MissionExecutor

Vec3 = tuple[float, float, float]


class HomePosition:
    """Home in NED metres about the origin, its yaw, and whether it was ever set."""

    __slots__ = ("ned_m", "valid", "yaw_rad")

    def __init__(self) -> None:
        self.valid = False
        self.ned_m: Vec3 = (0.0, 0.0, 0.0)
        self.yaw_rad = 0.0

    def set(self, ned_m: Vec3, yaw_rad: float) -> None:
        self.ned_m = ned_m
        self.yaw_rad = yaw_rad
        self.valid = True

    def for_arming(self, est: Estimate) -> Vec3:
        """Home as it will be after arming (PX4 sets home at arming)."""
        return est.pos_ned_m if est.global_position_valid else self.ned_m

    def apply_mission_requests(
        self, mission: MissionExecutor, est: Estimate, origin: GeoOrigin
    ) -> None:
        """Take the home a flown DO_SET_HOME item asked for (current position or a point)."""
        m = mission
        if m.home_request_current:
            m.home_request_current = False
            if est.global_position_valid:
                self.set(est.pos_ned_m, est.yaw_rad)
        if m.home_request is not None:
            lat, lon, alt = m.home_request
            m.home_request = None
            self.set(origin.to_ned(lat, lon, alt), self.yaw_rad)
