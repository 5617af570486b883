"""DroneKit (the maintained ``dronekit2`` fork) as a user's script: upload, download, fly.

DroneKit speaks the legacy mission protocol (MISSION_COUNT answered with MISSION_ITEM
only, MISSION_REQUEST for downloads) and switches modes through pymavlink's
``set_mode``, which takes the PX4 or ArduPilot path from the *last* HEARTBEAT it heard
from the system, whatever the component: the camera's beat (MAV_AUTOPILOT_INVALID) must
never be the last one, or ``vehicle.mode = ...`` crashes in the ArduPilot path.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.integration.missions import HOME
from tests.integration.vehicle_process import VehicleProcess

dronekit = pytest.importorskip("dronekit")
mavutil = pytest.importorskip("pymavlink.mavutil")

pytestmark = pytest.mark.integration

MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
TAKEOFF_ALT_M = 10.0
WAYPOINT_NORTH_M = 30.0


def _wait(cond: Callable[[], bool], timeout_s: float, what: str, vp: VehicleProcess) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return
        time.sleep(0.1)
    raise AssertionError(f"no {what} within {timeout_s} s:\n{vp.console()}")


def _command(seq: int, command: int, lat: float, lon: float, alt: float) -> Any:
    """A legacy float MISSION_ITEM with autocontinue=1 (PX4, like us, holds at 0)."""
    return dronekit.Command(
        0, 0, seq, MAV_FRAME_GLOBAL_RELATIVE_ALT, command,
        0, 1,  # current, autocontinue
        0.0, 2.0, 0.0, float("nan"),  # hold s, acceptance m, pass-through, yaw
        lat, lon, alt,
    )  # fmt: skip


@pytest.fixture
def vehicle(
    vehicle_factory: Callable[..., VehicleProcess], tmp_path: Path
) -> Iterator[tuple[Any, VehicleProcess]]:
    # DroneKit's mission items are pymavlink v1-dialect classes: MAVLink 1 frames for the
    # whole session, which the vehicle drops unless MAV_PROTO_VER allows them (mavlink.md)
    params = tmp_path / "dronekit.params"
    params.write_text("MAV_PROTO_VER 0\n")
    vp = vehicle_factory(extra=("--params", str(params)))
    v = dronekit.connect(
        f"udpin:127.0.0.1:{vp.client_port}", wait_ready=True, timeout=60, heartbeat_timeout=30
    )
    try:
        yield v, vp
    finally:
        v.close()


@pytest.mark.timeout(240)
def test_dronekit_uploads_downloads_and_flies_a_mission_home(
    vehicle: tuple[Any, VehicleProcess],
) -> None:
    v, vp = vehicle
    assert v._autopilot_type == mavutil.mavlink.MAV_AUTOPILOT_PX4
    wp_lat, wp_lon, _ = HOME.to_geodetic(WAYPOINT_NORTH_M, 0.0, 0.0)
    plan = [
        (MAV_CMD_NAV_TAKEOFF, HOME.lat_deg, HOME.lon_deg, TAKEOFF_ALT_M),
        (MAV_CMD_NAV_WAYPOINT, wp_lat, wp_lon, TAKEOFF_ALT_M),
        (MAV_CMD_NAV_RETURN_TO_LAUNCH, 0.0, 0.0, 0.0),
    ]
    cmds = v.commands
    # no download first: DroneKit answers an empty mission's MISSION_COUNT 0 by asking
    # for item 0 and waits for it for ever (as against PX4 SITL, ArduPilot always has
    # its home at 0)
    cmds.clear()
    for seq, (command, lat, lon, alt) in enumerate(plan):
        cmds.add(_command(seq, command, lat, lon, alt))
    cmds.upload(timeout=30)

    cmds.download()  # back from the vehicle, through MISSION_REQUEST (legacy)
    cmds.wait_ready(timeout=30)
    # DroneKit hides item 0 as ArduPilot's home: on PX4 it is the first mission item
    got = [v._wploader.wp(i) for i in range(v._wploader.count())]
    assert [(c.command, c.autocontinue) for c in got] == [(p[0], 1) for p in plan]
    for c, (_, lat, lon, alt) in zip(got[:2], plan[:2], strict=True):
        assert c.x == pytest.approx(lat, abs=1e-5)  # float32 degrees: ~0.4 m
        assert c.y == pytest.approx(lon, abs=1e-5)
        assert c.z == pytest.approx(alt, abs=0.01)

    # not v.is_armable: it needs ArduPilot's EKF_STATUS_REPORT, which PX4 does not send
    _wait(lambda: (v.gps_0.fix_type or 0) >= 3, 60, "3D fix", vp)
    v.mode = dronekit.VehicleMode("MISSION")  # pymavlink set_mode on the autopilot's beat
    _wait(lambda: v.mode.name == "MISSION", 20, "MISSION mode", vp)

    def armed() -> bool:
        if not v.armed:
            v.armed = True  # again until the pre-arm checks (estimate, home) pass
        return bool(v.armed)

    _wait(armed, 60, "arming", vp)

    top_m = 0.0
    north_m = 0.0

    def flown_and_landed() -> bool:
        nonlocal top_m, north_m
        loc = v.location.global_relative_frame
        if loc.alt is not None:
            top_m = max(top_m, loc.alt)
            n, _, _ = HOME.to_ned(loc.lat, loc.lon, HOME.alt_m)
            north_m = max(north_m, n)
        return top_m > TAKEOFF_ALT_M - 2.0 and not v.armed

    _wait(flown_and_landed, 180, "flight, return and auto-disarm", vp)
    assert north_m > WAYPOINT_NORTH_M - 3.0, north_m  # reached the waypoint
    loc = v.location.global_relative_frame
    n, e, _ = HOME.to_ned(loc.lat, loc.lon, HOME.alt_m)
    assert (n**2 + e**2) ** 0.5 < 3.0, (n, e)  # landed back at home
    # the estimate's relative altitude on the ground, not truth: ~2.6 m of baro/GNSS
    # vertical error after the flight on the GPS-only receiver (seed 1)
    assert abs(loc.alt) < 5.0, loc.alt
