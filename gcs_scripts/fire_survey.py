"""Survey an area for fire with MAVSDK (native binding 4.x), as a ground station would.

Asks ``hexsitl plan survey`` (gcs_scripts/survey_plan.py) for a lawnmower over the area with
the camera's ground swath at the survey altitude (the field of view from the vehicle's
CAMERA_INFORMATION) and the chosen side overlap, uploads it (gimbal nadir, camera triggered
by distance), arms, flies it, returns to launch and waits for the disarm. Like every ground
script it is a client over the wire: it imports neither the vehicle nor the simulator.
Meanwhile it collects the fire reports: the STATUSTEXT "Fire N at LAT, LON (CONF%)" always,
and the camera component's CAMERA_IMAGE_CAPTURED fire reports when there is one
(gcs_scripts/fire_reports.py). At the end it prints one row per fire track, optionally also
as CSV.

    python -m gcs_scripts.fire_survey --area "125,-400;125,-200;275,-200;275,-400" --alt 40

Exit codes: 0 flown (with or without fires), 1 no vehicle or a failed step, 2 bad arguments.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import time
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mavsdk.asyncio import Configuration, Mavsdk, MavsdkConnectionError
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.camera import CameraAsync, CameraError
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync, MissionRawError
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from mavsdk.component_type import ComponentType

from gcs_scripts.fire_reports import DetectionLog, FireRecord, format_table, write_csv
from gcs_scripts.fly_plan import FlightError, _arm, _wait_health, script_main
from gcs_scripts.plan_file import PlanItem
from gcs_scripts.survey_plan import (
    CameraFov,
    Home,
    PlanToolError,
    SurveyPlan,
    SurveyRequest,
    UsageError,
    check_request,
    make_plan,
    parse_pairs,
    polygon_from,
)

DEFAULT_URL = "udpin://0.0.0.0:14540"
POLL_S = 0.5
REPORT_EVERY_S = 5.0
HOME_WAIT_S = 10.0
CAMERA_WAIT_S = 10.0
"""How long to wait for the camera's CAMERA_INFORMATION (MAVSDK lists it after asking)."""
DISARM_AFTER_LANDED_S = 10.0

Say = Callable[[str], None]
Clock = Callable[[], Awaitable[float]]


class NoVehicle(FlightError):
    """Nothing answered on the connection URL within the timeout."""


# --- arguments and planning (no vehicle needed) -----------------------------------------


@dataclass(frozen=True, slots=True)
class SurveyOptions:
    """What to survey and how long to wait for each stage (wall-clock seconds)."""

    area_ne_m: tuple[tuple[float, float], ...] | None = None
    area_latlon_deg: tuple[tuple[float, float], ...] | None = None
    alt_m: float = 40.0
    speed_m_s: float = 8.0
    overlap: float = 0.2
    turnaround_m: float = 0.0
    url: str = DEFAULT_URL
    timeout_s: float = 10.0
    health_timeout_s: float = 120.0
    flight_timeout_s: float = 1800.0
    csv: Path | None = None
    plan_out: Path | None = None
    scenario: Path | None = None

    @property
    def request(self) -> SurveyRequest:
        """What the plan tool is asked for."""
        return SurveyRequest(
            self.area_ne_m, self.area_latlon_deg, self.alt_m, self.speed_m_s, self.overlap,
            self.turnaround_m, self.scenario,
        )  # fmt: skip


