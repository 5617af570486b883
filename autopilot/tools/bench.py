"""``hexsitl bench speed``: real-time factor and start-up latency, measured on the real process.

(a) headless: ``hexsitl run --speedup max --auto-start`` flies the standard 5-minute
    mission with no client attached; (b) the same mission uploaded, started and watched by
    a MAVSDK (native) client with telemetry at its default rates. The factor is sim seconds
    over wall seconds of the flight segment (arm to disarm) that the vehicle itself
    measures, so client connection time does not dilute it. Start-up: wall time from
    process spawn to the first HEARTBEAT datagram and to MAVSDK's health_all_ok.
Each figure is the median of ``runs`` runs; ``--json`` prints them for machines.
"""

from __future__ import annotations

import asyncio
import json
import math
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path

from autopilot.lib.geodesy import PX4_SITL_HOME

TARGET_HEADLESS = 200.0
TARGET_WITH_CLIENT = 150.0  # issue 13
TARGET_FIRST_HEARTBEAT_S = 1.0
TARGET_HEALTH_OK_S = 1.5
MIN_FLIGHT_S = 300.0  # the standard mission takes ~330 s of flight
_FLIGHT_RE = re.compile(r"flight: ([0-9.]+) s sim in ([0-9.]+) s wall")


def standard_mission(
    path: Path, legs: int = 5, leg_m: float = 240.0, spacing_m: float = 30.0, alt_m: float = 20.0
) -> Path:
    """Write the benchmark's QGC .plan: take-off, a lawnmower (~1.3 km at 5 m/s), RTL.

    Five 240 m legs 30 m apart is 5*240 + 4*30 = 1320 m of track: ~265 s at 5 m/s, plus
    take-off, turns and the return, ~5 minutes of flight.
    """
    home = PX4_SITL_HOME
    items: list[dict[str, object]] = []

    def add(cmd: int, frame: int, p: list[float | None]) -> None:
        items.append(
            {
                "type": "SimpleItem",
                "autoContinue": True,
                "command": cmd,
                "doJumpId": len(items) + 1,
                "frame": frame,
                "params": p,
            }
        )

    add(22, 3, [0, 0, 0, None, home.lat_deg, home.lon_deg, alt_m])
    for i in range(legs):
        e = i * spacing_m
        for n in (20.0, 20.0 + leg_m) if i % 2 == 0 else (20.0 + leg_m, 20.0):
            lat, lon, _ = home.to_geodetic(n, e, 0.0)
            add(16, 3, [0, 0, 0, None, lat, lon, alt_m])
    add(20, 2, [0, 0, 0, 0, 0, 0, 0])
    plan = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "hexsitl",
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 2,
            "cruiseSpeed": 5,
            "hoverSpeed": 5,
            "items": items,
            "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m],
        },
        "geoFence": {"version": 2, "polygons": [], "circles": []},
        "rallyPoints": {"version": 2, "points": []},
    }
    path.write_text(json.dumps(plan, indent=1))
    return path


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def open_field_scenario() -> Path:
    """The shipped open-sky scenario (the default world), named as a file so that the
    benchmark flies the same sky whatever the default becomes: buildings' GNSS shadows
    would end it in a failsafe landing."""
    return Path(str(resources.files("sim.scenarios").joinpath("open_field.toml")))


def _vehicle_cmd(plan: Path, api_port: int, extra: list[str]) -> list[str]:
    return [
        sys.executable, "-m", "autopilot.sitl.cli", "run", "--speedup", "max",
        "--mission", str(plan), "--scenario", str(open_field_scenario()),
        "--api-port", str(api_port), "--api-local-port", "0", "--no-gcs-link",
        "--exit-on-land", "--exit-after", "900", *extra,
    ]  # fmt: skip


def _flight_factor(stdout: str) -> float:
    m = _FLIGHT_RE.search(stdout)
    if m is None:
        raise RuntimeError(f"vehicle printed no flight summary:\n{stdout[-2000:]}")
    sim_s, wall_s = float(m.group(1)), float(m.group(2))
    if sim_s < MIN_FLIGHT_S:  # a failsafe landing would benchmark a different flight
        raise RuntimeError(f"the standard mission ended after {sim_s:.0f} s, not ~330 s")
    return sim_s / wall_s if wall_s > 0 else math.inf


def run_headless(plan: Path) -> float:
    proc = subprocess.run(
        _vehicle_cmd(plan, _free_udp_port(), ["--auto-start"]),
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"headless run failed: {proc.stderr[-2000:]}")
    return _flight_factor(proc.stdout)


async def _mavsdk_flight(url: str, plan: Path) -> None:
    from gcs_scripts import fly_plan

    fly_plan.quiet_mavsdk_log()
    opts = fly_plan.FlyOptions(plan=plan, url=url, timeout_s=30.0, rtl=False)
    rc = await fly_plan.run(opts, say=lambda line: None, err=lambda line: print(line))
    if rc != 0:
        raise RuntimeError("MAVSDK flight failed")


