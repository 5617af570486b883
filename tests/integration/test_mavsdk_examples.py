"""The API sequences of MAVSDK-Python's public examples, on the vehicle's plain defaults.

CI cannot fetch the examples (docs/px4_compatibility.md lists them and how they ran), so
these tests, written from scratch, call the same actions in the same order with the
same arguments: ``takeoff_and_land.py`` (arm, takeoff, land) and ``do_orbit.py`` (arm,
takeoff, an orbit of 10 m radius at 2 m/s, 10 m above home, centred ~55 m north-west of
home, then return to launch). Before issue 10 the default world's tower stood under that
orbit, GNSS dropped to no fix, the vehicle failed safe to LAND and the script's
``return_to_launch()`` was denied; the checks here are what the script's user saw.
"""

from __future__ import annotations

import asyncio
import itertools
import math
from typing import Any

import pytest
from mavsdk_grpc.action import OrbitYawBehavior

from tests.integration import mavsdk_scenarios as sc
from tests.integration.missions import HOME
from tests.integration.test_mavsdk_grpc import GrpcDrone, scenario
from tests.integration.vehicle_process import VehicleProcess

pytestmark = [
    pytest.mark.integration,
    pytest.mark.filterwarnings("ignore:path is deprecated:DeprecationWarning"),
]

# do_orbit.py's centre and orbit
ORBIT_LAT_DEG = 47.398036222362471
ORBIT_LON_DEG = 8.5450146439425509
ORBIT_RADIUS_M = 10.0
ORBIT_SPEED_M_S = 2.0
ORBIT_HEIGHT_M = 10.0


async def _arm_and_take_off(d: GrpcDrone) -> None:
    """As the examples: wait for a global position and home, arm, take off."""
    await sc.wait_for(
        d.health(), lambda h: h.is_global_position_ok and h.is_home_position_ok, 30.0,
        "global position and home",
    )  # fmt: skip
    await sc.retry(d.action.arm)
    await sc.retry(d.action.takeoff)
    await sc.wait_for(
        d.positions(), lambda p: p.relative_altitude_m > 2.0, sc.wall_s(d, 10.0), "climb"
    )


async def takeoff_and_land(d: GrpcDrone) -> float:
    """takeoff_and_land.py: arm, takeoff, ~10 s, land; the top altitude reached."""
    await _arm_and_take_off(d)
    await asyncio.sleep(10.0 / d.speedup)  # the example's 10 s, in sim time
    top = (await sc.first(d.positions(), what="position")).relative_altitude_m
    await sc.retry(d.action.land)
    await sc.wait_landed_disarmed(d, sc.wall_s(d, 30.0))
    return float(top)


async def orbit_then_rtl(d: GrpcDrone) -> dict[str, float]:
    """do_orbit.py: orbit NW of home, keep a global position throughout, RTL home."""
    home_amsl_m = (await sc.first(d.positions(), what="position")).absolute_altitude_m
    await _arm_and_take_off(d)
    await asyncio.sleep(10.0 / d.speedup)
    await sc.retry(
        lambda: d.action.do_orbit(
            radius_m=ORBIT_RADIUS_M,
            velocity_ms=ORBIT_SPEED_M_S,
            yaw_behavior=OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER,
            latitude_deg=ORBIT_LAT_DEG,
            longitude_deg=ORBIT_LON_DEG,
            absolute_altitude_m=home_amsl_m + ORBIT_HEIGHT_M,
        )
    )
    cn, ce = sc.horizontal_m(HOME, ORBIT_LAT_DEG, ORBIT_LON_DEG)

    def radius_m(p: Any) -> float:
        n, e = sc.horizontal_m(HOME, p.latitude_deg, p.longitude_deg)
        return math.hypot(n - cn, e - ce)

    await sc.wait_for(
        d.positions(), lambda p: abs(radius_m(p) - ORBIT_RADIUS_M) < 2.0, sc.wall_s(d, 40.0),
        "on the orbit circle",
    )  # fmt: skip
    # one full lap (2 pi 10 m at 2 m/s ~ 31 s sim): on the circle, at height, with GNSS
    bearings: list[float] = []
    worst_radius_err_m = 0.0
    worst_height_err_m = 0.0
    lap_wall_s = 2.0 * math.pi * ORBIT_RADIUS_M / ORBIT_SPEED_M_S / d.speedup
    loop = asyncio.get_running_loop()
    t_end = loop.time() + lap_wall_s
    async for p in d.positions():
        n, e = sc.horizontal_m(HOME, p.latitude_deg, p.longitude_deg)
        bearings.append(math.atan2(e - ce, n - cn))
        worst_radius_err_m = max(worst_radius_err_m, abs(radius_m(p) - ORBIT_RADIUS_M))
        worst_height_err_m = max(worst_height_err_m, abs(p.relative_altitude_m - ORBIT_HEIGHT_M))
        if loop.time() > t_end:
            break
    health = await sc.first(d.health(), what="health")
    assert health.is_global_position_ok, sc.describe(health)
    swept = sum(
        abs(math.remainder(b1 - b0, 2 * math.pi)) for b0, b1 in itertools.pairwise(bearings)
    )
    assert swept > math.pi, f"swept {math.degrees(swept):.0f} deg of the circle"
    assert worst_radius_err_m < 3.0, worst_radius_err_m
    assert worst_height_err_m < 3.0, worst_height_err_m

    await sc.retry(d.action.return_to_launch)  # denied before issue 10 ("no global position")
    await sc.wait_landed_disarmed(d, sc.wall_s(d, 90.0))
    p = await sc.first(d.positions(), what="position")
    n, e = sc.horizontal_m(HOME, p.latitude_deg, p.longitude_deg)
    assert math.hypot(n, e) < 3.0, f"landed {math.hypot(n, e):.1f} m from home"
    return {"radius_err_m": worst_radius_err_m, "height_err_m": worst_height_err_m}


@pytest.mark.timeout(120)
def test_takeoff_and_land_example_sequence(module_vehicle: VehicleProcess) -> None:
    top_m = scenario(module_vehicle, takeoff_and_land, 110)
    assert top_m > 2.0, top_m


@pytest.mark.timeout(200)
def test_do_orbit_example_sequence_orbits_north_west_and_returns(
    module_vehicle: VehicleProcess,
) -> None:
    figures = scenario(module_vehicle, orbit_then_rtl, 190)
    print(f"orbit: {figures}")