def add_connection_arguments(p: argparse.ArgumentParser, flight_help: str) -> None:
    """--connect/--url, --timeout, --health-timeout, --flight-timeout (both fire scripts)."""
    p.add_argument(
        "--connect",
        "--url",
        dest="url",
        default=DEFAULT_URL,
        help=f"MAVSDK connection URL ({DEFAULT_URL})",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="seconds to wait for a vehicle to answer (10)",
    )
    p.add_argument("--health-timeout", type=float, default=120.0, metavar="S", help="(120)")
    p.add_argument("--flight-timeout", type=float, default=1800.0, metavar="S", help=flight_help)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="fire_survey",
        description="Plan a lawnmower fire survey over an area, fly it with MAVSDK, collect "
        "the fire detections, return to launch and print a detection table.",
    )
    area = p.add_mutually_exclusive_group(required=True)
    area.add_argument("--area", metavar="N,E;N,E;...", help="area corners, metres about home")
    area.add_argument("--area-latlon", metavar="LAT,LON;...", help="area corners, degrees")
    p.add_argument("--alt", type=float, default=40.0, metavar="M", help="altitude above home (40)")
    p.add_argument("--speed", type=float, default=8.0, metavar="M_S", help="cruise speed (8)")
    p.add_argument(
        "--overlap", type=float, default=0.2, help="side overlap of the camera swaths, [0, 1) (0.2)"
    )
    p.add_argument(
        "--turnaround", type=float, default=0.0, metavar="M", help="line extension, m (0)"
    )
    p.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="world TOML whose no-fly zones the survey keeps out of",
    )
    add_connection_arguments(p, "wall s for the flight")
    p.add_argument("--csv", type=Path, default=None, metavar="FILE", help="detections as CSV")
    p.add_argument(
        "--plan-out", type=Path, default=None, metavar="FILE", help="also save the mission (.plan)"
    )
    p.add_argument(
        "-v", "--verbose", action="store_true", help="show MAVSDK's own debug and info log"
    )
    return p


def options_from_args(ns: argparse.Namespace) -> SurveyOptions:
    """Check the arguments before any connection (UsageError names the flag)."""
    for flag, v, ok, what in (
        ("--alt", ns.alt, ns.alt > 0.0, "> 0"),
        ("--speed", ns.speed, 0.0 < ns.speed <= 20.0, "in (0, 20]"),
        ("--overlap", ns.overlap, 0.0 <= ns.overlap < 1.0, "in [0, 1)"),
        ("--turnaround", ns.turnaround, ns.turnaround >= 0.0, ">= 0"),
        ("--timeout", ns.timeout, ns.timeout > 0.0, "> 0"),
        ("--health-timeout", ns.health_timeout, ns.health_timeout > 0.0, "> 0"),
        ("--flight-timeout", ns.flight_timeout, ns.flight_timeout > 0.0, "> 0"),
    ):
        if not ok or not math.isfinite(v):
            raise UsageError(f"{flag}: {v:g} must be {what}")
    area_ne = area_ll = None
    if ns.area is not None:
        area_ne = tuple(parse_pairs(ns.area, "--area"))
        polygon_from(area_ne, "--area")
    else:
        area_ll = tuple(parse_pairs(ns.area_latlon, "--area-latlon"))
        if any(not (-90.0 <= a <= 90.0 and -180.0 <= b <= 180.0) for a, b in area_ll):
            raise UsageError("--area-latlon: latitude/longitude out of range")
        polygon_from(area_ll, "--area-latlon")
    if ns.scenario is not None and not Path(ns.scenario).is_file():
        raise UsageError(f"--scenario: no such file {ns.scenario}")
    opts = SurveyOptions(
        area_ne_m=area_ne,
        area_latlon_deg=area_ll,
        alt_m=ns.alt,
        speed_m_s=ns.speed,
        overlap=ns.overlap,
        turnaround_m=ns.turnaround,
        url=ns.url,
        timeout_s=ns.timeout,
        health_timeout_s=ns.health_timeout,
        flight_timeout_s=ns.flight_timeout,
        csv=ns.csv,
        plan_out=ns.plan_out,
        scenario=ns.scenario,
    )
    if area_ne is not None:  # metres about home: the tool can check it without a vehicle
        check_request(opts.request)
    return opts


def to_raw_items(items: Sequence[PlanItem]) -> list[Any]:
    """Mission items as MAVSDK MissionRaw items (the same MISSION_ITEM_INT fields)."""
    fields = "seq frame command current autocontinue param1 param2 param3 param4 x y z mission_type"
    return [RawItem(*(getattr(it, n) for n in fields.split())) for it in items]


# --- shared with fire_track: connection, detections, landing -----------------------------