def run_with_client(plan: Path) -> float:
    port = _free_udp_port()
    proc = subprocess.Popen(
        _vehicle_cmd(plan, port, []), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        asyncio.run(_mavsdk_flight(f"udpin://127.0.0.1:{port}", plan))
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if proc.returncode != 0:
        raise RuntimeError(f"vehicle failed: {err[-2000:]}")
    return _flight_factor(out)


def _spawn_vehicle(port: int) -> subprocess.Popen[bytes]:
    """``hexsitl run`` on its defaults, its API link sending to ``port``."""
    return subprocess.Popen(
        [sys.executable, "-m", "autopilot.sitl.cli", "run", "--api-port", str(port),
         "--api-local-port", "0", "--no-gcs-link"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _end(proc: subprocess.Popen[bytes]) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def startup_times(plan: Path) -> tuple[float, float]:
    """(s to first HEARTBEAT datagram, s to MAVSDK health_all_ok), each from process spawn.

    Two spawns, each with its client listening before the vehicle starts (as a test script
    does): a raw socket for the first HEARTBEAT, then MAVSDK for health. A MAVSDK started
    after the first HEARTBEAT would discover the vehicle only at the next one, 1 s later."""
    port = _free_udp_port()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sock.settimeout(10.0)
    t0 = time.monotonic()
    proc = _spawn_vehicle(port)
    try:
        from pymavlink.dialects.v20 import common as mav

        parser = mav.MAVLink(None)
        t_hb = math.nan
        while math.isnan(t_hb):
            data = sock.recv(65536)
            for msg in parser.parse_buffer(data) or []:
                if msg.get_msgId() == mav.MAVLINK_MSG_ID_HEARTBEAT:
                    t_hb = time.monotonic() - t0
    finally:
        sock.close()
        _end(proc)
    return t_hb, asyncio.run(_health_time(_free_udp_port()))


async def _health_time(port: int) -> float:
    """Spawn to MAVSDK's health_all_ok, MAVSDK listening on ``port`` before the spawn."""
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.component_type import ComponentType

    m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    proc: subprocess.Popen[bytes] | None = None
    try:
        await m.add_any_connection(f"udpin://127.0.0.1:{port}")
        t0 = time.monotonic()
        proc = _spawn_vehicle(port)
        drone = await m.first_autopilot(timeout_s=10.0)
        if drone is None:
            return math.nan
        telem = TelemetryAsync(drone)
        while not await telem.health_all_ok():
            await asyncio.sleep(0.01)
        return time.monotonic() - t0
    finally:
        m.destroy()
        if proc is not None:
            _end(proc)


def bench_speed(runs: int = 3, as_json: bool = False, with_client: bool = True) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        plan = standard_mission(Path(tmp) / "bench_5min.plan")
        headless = [run_headless(plan) for _ in range(runs)]
        client = [run_with_client(plan) for _ in range(runs)] if with_client else []
        starts = [startup_times(plan) for _ in range(runs)]
    h_med = statistics.median(headless)
    c_med = statistics.median(client) if client else None
    hb_med = statistics.median(s[0] for s in starts)
    ok_med = statistics.median(s[1] for s in starts)
    result: dict[str, object] = {
        "headless_rtf_median": h_med,
        "headless_rtf_runs": headless,
        "headless_target": TARGET_HEADLESS,
        "client_rtf_median": c_med,
        "client_rtf_runs": client,
        "client_target": TARGET_WITH_CLIENT,
        "first_heartbeat_s_median": hb_med,
        "first_heartbeat_target_s": TARGET_FIRST_HEARTBEAT_S,
        "health_ok_s_median": ok_med,
        "health_ok_target_s": TARGET_HEALTH_OK_S,
        "runs": runs,
    }
    if as_json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"hexsitl bench speed ({runs} runs each, medians)")
    print(
        f"  (a) headless, lockstep:       {h_med:7.1f}x real time "
        f"(target {TARGET_HEADLESS:.0f}x, ratio {h_med / TARGET_HEADLESS:.2f})"
        f"  runs: {', '.join(f'{x:.1f}' for x in headless)}"
    )
    if c_med is not None:
        print(
            f"  (b) MAVSDK client attached:   {c_med:7.1f}x real time "
            f"(target {TARGET_WITH_CLIENT:.0f}x, ratio {c_med / TARGET_WITH_CLIENT:.2f})"
            f"  runs: {', '.join(f'{x:.1f}' for x in client)}"
        )
    print(
        f"  start-up to first HEARTBEAT:  {hb_med:.3f} s (target < {TARGET_FIRST_HEARTBEAT_S:g} s)"
    )
    print(f"  start-up to health all OK:    {ok_med:.3f} s (target < {TARGET_HEALTH_OK_S:g} s)")
    return 0
