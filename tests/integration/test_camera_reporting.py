"""Fire detections reach unmodified clients through the camera component (compid 100).

The real vehicle flies the default fire scenario (sim/scenarios/fire_survey.toml: one
ignition at (200, -300) m N/E of home at t = 0, head spreading at 0.5 m/s) on its own
(``--mission`` + ``--auto-start``): take off to 40 m, fly over the ignition, loiter 20 s,
RTL. The camera points at nadir from power-on. pymavlink, MAVSDK native and
MAVSDK gRPC each have to see the camera, get a CAMERA_IMAGE_CAPTURED / capture_info whose
position lies within 15 m of the true fire (the fire model's burnt area at the report
time, rebuilt in this process from the same seed), and take a photo on request.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import math
import socket
import subprocess
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from pathlib import Path
from typing import Any, TypeVar
from urllib.parse import parse_qs, urlsplit

import pytest
from shapely.geometry import Point

from autopilot.msg.mission_item import MissionItem
from autopilot.sitl.qgc_plan import save_plan
from sim.fire import FireModel
from sim.world import load_scenario
from tests.integration import mavsdk_scenarios as sc
from tests.integration.mav_client import MavClient
from tests.integration.vehicle_process import VehicleProcess

pytestmark = [
    pytest.mark.integration,
    pytest.mark.filterwarnings("ignore:path is deprecated:DeprecationWarning"),  # mavsdk_grpc
]

T = TypeVar("T")
REPO = Path(__file__).resolve().parents[2]
FIRE_SCENARIO = REPO / "sim" / "scenarios" / "fire_survey.toml"
SEED = 1
CAMERA = 100
FIRE_NE_M = (200.0, -300.0)
SURVEY_ALT_M = 40.0
LOITER_S = 20.0
MAX_ERROR_M = 15.0
FIRE_SIM_S = 130.0
"""Sim time by which the fire has been reported: ~15 s climb, ~80 s to the fire at cruise
(first report at ~96 s with seed 1), then a report every 5 s during the loiter."""


# ---- the flight and the truth ------------------------------------------------------------


def fire_plan(path: Path) -> Path:
    """Take off to 40 m, waypoint over the ignition, loiter 20 s there, RTL."""
    home = load_scenario(FIRE_SCENARIO).home
    lat, lon, _ = home.to_geodetic(*FIRE_NE_M, 0.0)
    here = (round(home.lat_deg * 1e7), round(home.lon_deg * 1e7))
    there = (round(lat * 1e7), round(lon * 1e7))
    nan = math.nan
    items = (
        MissionItem(0, 3, 22, 0, 1, 0.0, 0.0, 0.0, nan, *here, SURVEY_ALT_M),
        MissionItem(1, 3, 16, 0, 1, 0.0, 2.0, 0.0, nan, *there, SURVEY_ALT_M),
        MissionItem(2, 3, 19, 0, 1, LOITER_S, 0.0, 0.0, nan, *there, SURVEY_ALT_M),
        MissionItem(3, 2, 20, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0),
    )
    return save_plan(path, items, (home.lat_deg, home.lon_deg, home.alt_m))


@functools.cache
def true_fire() -> FireModel:
    """The fire the vehicle process simulates (same scenario and seed, built the same way)."""
    from autopilot.sitl.vehicle import Vehicle, VehicleConfig

    scenario = load_scenario(FIRE_SCENARIO)
    v = Vehicle(VehicleConfig(seed=SEED, scenario=scenario, home=scenario.home))
    fire = v.payload_sim.fire
    assert isinstance(fire, FireModel)
    return fire


def fire_error_m(lat_deg: float, lon_deg: float, t_s: float) -> float:
    """Distance from a reported position to the area the true fire has reached by t_s."""
    home = load_scenario(FIRE_SCENARIO).home
    n, e, _ = home.to_ned(lat_deg, lon_deg, home.alt_m)
    return float(true_fire().perimeter(t_s).distance(Point(n, e)))


def fire_query(url: str) -> dict[str, float] | None:
    """``hexsitl://fire/<id>?conf=..&temp_k=..&new=..&n=..&t_s=..`` -> the numbers and id."""
    parts = urlsplit(url)
    if parts.scheme != "hexsitl" or parts.netloc != "fire":
        return None
    q = {k: float(v[0]) for k, v in parse_qs(parts.query).items()}
    q["id"] = float(parts.path.strip("/"))
    return q


