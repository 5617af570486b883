"""A live terminal view of one vehicle's telemetry, or of a fleet's, with MAVSDK (4.x).

Refreshes about twice a second: position, velocity, attitude, battery, GPS, flight mode,
armed / in-air state, mission progress, the last status text and a detections panel: the
fire tracks heard from STATUSTEXT "Fire N at ..." and, when the vehicle has a camera
component, its CAMERA_IMAGE_CAPTURED fire reports (gcs_scripts/fire_reports.py).
``--once`` prints one snapshot and exits (scripts and tests), ``--duration S`` stops after
S seconds.

Several vehicles (``hexsitl run --vehicles N``): give one connection per vehicle
(``--urls udpin://0.0.0.0:14540,udpin://0.0.0.0:14541``), or one connection that hears
them all (their GCS links all send to 14550: ``--url udpin://0.0.0.0:14550``, which shows
every vehicle heard within DISCOVERY_WINDOW_S of the first; ``--vehicles N`` waits for N);
the view is then one row per sysid.

    python -m gcs_scripts.monitor --url udpin://0.0.0.0:14540
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from mavsdk import log_unsubscribe
from mavsdk.asyncio import Configuration, Mavsdk, MavsdkConnectionError
from mavsdk.asyncio.plugins.camera import CameraAsync
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync, MissionRawError
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.component_type import ComponentType

try:
    from gcs_scripts.fire_reports import DetectionLog, FireRecord, format_panel
    from gcs_scripts.fly_plan import quiet_mavsdk_log
except ImportError:  # run as a file from a checkout: python gcs_scripts/monitor.py
    from fire_reports import (  # type: ignore[no-redef]
        DetectionLog,
        FireRecord,
        format_panel,
    )
    from fly_plan import quiet_mavsdk_log  # type: ignore[no-redef]

DEFAULT_URL = "udpin://0.0.0.0:14540"
REFRESH_S = 0.5
FIRST_DATA_WAIT_S = 3.0  # --once: how long to wait for every stream to arrive once
DISCOVERY_POLL_S = 0.1
DISCOVERY_WINDOW_S = 1.2
"""After the first vehicle, how long to listen for others on the same connection (every
autopilot beats at 1 Hz): several heard -> one row per sysid."""
CLEAR_SCREEN = "\x1b[H\x1b[2J"
NAN = math.nan


@dataclass(frozen=True, slots=True)
class Snapshot:
    """One look at the vehicle; NaN or empty where nothing has arrived yet."""

    sysid: int = 0
    lat_deg: float = NAN
    lon_deg: float = NAN
    rel_alt_m: float = NAN
    vn_m_s: float = NAN
    ve_m_s: float = NAN
    vd_m_s: float = NAN
    roll_deg: float = NAN
    pitch_deg: float = NAN
    yaw_deg: float = NAN
    battery_v: float = NAN
    battery_pct: float = NAN
    gps_fix: str = "?"
    gps_sats: int = 0
    flight_mode: str = "?"
    armed: bool = False
    in_air: bool = False
    landed_state: str = "?"
    mission_current: int = -1
    mission_total: int = 0
    status_text: str = ""
    fires: tuple[FireRecord, ...] = ()
    """Copies of the fire tracks heard so far."""
    photos: int = 0
    vehicle_time_s: float = NAN

    @property
    def complete(self) -> bool:
        """Every periodic stream has arrived at least once (1 Hz ones take a second)."""
        return (
            math.isfinite(self.lat_deg)
            and math.isfinite(self.battery_v)
            and math.isfinite(self.roll_deg)
            and self.gps_fix != "NO_GPS"
            and self.landed_state != "UNKNOWN"
        )


def _f(v: float, spec: str) -> str:
    return format(v, spec) if math.isfinite(v) else "-"


def format_snapshot(s: Snapshot) -> str:
    """The text block of one snapshot (pure, so it can be tested without a vehicle)."""
    ground_speed = math.hypot(s.vn_m_s, s.ve_m_s)
    if s.mission_total > 0:
        mission = f"{max(s.mission_current, 0)}/{s.mission_total}"
    elif s.mission_current >= 0:
        mission = f"{s.mission_current}/?"  # MISSION_CURRENT seen, the mission not downloaded
    else:
        mission = "none"
    return "\n".join(
        [
            f"vehicle {s.sysid}   mode {s.flight_mode}   "
            f"{'ARMED' if s.armed else 'disarmed'}   "
            f"{'in air' if s.in_air else 'on ground'} ({s.landed_state})",
            f"position  lat {_f(s.lat_deg, '.7f')}  lon {_f(s.lon_deg, '.7f')}  "
            f"rel alt {_f(s.rel_alt_m, '.1f')} m",
            f"velocity  N {_f(s.vn_m_s, '.2f')}  E {_f(s.ve_m_s, '.2f')}  "
            f"D {_f(s.vd_m_s, '.2f')} m/s  (ground {_f(ground_speed, '.2f')} m/s)",
            f"attitude  roll {_f(s.roll_deg, '.1f')}  pitch {_f(s.pitch_deg, '.1f')}  "
            f"yaw {_f(s.yaw_deg, '.1f')} deg",
            f"battery   {_f(s.battery_v, '.2f')} V  {_f(s.battery_pct, '.0f')} %",
            f"gps       fix {s.gps_fix}  sats {s.gps_sats}",
            f"mission   {mission}",
            f"status    {s.status_text or '-'}",
            *format_panel(list(s.fires), s.photos, s.lat_deg, s.lon_deg, s.vehicle_time_s),
        ]
    )


def format_rows(snaps: Sequence[Snapshot]) -> str:
    """A fleet: one row per vehicle, by sysid (pure, so it can be tested without one)."""
    lines = [
        "sysid  mode              state              rel alt m    lat deg       lon deg"
        "      gnd m/s  batt %  gps         mission  fires  status"
    ]
    for s in sorted(snaps, key=lambda s: s.sysid):
        if s.mission_total > 0:
            mission = f"{max(s.mission_current, 0)}/{s.mission_total}"
        else:
            mission = f"{s.mission_current}/?" if s.mission_current >= 0 else "none"
        state = f"{'ARMED' if s.armed else 'disarmed'} {'in air' if s.in_air else 'ground'}"
        lines.append(
            f"{s.sysid:5d}  {s.flight_mode:<16}  {state:<17}  {_f(s.rel_alt_m, '9.1f'):>9}  "
            f"{_f(s.lat_deg, '.7f'):>11}  {_f(s.lon_deg, '.7f'):>12}  "
            f"{_f(math.hypot(s.vn_m_s, s.ve_m_s), '7.2f'):>7}  "
            f"{_f(s.battery_pct, '6.0f'):>6}  {s.gps_fix + ' ' + str(s.gps_sats):<10}  "
            f"{mission:>7}  {len(s.fires):5d}  {s.status_text or '-'}"
        )
    return "\n".join(lines)


class Watcher:
    """Latest telemetry of one system, read through MAVSDK's cached getters."""

    def __init__(self, drone: Any, sysid: int) -> None:
        self.sysid = sysid
        self.telemetry = TelemetryAsync(drone)
        self.mission_raw = MissionRawAsync(drone)
        self.camera = CameraAsync(drone)
        self.fires = DetectionLog()
        self.last_status = ""
        self.downloaded_total = 0
        self._tasks: list[asyncio.Task[None]] = []
        self._capture_task: asyncio.Task[None] | None = None

    async def _now_s(self) -> float:
        """Vehicle clock (ATTITUDE time since boot), the time base of the fire panel."""
        stamp_us = (await self.telemetry.attitude_euler()).timestamp_us
        return stamp_us * 1e-6 if stamp_us > 0 else NAN

    async def _follow_status(self) -> None:
        async for st in self.telemetry.subscribe_status_text():
            self.last_status = f"[{st.type.name}] {st.text}"
            self.fires.add_text(st.text, await self._now_s())

    async def _follow_captures(self) -> None:
        async for info in self.camera.subscribe_capture_info():
            pos = info.position
            self.fires.add_capture(
                pos.latitude_deg, pos.longitude_deg, info.file_url, await self._now_s()
            )

    async def _download_mission(self) -> None:
        # MAVSDK learns a mission's length only by transferring it, as QGC does on connect.
        with contextlib.suppress(MissionRawError):
            self.downloaded_total = len(await self.mission_raw.download_mission())

    def start(self, download_mission: bool) -> None:
        self._tasks.append(asyncio.create_task(self._follow_status()))
        self._capture_task = asyncio.create_task(self._follow_captures())
        if download_mission:
            self._tasks.append(asyncio.create_task(self._download_mission()))

    async def settle(self, timeout_s: float) -> None:
        """Wait (bounded) for the mission download, so a single snapshot has the total."""
        pending = [t for t in self._tasks[1:] if not t.done()]
        if pending:
            await asyncio.wait(pending, timeout=timeout_s)

    async def close(self) -> None:
        status, *downloads = self._tasks
        for task in downloads:
            if not task.done():
                # The download blocks an executor thread: stop it in MAVSDK, then let it end.
                with contextlib.suppress(MissionRawError):
                    await self.mission_raw.cancel_mission_download()
                await asyncio.wait([task], timeout=5.0)
        for task in [status] + ([self._capture_task] if self._capture_task else []):
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self.camera.destroy()
        self.mission_raw.destroy()
        self.telemetry.destroy()

    async def snapshot(self) -> Snapshot:
        t = self.telemetry
        pos = await t.position()
        vel = await t.velocity_ned()
        att = await t.attitude_euler()
        bat = await t.battery()
        gps = await t.gps_info()
        progress = await self.mission_raw.mission_progress()
        return Snapshot(
            sysid=self.sysid,
            lat_deg=pos.latitude_deg,
            lon_deg=pos.longitude_deg,
            rel_alt_m=pos.relative_altitude_m,
            vn_m_s=vel.north_m_s,
            ve_m_s=vel.east_m_s,
            vd_m_s=vel.down_m_s,
            roll_deg=att.roll_deg,
            pitch_deg=att.pitch_deg,
            yaw_deg=att.yaw_deg,
            battery_v=bat.voltage_v,
            battery_pct=bat.remaining_percent,
            gps_fix=gps.fix_type.name,
            gps_sats=gps.num_satellites,
            flight_mode=(await t.flight_mode()).name,
            armed=await t.armed(),
            in_air=await t.in_air(),
            landed_state=(await t.landed_state()).name,
            mission_current=progress.current,
            mission_total=progress.total if progress.total > 0 else self.downloaded_total,
            status_text=self.last_status,
            fires=tuple(dataclasses.replace(r) for r in self.fires.records),
            photos=self.fires.photos,
            vehicle_time_s=(att.timestamp_us * 1e-6) if att.timestamp_us > 0 else NAN,
        )


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="monitor", description="Live telemetry view (MAVSDK).")
    p.add_argument("--url", default=DEFAULT_URL, help=f"MAVSDK connection URL ({DEFAULT_URL})")
    p.add_argument(
        "--urls",
        default=None,
        metavar="URL,URL,...",
        help="several connections (one per vehicle of a fleet); --url is then ignored",
    )
    p.add_argument(
        "--vehicles",
        type=int,
        default=None,
        metavar="N",
        help="wait (up to --timeout) for N vehicles (default: one per connection); more "
        "than one: one row per sysid",
    )
    p.add_argument(
        "--timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="seconds to wait for a vehicle to answer (30)",
    )
    p.add_argument("--once", action="store_true", help="print one snapshot and exit")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    p.add_argument("--no-clear", action="store_true", help="append snapshots instead of redrawing")
    p.add_argument(
        "--no-download",
        action="store_true",
        help="stay passive: do not download the mission to learn its length",
    )
    p.add_argument(
        "-v", "--verbose", action="store_true", help="show MAVSDK's own debug and info log"
    )
    return p