async def connect(m: Any, url: str, timeout_s: float, say: Say) -> Any:
    """The first autopilot on ``url``; NoVehicle when none answers within ``timeout_s``."""
    try:
        await m.add_any_connection(url)
    except MavsdkConnectionError as exc:
        raise FlightError(f"cannot open {url}: {exc}") from None
    say(f"waiting for a vehicle on {url} ...")
    drone = await m.first_autopilot(timeout_s=timeout_s)
    if drone is None:
        raise NoVehicle(f"no vehicle at {url} after {timeout_s:g} s")
    say(f"connected to system {await drone.get_system_id()}")
    return drone


def new_mavsdk() -> Any:
    return Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))


def vehicle_clock(telemetry: Any) -> Clock:
    """Seconds on the vehicle's clock (ATTITUDE time since boot = sim time), or wall-clock
    seconds since this call when the vehicle does not stamp its attitude."""
    t0 = time.monotonic()

    async def now() -> float:
        stamp_us = (await telemetry.attitude_euler()).timestamp_us
        return stamp_us * 1e-6 if stamp_us > 0 else time.monotonic() - t0

    return now


async def home_origin(telemetry: Any, timeout_s: float = HOME_WAIT_S) -> Home:
    deadline = time.monotonic() + timeout_s
    while True:
        h = await telemetry.home()
        lat, lon, alt = h.latitude_deg, h.longitude_deg, h.absolute_altitude_m
        if all(math.isfinite(v) for v in (lat, lon, alt)) and (lat, lon) != (0.0, 0.0):
            return Home(lat, lon, alt)
        if time.monotonic() > deadline:
            raise FlightError(f"no home position within {timeout_s:g} s")
        await asyncio.sleep(0.2)


