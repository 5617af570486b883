"""The ``mavsdk-grpc`` binding (Python over gRPC to its own mavsdk_server) flies the vehicle.

``System.connect()`` starts a mavsdk_server child process; each test gives it its own
gRPC port and kills and reaps that process by PID at the end, so no server outlives
its test.
"""

from __future__ import annotations

import math
import socket
import subprocess
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

import mavsdk_grpc as mavsdk
import mavsdk_grpc.gimbal
import pytest
from mavsdk_grpc.mission import MissionItem, MissionPlan
from mavsdk_grpc.offboard import PositionNedYaw

from tests.integration import mavsdk_scenarios as sc
from tests.integration.missions import Waypoint, ten_waypoints
from tests.integration.vehicle_process import VehicleProcess

pytestmark = [
    pytest.mark.integration,
    # mavsdk_grpc.System locates mavsdk_server with importlib.resources.path (deprecated).
    pytest.mark.filterwarnings("ignore:path is deprecated:DeprecationWarning"),
]
NAN = math.nan


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
    return port


class GrpcDrone:
    """The ``Drone`` surface of mavsdk_scenarios over mavsdk-grpc."""

    def __init__(self, system: Any, speedup: float) -> None:
        self.speedup = speedup
        self.action = system.action
        self.mission = system.mission
        self.param = system.param
        self.offboard = system.offboard
        self.telemetry = system.telemetry
        self.gimbal = system.gimbal

    def mission_item(self, wp: Waypoint, speed_m_s: float, acceptance_m: float) -> Any:
        return MissionItem(
            wp.lat_deg, wp.lon_deg, wp.rel_alt_m, speed_m_s, True, NAN, NAN,
            MissionItem.CameraAction.NONE, NAN, NAN, acceptance_m, NAN, NAN,
            MissionItem.VehicleAction.NONE,
        )  # fmt: skip

    def mission_plan(self, items: list[Any]) -> Any:
        return MissionPlan(items)

    def position_ned_yaw(self, n_m: float, e_m: float, d_m: float, yaw_deg: float) -> Any:
        return PositionNedYaw(n_m, e_m, d_m, yaw_deg)

    def positions(self) -> AsyncIterator[Any]:
        return self.telemetry.position()

    def position_velocity_ned(self) -> AsyncIterator[Any]:
        return self.telemetry.position_velocity_ned()

    def health(self) -> AsyncIterator[Any]:
        return self.telemetry.health()

    def health_all_ok(self) -> AsyncIterator[bool]:
        return self.telemetry.health_all_ok()

    def armed(self) -> AsyncIterator[bool]:
        return self.telemetry.armed()

    def in_air(self) -> AsyncIterator[bool]:
        return self.telemetry.in_air()

    def landed_state(self) -> AsyncIterator[Any]:
        return self.telemetry.landed_state()

    def flight_mode(self) -> AsyncIterator[Any]:
        return self.telemetry.flight_mode()

    def mission_progress(self) -> AsyncIterator[Any]:
        return self.mission.mission_progress()


def _end_server(system: Any) -> None:
    """Kill and reap the mavsdk_server this System started (by its PID)."""
    proc = system._server_process
    if isinstance(proc, subprocess.Popen):
        proc.kill()
        proc.wait(timeout=5)
        system._server_process = None


@asynccontextmanager
async def connected(vehicle: VehicleProcess) -> AsyncIterator[GrpcDrone]:
    system = mavsdk.System(port=free_tcp_port())
    try:
        await system.connect(system_address=f"udpin://0.0.0.0:{vehicle.client_port}")
        assert isinstance(system._server_process, subprocess.Popen), "no mavsdk_server started"
        await sc.wait_for(
            system.core.connection_state(), lambda s: s.is_connected, 10.0, "connection"
        )
        assert vehicle.speedup is not None
        yield GrpcDrone(system, vehicle.speedup)
    finally:
        _end_server(system)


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
    print(f"grpc mission: {times}")


@pytest.mark.timeout(90)
def test_goto_location_arrives_within_2_m(module_vehicle: VehicleProcess) -> None:
    err = scenario(module_vehicle, sc.goto, 80)
    print(f"grpc goto error {err:.2f} m")


@pytest.mark.timeout(90)
def test_offboard_position_ned(module_vehicle: VehicleProcess) -> None:
    err = scenario(module_vehicle, sc.offboard_position, 80)
    print(f"grpc offboard error {err:.2f} m")


@pytest.mark.timeout(60)
def test_set_rate_position_is_honoured(module_vehicle: VehicleProcess) -> None:
    async def body(d: GrpcDrone) -> tuple[float, float]:
        return await sc.position_rate_hz(d, 2.0), await sc.position_rate_hz(d, 10.0)

    slow, fast = scenario(module_vehicle, body, 50)
    print(f"grpc position rate: asked 2 Hz got {slow:.2f}, asked 10 Hz got {fast:.2f}")
    assert slow == pytest.approx(2.0, rel=0.3)
    assert fast == pytest.approx(10.0, rel=0.3)


@pytest.mark.timeout(60)
def test_gimbal_protocol_v2_found_controlled_and_pointed(module_vehicle: VehicleProcess) -> None:
    async def body(d: GrpcDrone) -> None:
        await sc.gimbal_v2(d.gimbal, d.gimbal.gimbal_list(), mavsdk_grpc.gimbal)

    scenario(module_vehicle, body, 50)