def start_flight(factory: Callable[..., VehicleProcess], tmp_path: Path) -> VehicleProcess:
    plan = fire_plan(tmp_path / "fire.plan")
    return factory(
        seed=SEED,
        extra=("--scenario", str(FIRE_SCENARIO), "--mission", str(plan), "--auto-start"),
    )


def budget_s(vp: VehicleProcess, sim_s: float) -> float:
    speed = vp.speedup if vp.speedup is not None else 10.0
    return 3.0 * sim_s / speed + 10.0


# ---- pymavlink ---------------------------------------------------------------------------


@pytest.mark.timeout(90)
def test_pymavlink_reads_the_fire_from_camera_image_captured(
    vehicle_factory: Callable[..., VehicleProcess], tmp_path: Path
) -> None:
    true_fire()  # build the truth before the clock starts
    vp = start_flight(vehicle_factory, tmp_path)
    t0 = time.monotonic()
    with MavClient(vp.client_port) as gcs:
        gcs.mav.command_long_send(gcs.sysid, CAMERA, 512, 0, 259, math.nan, 0, 0, 0, 0, 0)
        ack = gcs.recv("COMMAND_ACK", command=512)
        info = gcs.recv("CAMERA_INFORMATION")
        assert (ack.get_srcComponent(), ack.result, info.get_srcComponent()) == (CAMERA, 0, CAMERA)
        assert (info.resolution_h, info.resolution_v) == (640, 512)

        texts: list[str] = []
        found: tuple[Any, dict[str, float], float] | None = None
        deadline = time.monotonic() + budget_s(vp, FIRE_SIM_S)
        while found is None and time.monotonic() < deadline:
            m = gcs.conn.recv_match(
                type=["CAMERA_IMAGE_CAPTURED", "STATUSTEXT"], blocking=True, timeout=1.0
            )
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                texts.append(m.text)
                continue
            assert m.get_srcComponent() == CAMERA
            q = fire_query(m.file_url)
            if q is None:
                continue
            err = fire_error_m(m.lat * 1e-7, m.lon * 1e-7, q["t_s"])
            if err <= MAX_ERROR_M:
                found = (m, q, err)
        assert found is not None, f"no fire within {MAX_ERROR_M} m:\n{vp.console()}"
        texts += [m.text for m in gcs.collect("STATUSTEXT", 0.5)]
        cap, q, err = found
        wall = time.monotonic() - t0
        print(f"pymavlink: fire {q['id']:.0f} at t = {q['t_s']} s sim, {err:.1f} m from the "
              f"true fire, conf {q['conf']}, {wall:.1f} s wall")  # fmt: skip
        assert cap.capture_result == 1 and 0.0 < q["conf"] <= 1.0 and q["temp_k"] > 300.0
        # the STATUSTEXT of the same track, same position (6 decimals vs degE7)
        tag = f"Fire {q['id']:.0f} at "
        said = [t for t in texts if t.startswith(tag)]
        assert said, texts
        lat, lon = (float(x) for x in said[0][len(tag) :].split(" (")[0].split(", "))
        if q["new"] == 1.0:
            assert (lat, lon) == (pytest.approx(cap.lat * 1e-7, abs=2e-6),
                                  pytest.approx(cap.lon * 1e-7, abs=2e-6))  # fmt: skip
    assert vp.stop() == 0
    # the tlog has the camera's frames as well
    from pymavlink import mavutil

    assert vp.log_dir is not None
    log = mavutil.mavlink_connection(str(vp.log_dir / "flight.tlog"))
    n_caps = 0
    while (m := log.recv_match(type="CAMERA_IMAGE_CAPTURED")) is not None:
        n_caps += m.get_srcComponent() == CAMERA
    log.close()
    assert n_caps >= 1