async def monitor(
    url: str,
    timeout_s: float,
    once: bool,
    duration_s: float | None,
    clear: bool,
    out: Callable[[str], None],
    download_mission: bool = True,
    urls: Sequence[str] = (),
    vehicles: int | None = None,
) -> int:
    """Watch the first autopilot on ``url`` (or every vehicle on ``urls``: one row each);
    0 when done, 1 when no vehicle (or fewer than ``vehicles``) answered."""
    conns = list(urls) or [url]
    expect = vehicles if vehicles is not None else len(conns)
    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        for u in conns:
            try:
                await m.add_any_connection(u)
            except MavsdkConnectionError as exc:
                print(f"monitor: error: cannot open {u}: {exc}", file=sys.stderr)
                return 1
        where = ", ".join(conns)
        drone = await m.first_autopilot(timeout_s=timeout_s)
        if drone is None:
            print(
                f"monitor: error: no vehicle answered on {where} within {timeout_s:g} s",
                file=sys.stderr,
            )
            return 1
        if expect > 1:
            drones = await _autopilots(m, expect, timeout_s)
            if len(drones) < expect:
                print(
                    f"monitor: error: {len(drones)} of {expect} vehicles answered on {where} "
                    f"within {timeout_s:g} s",
                    file=sys.stderr,
                )
                return 1
            return await _monitor_fleet(drones, once, duration_s, clear, out, download_mission)
        if vehicles is None:  # one connection: does it hear a fleet (a shared GCS port)?
            drones = await _autopilots(m, 1 << 30, DISCOVERY_WINDOW_S)
            if len(drones) > 1:
                return await _monitor_fleet(drones, once, duration_s, clear, out, download_mission)
        watcher = Watcher(drone, await drone.get_system_id())
        watcher.start(download_mission)
        try:
            if once:
                deadline = time.monotonic() + FIRST_DATA_WAIT_S
                await watcher.settle(FIRST_DATA_WAIT_S)
                snap = await watcher.snapshot()
                while not snap.complete and time.monotonic() < deadline:
                    await asyncio.sleep(0.1)
                    snap = await watcher.snapshot()
                out(format_snapshot(snap))
                return 0
            end = None if duration_s is None else time.monotonic() + duration_s
            while end is None or time.monotonic() < end:
                text = format_snapshot(await watcher.snapshot())
                out(CLEAR_SCREEN + text if clear else text + "\n")
                await asyncio.sleep(REFRESH_S)
            return 0
        finally:
            await watcher.close()
    finally:
        m.destroy()