async def camera_fov(camera: Any, timeout_s: float, say: Say) -> CameraFov | None:
    """The field of view of the first camera MAVSDK lists with optics data (its
    CAMERA_INFORMATION), or None, said, when none does within ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with contextlib.suppress(CameraError):
            for info in (await camera.camera_list()).cameras:
                fov = CameraFov.from_information(
                    info.focal_length_mm,
                    info.horizontal_sensor_size_mm,
                    info.vertical_sensor_size_mm,
                )
                if fov is not None:
                    say(
                        f"camera {info.component_id} {info.model_name}: field of view "
                        f"{math.degrees(fov.hfov_rad):.1f}° x {math.degrees(fov.vfov_rad):.1f}°"
                    )
                    return fov
        await asyncio.sleep(0.2)
    say(
        f"warning: no camera information within {timeout_s:g} s, "
        "planning with the plan tool's default field of view"
    )
    return None


class FireListener:
    """Feeds a DetectionLog from the status texts and (when present) the camera reports."""

    def __init__(self, drone: Any, telemetry: Any, clock: Clock, say: Say) -> None:
        self.log = DetectionLog()
        self.telemetry = telemetry
        self.camera = CameraAsync(drone)
        self.clock = clock
        self.say = say
        self.camera_reports = 0
        self._announced: set[int] = set()
        self._merges_said: set[int] = set()
        self._tasks: list[asyncio.Task[None]] = []

    def start(self) -> None:
        self._tasks = [
            asyncio.create_task(self._texts()),
            asyncio.create_task(self._captures()),
        ]

    def _announce(self, rec: FireRecord, how: str) -> None:
        """One line per new track, from whichever message arrives first, and one per id
        the vehicle merged into it (the table then holds the survivor's row only)."""
        for gone in rec.merged_ids:
            if gone not in self._merges_said:
                self._merges_said.add(gone)
                self.say(
                    f"FIRE {gone} is FIRE {rec.track_id} (one fire) at "
                    f"{rec.lat_deg:.6f}, {rec.lon_deg:.6f} {how}"
                )
        if rec.track_id in self._announced:
            return
        self._announced.add(rec.track_id)
        self.say(
            f"FIRE {rec.track_id} at {rec.lat_deg:.6f}, {rec.lon_deg:.6f} "
            f"({100.0 * rec.confidence:.0f}%) {how}, vehicle t {rec.last_seen_s:.1f} s"
        )

    async def _texts(self) -> None:
        async for st in self.telemetry.subscribe_status_text():
            rec = self.log.add_text(st.text, await self.clock())
            if rec is None:
                self.say(f"vehicle says: [{st.type.name}] {st.text}")
            else:
                self._announce(rec, "(status text)")

    async def _captures(self) -> None:
        async for info in self.camera.subscribe_capture_info():
            pos = info.position
            if self.log.add_capture(
                pos.latitude_deg, pos.longitude_deg, info.file_url, await self.clock()
            ):
                self.camera_reports += 1
                if self.log.latest is not None:
                    self._announce(self.log.latest, "(camera report)")

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self.camera.destroy()


async def wait_landed(
    drone: Any, telemetry: Any, action: Any, deadline: float, say: Say, rtl: bool = True
) -> None:
    """Until disarmed on the ground (or the link closes after landing); RTL first if asked
    and still flying."""
    rtl_sent = False
    landed_since: float | None = None
    disarm_sent = False
    while True:
        now = time.monotonic()
        if now > deadline:
            raise FlightError("flight not over within the --flight-timeout")
        in_air, armed, mode = (
            await telemetry.in_air(),
            await telemetry.armed(),
            await telemetry.flight_mode(),
        )
        if (
            rtl
            and not rtl_sent
            and in_air
            and mode
            not in (
                FlightMode.RETURN_TO_LAUNCH,
                FlightMode.LAND,
            )
        ):
            try:
                await action.return_to_launch()
            except ActionError as exc:
                raise FlightError(f"return to launch refused: {exc.result.name}") from None
            rtl_sent = True
            say("returning to launch")
        if not in_air:
            if landed_since is None:
                landed_since = now
                say("landed")
            if not armed:
                say("disarmed")
                return
            if not await drone.is_connected():
                say("vehicle link closed after landing")
                return
            if now - landed_since > DISARM_AFTER_LANDED_S and not disarm_sent:
                with contextlib.suppress(ActionError):
                    await action.disarm()
                disarm_sent = True
        else:
            landed_since = None
        await asyncio.sleep(POLL_S)


# --- the survey flight --------------------------------------------------------------------


@dataclass(slots=True)
class SurveyResult:
    detections: list[FireRecord]
    photos: int = 0
    camera_reports: int = 0
    mission_start_s: float = math.nan
    """Vehicle clock at mission start (the table's ``first seen`` uses the same clock)."""
    items: int = 0
    coverage_fraction: float = math.nan


async def _fly_survey(
    drone: Any, opts: SurveyOptions, listener: FireListener, result: SurveyResult, say: Say
) -> None:
    telemetry = listener.telemetry
    action = ActionAsync(drone)
    mission_raw = MissionRawAsync(drone)
    try:
        home = await home_origin(telemetry)
        camera = await camera_fov(listener.camera, CAMERA_WAIT_S, say)
        plan = await plan_survey(opts, home, camera)
        items = plan.items
        result.items, result.coverage_fraction = len(items), plan.coverage_fraction
        say(
            f"survey: {plan.lines} lines {plan.line_spacing_m:.1f} m apart (swath "
            f"{plan.swath_width_m:.1f} m at {opts.alt_m:g} m), {plan.path_length_m:.0f} m from "
            f"home and back, planned coverage {100.0 * plan.coverage_fraction:.1f} %, "
            f"{len(items)} items"
        )
        if opts.plan_out is not None:
            say(f"wrote {opts.plan_out}")
        await _wait_health(telemetry, opts.health_timeout_s, say)
        try:
            await mission_raw.upload_mission(to_raw_items(items))
        except MissionRawError as exc:
            raise FlightError(f"mission upload failed: {exc.result.name}") from None
        say(f"uploaded {len(items)} items")
        await _arm(action, say)
        try:
            await mission_raw.start_mission()
        except MissionRawError as exc:
            raise FlightError(f"mission start refused: {exc.result.name}") from None
        result.mission_start_s = await listener.clock()
        say("mission started")
        deadline = time.monotonic() + opts.flight_timeout_s
        await _watch_mission(drone, telemetry, mission_raw, len(items), deadline, listener, say)
        await wait_landed(drone, telemetry, action, deadline, say)
    finally:
        mission_raw.destroy()
        action.destroy()


async def plan_survey(opts: SurveyOptions, home: Home, camera: CameraFov | None) -> SurveyPlan:
    """The plan tool's survey about the vehicle's home (in a thread: MAVSDK's callbacks keep
    running meanwhile); FlightError when it refuses."""
    try:
        return await asyncio.to_thread(make_plan, opts.request, home, camera, opts.plan_out)
    except (PlanToolError, UsageError) as exc:  # UsageError: an --area-latlon seen from home
        raise FlightError(f"cannot plan the survey: {exc}") from None


async def _watch_mission(
    drone: Any,
    telemetry: Any,
    mission_raw: Any,
    total: int,
    deadline: float,
    listener: FireListener,
    say: Say,
) -> None:
    """Progress lines until the mission is finished or the vehicle is back on the ground."""
    shown = 0
    airborne = False
    last_report = -math.inf
    start = time.monotonic()
    while True:
        now = time.monotonic()
        if now > deadline:
            raise FlightError("survey not finished within the --flight-timeout")
        in_air, armed = await telemetry.in_air(), await telemetry.armed()
        airborne = airborne or in_air
        progress = await mission_raw.mission_progress()
        if progress.current > shown:
            shown = min(progress.current, total)
            say(f"mission item {shown}/{total}")
        if await mission_raw.is_mission_finished():
            say("mission finished")
            return
        if airborne and not in_air:
            return  # ended on the ground (its RTL item) before "finished" was seen
        if not armed and not airborne and now - start > 15.0:
            raise FlightError("vehicle disarmed before taking off")
        if now - last_report >= REPORT_EVERY_S:
            last_report = now
            pos = await telemetry.position()
            say(
                f"  mode {(await telemetry.flight_mode()).name:<16} alt "
                f"{pos.relative_altitude_m:6.1f} m  item {max(progress.current, 0)}/{total}  "
                f"fires {len(listener.log)}"
            )
        await asyncio.sleep(POLL_S)


async def survey(opts: SurveyOptions, say: Say = print) -> SurveyResult:
    """Fly the survey on the first autopilot at ``opts.url``; FlightError on failure."""
    m = new_mavsdk()
    try:
        drone = await connect(m, opts.url, opts.timeout_s, say)
        telemetry = TelemetryAsync(drone)
        listener = FireListener(drone, telemetry, vehicle_clock(telemetry), say)
        listener.start()
        result = SurveyResult(detections=[])
        try:
            await _fly_survey(drone, opts, listener, result, say)
        finally:
            await listener.close()
            telemetry.destroy()
        result.detections = listener.log.records
        result.photos = listener.log.photos
        result.camera_reports = listener.camera_reports
        return result
    finally:
        m.destroy()


def result_lines(result: SurveyResult) -> list[str]:
    lines = ["detections (first seen: vehicle clock, s):", *format_table(result.detections)]
    if result.detections and math.isfinite(result.mission_start_s):
        first = min(r.first_seen_s for r in result.detections)
        lines.append(f"first detection {first - result.mission_start_s:.1f} s after mission start")
    lines.append(f"photos {result.photos}, camera fire reports {result.camera_reports}")
    return lines


async def run(opts: SurveyOptions, say: Say = print, err: Say | None = None) -> int:
    try:
        result = await survey(opts, say)
    except FlightError as exc:
        (err or say)(f"fire_survey: error: {exc}")
        return 1
    for line in result_lines(result):
        say(line)
    if opts.csv is not None:
        try:
            write_csv(opts.csv, result.detections)
        except OSError as exc:
            (err or say)(f"fire_survey: error: --csv: {exc}")
            return 1
        say(f"wrote {opts.csv}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return script_main("fire_survey", argv, build_parser, options_from_args, run, (UsageError,))


if __name__ == "__main__":
    raise SystemExit(main())
