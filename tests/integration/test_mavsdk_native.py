"""The native ``mavsdk`` 4.x binding (ctypes over libcmavsdk) flies the real vehicle.

One vehicle per module; each test connects its own ``Mavsdk`` instance (``udpin`` on the
port the vehicle's API link sends to), runs one scenario and leaves the vehicle landed
and disarmed for the next.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins import gimbal as native_gimbal
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from tests.integration import mavsdk_scenarios as sc
from tests.integration.missions import Waypoint, ten_waypoints
from tests.integration.vehicle_process import VehicleProcess

pytestmark = pytest.mark.integration


class NativeDrone:
    """The ``Drone`` surface of mavsdk_scenarios over the native binding."""

    def __init__(self, system: Any, speedup: float) -> None:
        self.speedup = speedup
        self.action = ActionAsync(system)
        self.mission = MissionAsync(system)
        self.param = ParamAsync(system)
        self.offboard = OffboardAsync(system)
        self.telemetry = TelemetryAsync(system)
        self.gimbal = native_gimbal.GimbalAsync(system)

    def destroy(self) -> None:
        for plugin in (
            self.action, self.mission, self.param, self.offboard, self.telemetry, self.gimbal
        ):  # fmt: skip
            plugin.destroy()

    def mission_item(self, wp: Waypoint, speed_m_s: float, acceptance_m: float) -> Any:
        return MissionItem(
            latitude_deg=wp.lat_deg, longitude_deg=wp.lon_deg, relative_altitude_m=wp.rel_alt_m,
            speed_m_s=speed_m_s, is_fly_through=True, acceptance_radius_m=acceptance_m,
            camera_action=MissionItem.CameraAction.NONE,
            vehicle_action=MissionItem.VehicleAction.NONE,
        )  # fmt: skip

    def mission_plan(self, items: list[Any]) -> Any:
        return MissionPlan(items)

    def position_ned_yaw(self, n_m: float, e_m: float, d_m: float, yaw_deg: float) -> Any:
        return PositionNedYaw(n_m, e_m, d_m, yaw_deg)

    def positions(self) -> AsyncIterator[Any]:
        return self.telemetry.subscribe_position()

    def position_velocity_ned(self) -> AsyncIterator[Any]:
        return self.telemetry.subscribe_position_velocity_ned()

    def health(self) -> AsyncIterator[Any]:
        return self.telemetry.subscribe_health()

    def health_all_ok(self) -> AsyncIterator[bool]:
        return self.telemetry.subscribe_health_all_ok()

    def armed(self) -> AsyncIterator[bool]:
        return self.telemetry.subscribe_armed()

    def in_air(self) -> AsyncIterator[bool]:
        return self.telemetry.subscribe_in_air()

    def landed_state(self) -> AsyncIterator[Any]:
        return self.telemetry.subscribe_landed_state()

    def flight_mode(self) -> AsyncIterator[Any]:
        return self.telemetry.subscribe_flight_mode()

    def mission_progress(self) -> AsyncIterator[Any]:
        return self.mission.subscribe_mission_progress()


@asynccontextmanager
async def connected(vehicle: VehicleProcess) -> AsyncIterator[NativeDrone]:
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await m.add_any_connection(f"udpin://0.0.0.0:{vehicle.client_port}")
        system = await m.first_autopilot(timeout_s=5.0)
        assert system is not None, f"no autopilot discovered:\n{vehicle.console()}"
        assert await system.get_system_id() == 1
        assert vehicle.speedup is not None
        drone = NativeDrone(system, vehicle.speedup)
        try:
            yield drone
        finally:
            drone.destroy()
    finally:
        m.destroy()


def scenario(vehicle: VehicleProcess, body: Any, timeout_s: float) -> Any:
    async def go() -> Any:
        async with connected(vehicle) as drone:
            return await body(drone)

    try:
        return sc.run(go(), timeout_s)
    except BaseException as exc:
        exc.add_note(f"vehicle console (tail):\n{vehicle.console()}")
        raise


@pytest.mark.timeout(60)
def test_connect_health_and_param_round_trip(module_vehicle: VehicleProcess) -> None:
    scenario(module_vehicle, sc.health_and_params, 50)


@pytest.mark.timeout(120)
def test_ten_waypoint_mission_from_the_ground_then_rtl(module_vehicle: VehicleProcess) -> None:
    times = scenario(module_vehicle, lambda d: sc.mission_flight(d, ten_waypoints()), 110)
    print(f"native mission: {times}")


@pytest.mark.timeout(90)
def test_goto_location_arrives_within_2_m(module_vehicle: VehicleProcess) -> None:
    err = scenario(module_vehicle, sc.goto, 80)
    print(f"native goto error {err:.2f} m")


@pytest.mark.timeout(90)
def test_offboard_position_ned(module_vehicle: VehicleProcess) -> None:
    err = scenario(module_vehicle, sc.offboard_position, 80)
    print(f"native offboard error {err:.2f} m")


@pytest.mark.timeout(60)
def test_set_rate_position_is_honoured(module_vehicle: VehicleProcess) -> None:
    async def body(d: NativeDrone) -> tuple[float, float]:
        return await sc.position_rate_hz(d, 2.0), await sc.position_rate_hz(d, 10.0)

    slow, fast = scenario(module_vehicle, body, 50)
    print(f"native position rate: asked 2 Hz got {slow:.2f}, asked 10 Hz got {fast:.2f}")
    assert slow == pytest.approx(2.0, rel=0.3)
    assert fast == pytest.approx(10.0, rel=0.3)


@pytest.mark.timeout(60)
def test_gimbal_protocol_v2_found_controlled_and_pointed(module_vehicle: VehicleProcess) -> None:
    async def body(d: NativeDrone) -> None:
        await sc.gimbal_v2(d.gimbal, d.gimbal.subscribe_gimbal_list(), native_gimbal)

    scenario(module_vehicle, body, 50)
