"""``hexsitl bench soak``: does the vehicle's memory stay flat over a long run?

Starts the real process (``hexsitl run --speedup max --auto-start`` with the standard
5-minute mission, a log directory and ``--exit-after SIM_S``) with a pymavlink client
attached: it listens to all the telemetry and sends a GCS heartbeat every wall second,
as QGroundControl does. Every sim-minute (read from the telemetry's ``time_boot_ms``) it
samples the vehicle's resident set size from ``/proc/PID/status`` and prints the series
and the least-squares slope after the first sim-minute (the warm-up: imports, caches, the
first allocations of every buffer). Linux only (``/proc``).
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.lib.config_error import ConfigError
from autopilot.tools.bench import open_field_scenario, standard_mission

SAMPLE_PERIOD_S = 60.0
"""Sim seconds between RSS samples."""
WARMUP_S = 60.0
"""Samples before this sim time are left out of the slope (and of the growth)."""
TARGET_GROWTH_MB = 10.0
"""Issue 11: at most 10 MB of RSS growth after the first sim-minute over a sim-hour."""
READY_TIMEOUT_S = 20.0
CLOCKED = ("ATTITUDE", "GLOBAL_POSITION_INT")
"""The autopilot's messages whose ``time_boot_ms`` is its sim clock (some send 0)."""


@dataclass(frozen=True, slots=True)
class SoakResult:
    sim_s: list[float]
    """Sim time of each sample."""
    rss_mb: list[float]
    """The vehicle's RSS then (MiB)."""
    wall_s: float
    frames: int
    """Frames the client received."""

    def _after_warmup(self) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(self.sim_s)
        r = np.asarray(self.rss_mb)
        keep = t >= WARMUP_S
        return t[keep], r[keep]

    @property
    def slope_mb_per_min(self) -> float:
        """Least-squares RSS slope after the warm-up (MiB per sim-minute; NaN: < 2 samples)."""
        t, r = self._after_warmup()
        if t.size < 2:
            return float("nan")
        return float(np.polyfit(t / 60.0, r, 1)[0])

    @property
    def growth_mb(self) -> float:
        """Largest RSS after the warm-up minus the RSS at its first sample (MiB)."""
        _, r = self._after_warmup()
        return float(r.max() - r[0]) if r.size else float("nan")


def rss_mb(pid: int) -> float:
    """Resident set size of process ``pid`` in MiB (VmRSS of /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"/proc/{pid}/status has no VmRSS")


def soak(
    sim_s: float,
    log_dir: Path,
    *,
    sample_period_s: float = SAMPLE_PERIOD_S,
    max_wall_s: float | None = None,
    say: Callable[[str], None] = lambda line: None,
) -> SoakResult:
    """Run the vehicle for ``sim_s`` of sim time with a client attached (or ``max_wall_s``
    of wall time, then SIGTERM: a clean exit); RSS every ``sample_period_s`` sim s."""
    from pymavlink.dialects.v20 import common as mav

    log_dir.mkdir(parents=True, exist_ok=True)
    plan = standard_mission(log_dir / "soak.plan")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.2)
    port = int(sock.getsockname()[1])
    cmd = [
        sys.executable, "-m", "autopilot.sitl.cli", "run", "--speedup", "max",
        "--mission", str(plan), "--auto-start", "--scenario", str(open_field_scenario()),
        "--api-port", str(port), "--api-local-port", "0", "--no-gcs-link",
        "--exit-after", f"{sim_s:g}", "--log-dir", str(log_dir / "log"),
    ]  # fmt: skip
    out = (log_dir / "vehicle.out").open("w")
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
    rx = mav.MAVLink(None)
    tx = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    heartbeat = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)  # GCS, INVALID, ACTIVE
    times: list[float] = []
    rss: list[float] = []
    frames = 0
    next_sample_s = 0.0
    next_beat = 0.0
    peer: tuple[str, int] | None = None
    try:
        while proc.poll() is None:
            now = time.monotonic()
            if max_wall_s is not None and now - t0 >= max_wall_s:
                proc.terminate()  # SIGTERM: the vehicle writes its logs and exits 0
                break
            if peer is None and now - t0 > READY_TIMEOUT_S:
                raise RuntimeError(f"no telemetry from the vehicle in {READY_TIMEOUT_S:g} s")
            if peer is not None and now >= next_beat:
                sock.sendto(heartbeat.pack(tx), peer)
                next_beat = now + 1.0
            try:
                data, peer = sock.recvfrom(65536)
            except TimeoutError:
                continue
            for msg in rx.parse_buffer(data) or []:
                frames += 1
                if msg.get_type() not in CLOCKED or msg.get_srcComponent() != 1:
                    continue
                boot_ms = msg.time_boot_ms
                if boot_ms / 1000.0 < next_sample_s:
                    continue
                try:
                    r = rss_mb(proc.pid)
                except (OSError, RuntimeError):  # exited between poll and read
                    break
                t = boot_ms / 1000.0
                times.append(t)
                rss.append(r)
                say(f"  sim {t / 60.0:5.1f} min  RSS {r:7.1f} MiB")
                next_sample_s += sample_period_s
        proc.wait(timeout=60)
    finally:
        sock.close()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        out.close()
    if proc.returncode != 0:
        tail = (log_dir / "vehicle.out").read_text()[-2000:]
        raise RuntimeError(f"vehicle exited {proc.returncode}:\n{tail}")
    return SoakResult(times, rss, time.monotonic() - t0, frames)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Run the vehicle at --speedup max with a pymavlink client attached and print its RSS "
        "every sim-minute and the slope after the first minute (memory must stay flat)."
    )
    parser.add_argument("--sim-s", type=float, default=3600.0, help="sim seconds (default 3600)")
    parser.add_argument(
        "--out", type=Path, default=None, help="keep the log directory here (default: temporary)"
    )
    parser.add_argument("--json", action="store_true", help="print the results as JSON")


def run(args: argparse.Namespace) -> int:
    if not args.sim_s >= 2 * SAMPLE_PERIOD_S:
        raise ConfigError(f"--sim-s: {args.sim_s:g} must be >= {2 * SAMPLE_PERIOD_S:g}")
    if not Path("/proc/self/status").is_file():
        raise ConfigError("bench soak reads /proc/PID/status: Linux only")
    say = (lambda line: None) if args.json else print
    if args.out is not None:
        res = soak(args.sim_s, args.out, say=say)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            res = soak(args.sim_s, Path(tmp), say=say)
    summary = {
        "sim_s": res.sim_s,
        "rss_mb": res.rss_mb,
        "slope_mb_per_sim_min": res.slope_mb_per_min,
        "growth_after_first_min_mb": res.growth_mb,
        "target_growth_mb": TARGET_GROWTH_MB,
        "wall_s": res.wall_s,
        "client_frames": res.frames,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"hexsitl bench soak: {res.sim_s[-1] if res.sim_s else 0.0:.0f} s sim in "
            f"{res.wall_s:.0f} s wall, {res.frames} frames to the client; after the first "
            f"sim-minute RSS slope {res.slope_mb_per_min:+.3f} MiB/sim-min, growth "
            f"{res.growth_mb:.1f} MiB (target <= {TARGET_GROWTH_MB:g})"
        )
    return 0
