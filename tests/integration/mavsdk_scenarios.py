"""Flight scenarios written once against what both MAVSDK Python bindings share.

The native ``mavsdk`` 4.x binding and ``mavsdk-grpc`` have the same plugin methods
(``action.arm()``, ``mission.upload_mission()``, ``param.set_param_float()`` ...) but build
their value types from different modules and spell telemetry subscriptions differently
(``telemetry.subscribe_position()`` vs ``telemetry.position()``). Each test module wraps
its binding in a ``Drone`` with the same small surface; the scenarios here are the
specification both must meet. All waits are wall time, sized from sim time / speed-up.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Coroutine
from typing import Any, Protocol, TypeVar

import pytest

from autopilot.lib.geodesy import GeoOrigin
from tests.integration.missions import HOME, Waypoint

T = TypeVar("T")
MIS_TAKEOFF_ALT_DEFAULT_M = 2.5  # PX4's default, also hexsitl's


def approx_real32(x: float) -> Any:
    return pytest.approx(x, abs=1e-4)  # REAL32 round trip


def approx_deg(x: float) -> Any:
    return pytest.approx(x, abs=2e-7)  # degE7 rounding: 1e-7 deg ~ 1 cm


class Drone(Protocol):
    """One connected vehicle seen through one binding."""

    action: Any
    mission: Any
    param: Any
    offboard: Any
    telemetry: Any
    speedup: float

    def mission_item(self, wp: Waypoint, speed_m_s: float, acceptance_m: float) -> Any: ...
    def mission_plan(self, items: list[Any]) -> Any: ...
    def position_ned_yaw(self, n_m: float, e_m: float, d_m: float, yaw_deg: float) -> Any: ...
    def positions(self) -> AsyncIterator[Any]: ...
    def position_velocity_ned(self) -> AsyncIterator[Any]: ...
    def health(self) -> AsyncIterator[Any]: ...
    def health_all_ok(self) -> AsyncIterator[bool]: ...
    def armed(self) -> AsyncIterator[bool]: ...
    def in_air(self) -> AsyncIterator[bool]: ...
    def landed_state(self) -> AsyncIterator[Any]: ...
    def flight_mode(self) -> AsyncIterator[Any]: ...
    def mission_progress(self) -> AsyncIterator[Any]: ...


def run(coro: Coroutine[Any, Any, T], timeout_s: float) -> T:
    """Run one scenario on a fresh event loop with an overall wall-time limit."""

    async def bounded() -> T:
        async with asyncio.timeout(timeout_s):
            return await coro

    return asyncio.run(bounded())


def wall_s(drone: Drone, sim_s: float, margin_s: float = 10.0) -> float:
    """Wall-time budget for something that takes ``sim_s`` of sim time (3x slack)."""
    return 3.0 * sim_s / drone.speedup + margin_s


async def wait_for(
    stream: AsyncIterator[T], pred: Callable[[T], bool], timeout_s: float, what: str
) -> T:
    """First value of ``stream`` satisfying ``pred``; AssertionError with the last value."""
    last: list[T] = []
    try:
        async with asyncio.timeout(timeout_s):
            async for v in stream:
                last[:] = [v]
                if pred(v):
                    return v
    except TimeoutError:
        pass
    finally:
        aclose = getattr(stream, "aclose", None)
        if aclose is not None:
            await aclose()
    shown = describe(last[0]) if last else "nothing received"
    raise AssertionError(f"{what}: not within {timeout_s:.1f} s wall (last: {shown})")


def describe(v: object) -> str:
    """Readable MAVSDK values (neither binding's types have a useful repr)."""
    if hasattr(v, "__dict__") and not isinstance(v, type):
        inner = ", ".join(f"{k}={describe(x)}" for k, x in vars(v).items() if not k.startswith("_"))
        return f"{type(v).__name__}({inner})"
    if isinstance(v, float):
        return f"{v:.3f}"
    return repr(v)


async def first(stream: AsyncIterator[T], timeout_s: float = 5.0, what: str = "value") -> T:
    return await wait_for(stream, lambda _v: True, timeout_s, what)


async def retry(op: Callable[[], Awaitable[T]], attempts: int = 3) -> T:
    """MAVSDK reports a lost ACK as an error; a ground station simply tries again."""
    for i in range(attempts):
        try:
            return await op()
        except Exception:
            if i == attempts - 1:
                raise
            await asyncio.sleep(0.3)
    raise AssertionError("unreachable")


def horizontal_m(origin: GeoOrigin, lat_deg: float, lon_deg: float) -> tuple[float, float]:
    n, e, _ = origin.to_ned(lat_deg, lon_deg, origin.alt_m)
    return n, e


async def wait_landed_disarmed(d: Drone, timeout_s: float) -> None:
    await wait_for(d.armed(), lambda a: not a, timeout_s, "auto-disarm after landing")
    state = await first(d.landed_state(), what="landed state")
    assert state.name == "ON_GROUND", state


# ------------------------------------------------------------------ scenarios
async def health_and_params(d: Drone) -> None:
    """Health all OK (each field), then MIS_TAKEOFF_ALT read, set, read back, restored."""
    await wait_for(d.health_all_ok(), bool, 15.0, "health_all_ok")
    h = await first(d.health(), what="health")
    fields = (
        "is_gyrometer_calibration_ok", "is_accelerometer_calibration_ok",
        "is_magnetometer_calibration_ok", "is_local_position_ok", "is_global_position_ok",
        "is_home_position_ok", "is_armable",
    )  # fmt: skip
    assert {f: getattr(h, f) for f in fields} == dict.fromkeys(fields, True)

    assert await retry(lambda: d.param.get_param_float("MIS_TAKEOFF_ALT")) == approx_real32(
        MIS_TAKEOFF_ALT_DEFAULT_M
    )
    await retry(lambda: d.param.set_param_float("MIS_TAKEOFF_ALT", 7.5))
    assert await retry(lambda: d.param.get_param_float("MIS_TAKEOFF_ALT")) == approx_real32(7.5)
    await retry(lambda: d.param.set_param_float("MIS_TAKEOFF_ALT", MIS_TAKEOFF_ALT_DEFAULT_M))
    assert await retry(lambda: d.param.get_param_float("MIS_TAKEOFF_ALT")) == approx_real32(
        MIS_TAKEOFF_ALT_DEFAULT_M
    )


async def mission_flight(d: Drone, wps: list[Waypoint]) -> dict[str, float]:
    """Upload 10 waypoints, arm, start from the ground, fly to the end, RTL, auto-disarm."""
    await wait_for(d.health_all_ok(), bool, 15.0, "health_all_ok")
    # RTL at the mission altitude: no climb to the 60 m default, a shorter test.
    await retry(lambda: d.param.set_param_float("RTL_RETURN_ALT", 20.0))
    await d.mission.set_return_to_launch_after_mission(False)
    plan = d.mission_plan([d.mission_item(w, 5.0, 2.0) for w in wps])
    await d.mission.upload_mission(plan)
    back = await d.mission.download_mission()
    got = [(it.latitude_deg, it.longitude_deg, it.relative_altitude_m) for it in back.mission_items]
    assert len(got) == len(wps)
    for (lat, lon, alt), w in zip(got, wps, strict=True):
        assert (lat, lon, alt) == (
            approx_deg(w.lat_deg),
            approx_deg(w.lon_deg),
            approx_real32(w.rel_alt_m),
        )

    await retry(d.action.arm)
    t0 = time.monotonic()
    await d.mission.start_mission()
    await wait_for(d.flight_mode(), lambda m: m.name == "MISSION", 5.0, "MISSION mode")
    # 93 m of legs at <= 5 m/s with 10 corners, plus a 20 m climb: ~60 s sim.
    budget = wall_s(d, 90.0)
    seen: list[int] = []

    def progress_done(p: Any) -> bool:
        if not seen or seen[-1] != p.current:
            seen.append(p.current)
        return bool(p.total == len(wps) and p.current == p.total)

    await wait_for(d.mission_progress(), progress_done, budget, "mission progress to the end")
    assert seen == sorted(seen), f"mission progress went backwards: {seen}"
    deadline = time.monotonic() + 5.0
    while not await d.mission.is_mission_finished():
        assert time.monotonic() < deadline, "is_mission_finished stayed False"
        await asyncio.sleep(0.1)
    mission_wall = time.monotonic() - t0

    await retry(d.action.return_to_launch)
    await wait_for(
        d.flight_mode(), lambda m: m.name == "RETURN_TO_LAUNCH", 5.0, "RETURN_TO_LAUNCH mode"
    )
    # ~12 m back from the last waypoint, 20 m down at <= 1.5 m/s (slower near the
    # ground), disarm 2 s after touchdown: ~25 s sim.
    await wait_landed_disarmed(d, wall_s(d, 60.0))
    pos = await first(d.positions(), what="position")
    n, e = horizontal_m(HOME, pos.latitude_deg, pos.longitude_deg)
    assert math.hypot(n, e) < 1.5, f"landed {math.hypot(n, e):.2f} m from home"
    return {"mission_wall_s": mission_wall, "total_wall_s": time.monotonic() - t0}


async def goto(d: Drone) -> float:
    """Take off, goto a point 30 m N 20 m E at 10 m; arrive within 2 m; land."""
    await wait_for(d.health_all_ok(), bool, 15.0, "health_all_ok")
    await retry(d.action.arm)
    await retry(d.action.takeoff)
    await wait_for(
        d.positions(), lambda p: p.relative_altitude_m > 0.8 * MIS_TAKEOFF_ALT_DEFAULT_M,
        wall_s(d, 10.0), "takeoff",
    )  # fmt: skip
    lat, lon, _ = HOME.to_geodetic(30.0, 20.0, 0.0)
    target_amsl_m = HOME.alt_m + 10.0
    await retry(lambda: d.action.goto_location(lat, lon, target_amsl_m, 0.0))

    def err_m(p: Any) -> float:
        n, e = horizontal_m(HOME, p.latitude_deg, p.longitude_deg)
        return math.sqrt(
            (n - 30.0) ** 2 + (e - 20.0) ** 2 + (p.absolute_altitude_m - target_amsl_m) ** 2
        )

    await wait_for(d.positions(), lambda p: err_m(p) < 2.0, wall_s(d, 30.0), "goto arrival")
    await asyncio.sleep(3.0 * 3.0 / d.speedup)  # ~3 s sim later: still there (holds)
    p = await first(d.positions(), what="position")
    final_err = err_m(p)
    assert final_err < 2.0, f"{final_err:.2f} m from the goto target after holding"
    await retry(d.action.land)
    await wait_landed_disarmed(d, wall_s(d, 30.0))
    return final_err


async def offboard_position(d: Drone) -> float:
    """Arm, initial setpoint, start offboard from the ground, fly to N10 E5 D-8, stop."""
    await wait_for(d.health_all_ok(), bool, 15.0, "health_all_ok")
    await retry(d.action.arm)
    await d.offboard.set_position_ned(d.position_ned_yaw(0.0, 0.0, -3.0, 0.0))
    await d.offboard.start()
    assert await d.offboard.is_active()
    await wait_for(d.flight_mode(), lambda m: m.name == "OFFBOARD", 5.0, "OFFBOARD mode")
    await d.offboard.set_position_ned(d.position_ned_yaw(10.0, 5.0, -8.0, 90.0))

    def err_m(pv: Any) -> float:
        p = pv.position
        return math.sqrt((p.north_m - 10.0) ** 2 + (p.east_m - 5.0) ** 2 + (p.down_m + 8.0) ** 2)

    await wait_for(
        d.position_velocity_ned(),
        lambda pv: err_m(pv) < 1.0,
        wall_s(d, 30.0),
        "offboard position N10 E5 D-8",
    )
    await asyncio.sleep(3.0 * 3.0 / d.speedup)  # ~3 s sim later it has settled there
    final_err = err_m(await first(d.position_velocity_ned(), what="position_velocity_ned"))
    assert final_err < 0.5, f"{final_err:.2f} m from the offboard setpoint after settling"
    # MAVSDK streams the setpoint at 20 Hz *wall*: the vehicle must not call it lost.
    mode = await first(d.flight_mode(), what="flight mode")
    assert mode.name == "OFFBOARD", f"left offboard on its own: {mode.name}"
    await d.offboard.stop()
    await wait_for(d.flight_mode(), lambda m: m.name == "HOLD", 5.0, "HOLD after offboard stop")
    await retry(d.action.land)
    await wait_landed_disarmed(d, wall_s(d, 30.0))
    return final_err


async def position_rate_hz(d: Drone, rate_hz: float, window_wall_s: float = 2.0) -> float:
    """set_rate_position(rate) then the received position rate in sim-time Hz."""
    await retry(lambda: d.telemetry.set_rate_position(rate_hz))
    stream = d.positions()
    try:
        await asyncio.sleep(0.5)  # let the new interval take effect
        async with asyncio.timeout(5.0):
            await anext(stream)  # subscribed and flowing
        n = 0
        t_end = time.monotonic() + window_wall_s
        t0 = time.monotonic()
        try:
            async with asyncio.timeout(window_wall_s):
                async for _ in stream:
                    n += 1
                    if time.monotonic() >= t_end:
                        break
        except TimeoutError:
            pass
        elapsed = time.monotonic() - t0
    finally:
        await stream.aclose()  # type: ignore[attr-defined]
    return n / elapsed / d.speedup


async def gimbal_v2(gimbal: Any, gimbal_lists: AsyncIterator[Any], enums: Any) -> None:
    """MAVSDK's gimbal plugin over Gimbal Protocol v2 (as examples/gimbal.py drives it):
    the gimbal is found (manager on the autopilot, device id 1), primary control is taken
    and shows in GIMBAL_MANAGER_STATUS, angle setpoints show in the gimbal's attitude,
    control is released. ``enums``: the binding's gimbal module (ControlMode, GimbalMode,
    SendMode)."""
    found = await wait_for(gimbal_lists, lambda gl: len(gl.gimbals) > 0, 15.0, "gimbal list")
    (item,) = found.gimbals
    assert (item.gimbal_device_id, item.gimbal_manager_component_id) == (1, 1)
    gid = item.gimbal_id
    await gimbal.take_control(gid, enums.ControlMode.PRIMARY)

    async def control_is(mode: Any) -> Any:
        for _ in range(50):
            st = await gimbal.get_control_status(gid)
            if st.control_mode == mode:
                return st
            await asyncio.sleep(0.1)
        raise AssertionError(f"control mode {st.control_mode}, wanted {mode}")

    await control_is(enums.ControlMode.PRIMARY)
    follow, once = enums.GimbalMode.YAW_FOLLOW, enums.SendMode.ONCE
    for pitch_deg, yaw_deg in ((-45.0, 0.0), (0.0, 30.0)):
        await gimbal.set_angles(gid, 0.0, pitch_deg, yaw_deg, follow, once)
        for _ in range(100):
            e = (await gimbal.get_attitude(gid)).euler_angle_forward
            if abs(e.pitch_deg - pitch_deg) < 1.0 and abs(e.yaw_deg - yaw_deg) < 1.0:
                break
            await asyncio.sleep(0.1)
        assert (e.pitch_deg, e.yaw_deg) == pytest.approx((pitch_deg, yaw_deg), abs=1.0)
    await gimbal.release_control(gid)
    await control_is(enums.ControlMode.NONE)