# ---- MAVSDK, both bindings ---------------------------------------------------------------


class CameraApi:
    """The Camera plugin calls the test uses, over either binding."""

    def __init__(
        self,
        camera_list: Callable[[], AsyncIterator[Any]],
        capture_info: Callable[[], AsyncIterator[Any]],
        take_photo: Callable[[int], Awaitable[Any]],
        list_photos: Callable[[int], Awaitable[list[Any]]],
    ) -> None:
        self.camera_list = camera_list
        self.capture_info = capture_info
        self.take_photo = take_photo
        self.list_photos = list_photos


async def step(what: str, aw: Awaitable[T], timeout_s: float) -> T:
    """``aw`` within ``timeout_s`` wall, or an AssertionError that says which step hung."""
    try:
        async with asyncio.timeout(timeout_s):
            return await aw
    except TimeoutError:
        raise AssertionError(f"{what}: no answer within {timeout_s:.0f} s wall") from None


async def next_capture(
    queue: asyncio.Queue[Any], pred: Callable[[Any], bool], timeout_s: float, what: str
) -> Any:
    seen: list[str] = []
    try:
        async with asyncio.timeout(timeout_s):
            while True:
                ci = await queue.get()
                seen.append(f"{ci.index}:{ci.file_url}")
                if pred(ci):
                    return ci
    except TimeoutError:
        pass
    raise AssertionError(f"{what}: not within {timeout_s:.0f} s wall (seen {seen})")


def is_true_fire(ci: Any) -> bool:
    q = fire_query(ci.file_url)
    if q is None:
        return False
    return (
        fire_error_m(ci.position.latitude_deg, ci.position.longitude_deg, q["t_s"]) <= MAX_ERROR_M
    )


async def camera_scenario(cam: CameraApi, vp: VehicleProcess, earlier: int) -> dict[str, Any]:
    """Camera listed; take_photo yields its capture; the fire arrives as capture_info;
    list_photos(ALL) fills in the ``earlier`` captures made before MAVSDK connected
    (MAVSDK re-requests each missing index from the camera)."""
    t0 = time.monotonic()
    cameras = await sc.wait_for(
        cam.camera_list(), lambda cl: any(c.component_id == CAMERA for c in cl.cameras),
        10.0, "camera 100 in camera_list",
    )  # fmt: skip
    info = next(c for c in cameras.cameras if c.component_id == CAMERA)
    assert (info.horizontal_resolution_px, info.vertical_resolution_px) == (640, 512)
    assert info.focal_length_mm == pytest.approx(13.13, abs=0.01)

    queue: asyncio.Queue[Any] = asyncio.Queue()

    async def pump() -> None:
        async for ci in cam.capture_info():
            queue.put_nowait(ci)

    task = asyncio.create_task(pump())
    try:
        await asyncio.sleep(0.3)  # subscribed
        await step("take_photo", cam.take_photo(CAMERA), 10.0)
        photo = await next_capture(
            queue, lambda ci: ci.file_url.startswith("hexsitl://photo/"), 5.0, "photo"
        )
        # index >= earlier: the auto-started flight may have reported a fire meanwhile
        assert (photo.component_id, photo.is_success) == (CAMERA, True)
        assert photo.index >= earlier
        lat0, lon0 = photo.position.latitude_deg, photo.position.longitude_deg

        want = list(range(photo.index + 1))
        listed: list[int] = []
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            photos = await step("list_photos", cam.list_photos(CAMERA), 5.0)
            listed = sorted(p.index for p in photos)
            if listed[: len(want)] == want:
                break
            await asyncio.sleep(0.25)
        assert listed[: len(want)] == want, listed

        fire = await next_capture(queue, is_true_fire, budget_s(vp, FIRE_SIM_S), "true fire")
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError, TimeoutError):
            await asyncio.wait_for(task, 5.0)
    q = fire_query(fire.file_url)
    assert q is not None and fire.is_success and fire.index > photo.index
    err = fire_error_m(fire.position.latitude_deg, fire.position.longitude_deg, q["t_s"])
    assert fire.attitude_euler_angle.pitch_deg == pytest.approx(-90.0, abs=1.0)  # nadir
    return {
        "photo_at": (round(lat0, 7), round(lon0, 7)),
        "fire": fire.file_url,
        "error_m": round(err, 1),
        "wall_s": round(time.monotonic() - t0, 1),
    }