async def _autopilots(m: Any, expect: int, timeout_s: float) -> list[tuple[int, Any]]:
    """(sysid, system) of every autopilot heard, once ``expect`` are or at the timeout."""
    deadline = time.monotonic() + timeout_s
    while True:
        found = []
        for system in await m.get_systems():
            if await system.has_autopilot():
                found.append((await system.get_system_id(), system))
        if len(found) >= expect or time.monotonic() >= deadline:
            return sorted(found, key=lambda f: int(f[0]))
        await asyncio.sleep(DISCOVERY_POLL_S)


async def _monitor_fleet(
    drones: list[tuple[int, Any]],
    once: bool,
    duration_s: float | None,
    clear: bool,
    out: Callable[[str], None],
    download_mission: bool,
) -> int:
    """One row per vehicle, refreshed as the single view is."""
    watchers = [Watcher(drone, sysid) for sysid, drone in drones]
    for w in watchers:
        w.start(download_mission)
    try:
        if once:
            deadline = time.monotonic() + FIRST_DATA_WAIT_S
            await asyncio.gather(*(w.settle(FIRST_DATA_WAIT_S) for w in watchers))
            snaps = [await w.snapshot() for w in watchers]
            while not all(s.complete for s in snaps) and time.monotonic() < deadline:
                await asyncio.sleep(0.1)
                snaps = [await w.snapshot() for w in watchers]
            out(format_rows(snaps))
            return 0
        end = None if duration_s is None else time.monotonic() + duration_s
        while end is None or time.monotonic() < end:
            text = format_rows([await w.snapshot() for w in watchers])
            out(CLEAR_SCREEN + text if clear else text + "\n")
            await asyncio.sleep(REFRESH_S)
        return 0
    finally:
        for w in watchers:
            await w.close()


def main(argv: Sequence[str] | None = None) -> int:
    ns = build_parser().parse_args(argv)
    if ns.timeout <= 0 or (ns.duration is not None and ns.duration <= 0):
        print("monitor: error: --timeout and --duration must be > 0", file=sys.stderr)
        return 2
    urls = [u.strip() for u in ns.urls.split(",") if u.strip()] if ns.urls else []
    if ns.vehicles is not None and not 1 <= ns.vehicles <= 64:
        print(f"monitor: error: --vehicles: {ns.vehicles} out of range 1..64", file=sys.stderr)
        return 2
    clear = sys.stdout.isatty() and not ns.no_clear

    def out(text: str) -> None:
        print(text, flush=True)

    if not ns.verbose:
        quiet_mavsdk_log()
    try:
        return asyncio.run(
            monitor(
                ns.url,
                ns.timeout,
                ns.once,
                ns.duration,
                clear,
                out,
                not ns.no_download,
                urls,
                ns.vehicles,
            )
        )
    except KeyboardInterrupt:
        return 0
    finally:
        if not ns.verbose:
            log_unsubscribe()


if __name__ == "__main__":
    raise SystemExit(main())
