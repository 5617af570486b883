"""A MAVSDK mission test: upload two waypoints, fly them, return and land at home.

Runs against the real ``hexsitl run`` process of the ``hexsitl_vehicle`` fixture. The
fixture is synchronous; the async body runs through ``hexsitl_vehicle.run`` (no
pytest-asyncio needed). RTL_RETURN_ALT is lowered by the mark to keep the flight short.
"""

from __future__ import annotations

import math
from collections.abc import AsyncIterator
from typing import Any, TypeVar

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from autopilot.harness import ProcessVehicle

T = TypeVar("T")
EARTH_M_PER_DEG = 111_320.0


async def first(stream: AsyncIterator[T]) -> T:
    async for value in stream:
        return value
    raise AssertionError("stream ended")


def item(lat_deg: float, lon_deg: float, alt_m: float) -> MissionItem:
    return MissionItem(
        latitude_deg=lat_deg, longitude_deg=lon_deg, relative_altitude_m=alt_m,
        speed_m_s=5.0, is_fly_through=True, acceptance_radius_m=2.0,
        camera_action=MissionItem.CameraAction.NONE,
        vehicle_action=MissionItem.VehicleAction.NONE,
    )  # fmt: skip


async def fly_square_corner(vehicle: ProcessVehicle) -> dict[str, Any]:
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await m.add_any_connection(vehicle.urls.mavsdk)
    system = await m.first_autopilot(timeout_s=5.0)
    assert system is not None
    telemetry, mission, action = TelemetryAsync(system), MissionAsync(system), ActionAsync(system)
    try:
        home = await first(telemetry.subscribe_home())
        dlat = 15.0 / EARTH_M_PER_DEG  # 15 m north, then 15 m east of home
        dlon = 15.0 / (EARTH_M_PER_DEG * math.cos(math.radians(home.latitude_deg)))
        plan = MissionPlan(
            [
                item(home.latitude_deg + dlat, home.longitude_deg, 10.0),
                item(home.latitude_deg + dlat, home.longitude_deg + dlon, 10.0),
            ]
        )
        await mission.set_return_to_launch_after_mission(True)
        await mission.upload_mission(plan)
        await action.arm()
        await mission.start_mission()
        async for progress in mission.subscribe_mission_progress():
            if progress.total == 2 and progress.current == 2:
                break
        async for armed in telemetry.subscribe_armed():  # RTL lands and disarms
            if not armed:
                break
        pos = await first(telemetry.subscribe_position())
        n_m = (pos.latitude_deg - home.latitude_deg) * EARTH_M_PER_DEG
        e_m = (
            (pos.longitude_deg - home.longitude_deg)
            * EARTH_M_PER_DEG
            * math.cos(math.radians(home.latitude_deg))
        )
        return {"off_home_m": math.hypot(n_m, e_m), "sim_s": vehicle.sim_time_s}
    finally:
        for plugin in (telemetry, mission, action):
            plugin.destroy()
        m.destroy()


@pytest.mark.hexsitl(speedup=10, params={"RTL_RETURN_ALT": 12.0})
def test_mission_returns_home(hexsitl_vehicle: ProcessVehicle) -> None:
    result = hexsitl_vehicle.run(fly_square_corner(hexsitl_vehicle), timeout_s=90.0)
    assert result["off_home_m"] < 3.0  # landed where it took off (RTL)
    # 10 m up, 30 m of legs, ~21 m back and 12 m down: at least 15 s of sim time
    assert result["sim_s"] > 15.0
