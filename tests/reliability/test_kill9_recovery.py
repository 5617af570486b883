"""kill -9 in the middle of a mission loses at most the last wall second of the logs.

The real process flies the benchmark's mission at ``--speedup max`` with a log directory;
the test listens to its telemetry (``time_boot_ms``: how far the vehicle got) and kills it
with SIGKILL a few wall seconds in. The logs are flushed every 0.5 wall s (the promise: at
least once a wall second), so the flight log must reach within 1 s x speed-up of the last
telemetry (x 1.25: the speed-up varies on a shared host), the tlog likewise,
events/detections/run.json must parse, and
``hexsitl report`` must draw the flight and say it was cut short.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import struct
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from autopilot.sitl import cli
from autopilot.sitl.flight_log import STREAM_FILE, load_flight_log
from autopilot.tools.bench import open_field_scenario, standard_mission
from tests.integration.vehicle_process import start_vehicle

FLY_WALL_S = 4.0
FLUSH_WALL_S = 1.0  # the promise (runner.LOG_FLUSH_PERIOD_US is 0.5 s)
SLACK = 1.25  # the speed-up measured over the run is an average: allow it 25 % more
OUTER_HZ = 50
ARMED = 128  # MAV_MODE_FLAG_SAFETY_ARMED
CLOCKED = ("ATTITUDE", "GLOBAL_POSITION_INT")  # the autopilot's time_boot_ms (others send 0)


def tlog_span_s(path: Path) -> float:
    """Sim seconds between the first and the last frame stamp of a .tlog (cut anywhere)."""
    data = path.read_bytes()
    first = struct.unpack(">Q", data[:8])[0]
    parser = mav.MAVLink(None)
    last = first
    i = 0
    while i + 8 + 12 <= len(data):  # stamp, then a MAVLink 2 frame of >= 12 bytes
        stamp = struct.unpack(">Q", data[i : i + 8])[0]
        n = 12 + data[i + 9] + (13 if data[i + 10] & 1 else 0)  # header+crc, payload, signature
        if i + 8 + n > len(data):
            break
        if parser.parse_buffer(data[i + 8 : i + 8 + n]):
            last = stamp
        i += 8 + n
    return (last - first) / 1e6


def test_kill9_mid_mission_keeps_everything_up_to_the_last_flush(tmp_path: Path) -> None:
    plan = standard_mission(tmp_path / "mission.plan")
    log_dir = tmp_path / "log"
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.5)
    port = sock.getsockname()[1]
    extra = ("--mission", str(plan), "--auto-start", "--scenario", str(open_field_scenario()))
    vp = start_vehicle(tmp_path, log_dir=log_dir, speedup="max", client_port=port, extra=extra)
    rx = mav.MAVLink(None)
    first: tuple[float, float] | None = None  # (wall s, sim s) of the first telemetry
    last = (0.0, 0.0)
    armed = False
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            data = sock.recv(65536)
            wall = time.monotonic()
            for m in rx.parse_buffer(data) or []:
                if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1:
                    armed = armed or bool(m.base_mode & ARMED)
                if m.get_type() in CLOCKED and m.get_srcComponent() == 1:
                    t = m.time_boot_ms
                    last = (wall, t / 1000.0)
                    first = first or last
            if armed and first is not None and wall - first[0] >= FLY_WALL_S:
                break
        os.kill(vp.pid, signal.SIGKILL)  # right after the newest telemetry
        vp.proc.wait(timeout=5)
    finally:
        sock.close()
        vp.kill()
    assert armed and first is not None, vp.console()
    speedup = (last[1] - first[1]) / (last[0] - first[0])
    lost_bound_s = FLUSH_WALL_S * speedup * SLACK
    flown_s = last[1]
    assert not (log_dir / "flight_log.npz").exists()  # no clean exit happened

    log = load_flight_log(log_dir / STREAM_FILE)
    kept_s = float(log["time_s"][-1])
    print(f"kill -9 after {flown_s:.1f} s sim at {speedup:.0f}x: flight log keeps {kept_s:.1f} s")
    assert kept_s >= flown_s - lost_bound_s
    assert log["time_s"].size >= (flown_s - lost_bound_s) * OUTER_HZ
    assert log["armed"].max() == 1.0 and log["d_m"].min() < -1.0  # it was flying
    assert tlog_span_s(log_dir / "flight.tlog") >= flown_s - lost_bound_s

    info = json.loads((log_dir / "run.json").read_text())
    assert info["status"] == "running"  # no end-of-run summary
    assert info["sim_time_s"] >= flown_s - lost_bound_s
    with (log_dir / "events.csv").open() as f:
        events = list(csv.DictReader(f))
    assert events and all(float(e["time_s"]) <= kept_s + lost_bound_s for e in events)
    with (log_dir / "detections.csv").open() as f:
        assert csv.DictReader(f).fieldnames is not None  # readable (open field: none)

    out = tmp_path / "report"  # `hexsitl report`, in-process: spares an interpreter start
    args = ["report", str(log_dir), "--out", str(out), "--animation", "none", "--no-hdop"]
    assert cli.main(args) == 0
    assert "cut short" in (out / "report.html").read_text()