def photos_before_mavsdk(vp: VehicleProcess, n: int) -> None:
    """Two shots taken through pymavlink before MAVSDK connects (a client joining late)."""
    with MavClient(vp.client_port) as gcs:
        for k in range(n):
            gcs.mav.command_long_send(gcs.sysid, CAMERA, 2000, 0, 0, 0, 1, k + 1, 0, 0, 0)
            assert gcs.recv("COMMAND_ACK", command=2000).result == 0
            assert gcs.recv("CAMERA_IMAGE_CAPTURED").image_index == k


@pytest.mark.timeout(90)
def test_mavsdk_native_camera_capture_info_and_take_photo(
    vehicle_factory: Callable[..., VehicleProcess], tmp_path: Path
) -> None:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.camera import CameraAsync
    from mavsdk.plugins.camera import PhotosRange

    true_fire()
    vp = start_flight(vehicle_factory, tmp_path)
    photos_before_mavsdk(vp, 2)

    async def go() -> dict[str, Any]:
        m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await step("connect", m.add_any_connection(f"udpin://0.0.0.0:{vp.client_port}"), 10.0)
            system = await m.first_autopilot(timeout_s=5.0)
            assert system is not None, vp.console()
            cam = CameraAsync(system)
            try:
                api = CameraApi(
                    cam.subscribe_camera_list, cam.subscribe_capture_info, cam.take_photo,
                    lambda c: cam.list_photos(c, PhotosRange.ALL),
                )  # fmt: skip
                return await camera_scenario(api, vp, earlier=2)
            finally:
                cam.destroy()
        finally:
            m.destroy()

    print(f"native: {sc.run(go(), 70.0)}")


def _free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
    return port


@pytest.mark.timeout(90)
def test_mavsdk_grpc_camera_capture_info_and_take_photo(
    vehicle_factory: Callable[..., VehicleProcess], tmp_path: Path
) -> None:
    import mavsdk_grpc as mavsdk
    from mavsdk_grpc.camera import PhotosRange

    true_fire()
    vp = start_flight(vehicle_factory, tmp_path)
    photos_before_mavsdk(vp, 2)

    async def go() -> dict[str, Any]:
        system = mavsdk.System(port=_free_tcp_port())
        try:
            url = f"udpin://0.0.0.0:{vp.client_port}"
            await step("mavsdk_server start", system.connect(system_address=url), 20.0)
            await sc.wait_for(
                system.core.connection_state(), lambda s: s.is_connected, 10.0, "connection"
            )
            c = system.camera
            api = CameraApi(
                c.camera_list, c.capture_info, c.take_photo,
                lambda cid: c.list_photos(cid, PhotosRange.ALL),
            )  # fmt: skip
            return await camera_scenario(api, vp, earlier=2)
        finally:
            proc = system._server_process
            if isinstance(proc, subprocess.Popen):
                proc.kill()
                proc.wait(timeout=5)

    print(f"grpc: {sc.run(go(), 70.0)}")
