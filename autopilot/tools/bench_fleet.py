"""``hexsitl bench fleet``: how fast a fleet runs, and how much sooner a fleet covers a survey.

Part 1, real-time factor: ``hexsitl run --vehicles N --speedup max`` (default 10 vehicles
flying the demo survey with auto-start) in one process, each vehicle's API link served by
its own pymavlink client in a separate process at the vehicle's default telemetry rates
(the client sends a GCS heartbeat every second and parses every message). The figure is
the run's sim time over its wall time (the vehicle prints it), the median of the runs.

Part 2, time to full coverage: the 0.495 km^2 lawnmower of docs/fire_detection.md
(n 100..850, e -420..240 on the fire scenario, 80 m, 10 m/s, 20 % overlap) split into K
east-west strips of equal width, one per vehicle, each planned by ``hexsitl plan survey``
and flown headless (in-process, no UDP) by a fleet of K. The time to full coverage is the
first sim time at which the union of every vehicle's camera footprints covers
:data:`FULL_COVERAGE` of the area (autopilot/tools/coverage.py, footprints from the true
poses at the camera's frame rate).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely.geometry import Polygon, box

from autopilot.lib.config_error import ConfigError

FloatArray = npt.NDArray[np.float64]
REPO = Path(__file__).resolve().parents[2]
DEMO_PLAN = REPO / "gcs_scripts" / "missions" / "survey_demo.plan"
SURVEY_N_M = (100.0, 850.0)
SURVEY_E_M = (-420.0, 240.0)
"""The 0.495 km^2 survey area (docs/fire_detection.md, "Not covered here")."""
SURVEY_ALT_M = 80.0
SURVEY_SPEED_M_S = 10.0
SURVEY_OVERLAP = 0.2
FULL_COVERAGE = 0.99
"""Share of the area that counts as fully covered (the last 1 %: strip corners the
lawnmower's turns graze, as the single-vehicle run's 100 % is rounded)."""
MAX_SURVEY_SIM_S = 3000.0
CLIENT_BIND_WAIT_S = 0.5
STOPPED_LINE = re.compile(r"stopped \((.*?)\) after ([\d.]+) s sim in ([\d.]+) s wall")
"""The run's last line (a fleet's: "fleet of N stopped ...", a lone vehicle's: "stopped ...")."""


# --- part 1: real-time factor with one pymavlink client per vehicle ------------------------


def _client_main(port: int, stop: Any, counts: Any, index: int) -> None:
    """A pymavlink ground station on ``port``: parse everything, beat at 1 Hz (wall)."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=255, source_component=190
    )
    n = 0
    next_beat = 0.0
    while not stop.is_set():
        m = conn.recv_match(blocking=True, timeout=0.2)
        if m is not None and m.get_type() != "BAD_DATA":
            n += 1
        now = time.monotonic()
        if now >= next_beat and n > 0:  # answer once the vehicle is heard (replies go there)
            next_beat = now + 1.0
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
    counts[index] = n
    conn.close()


@dataclass(frozen=True, slots=True)
class RealtimeRun:
    vehicles: int
    sim_s: float
    wall_s: float
    realtime_factor: float
    messages_per_client_per_sim_s: float


def _free_port_block(n: int) -> int:
    """P such that P..P+n-1 were free a moment ago (vehicle k sends to P+k)."""
    import socket

    for base in range(24540, 60000, 97):
        socks = []
        try:
            for k in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + k))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError(f"no block of {n} free UDP ports")


def realtime_run(vehicles: int, sim_s: float) -> RealtimeRun:
    """One fleet run at --speedup max with a pymavlink client process per vehicle."""
    ctx = get_context("spawn")
    port = _free_port_block(vehicles)
    stop = ctx.Event()
    counts = ctx.Array("l", vehicles)
    clients = [
        ctx.Process(target=_client_main, args=(port + k, stop, counts, k), daemon=True)
        for k in range(vehicles)
    ]
    for c in clients:
        c.start()
    time.sleep(CLIENT_BIND_WAIT_S * 4)  # spawn + import pymavlink before the vehicles talk
    cmd = [
        sys.executable, "-m", "autopilot.sitl.cli", "run", "--vehicles", str(vehicles),
        "--speedup", "max", "--exit-after", f"{sim_s:g}", "--api-port", str(port),
        "--api-local-port", "0", "--no-gcs-link", "--mission", str(DEMO_PLAN), "--auto-start",
    ]  # fmt: skip
    try:
        out = subprocess.run(
            cmd, cwd=REPO, capture_output=True, text=True, timeout=600, check=False
        )
    finally:
        stop.set()
        for c in clients:
            c.join(timeout=10)
            if c.is_alive():
                c.terminate()
                c.join()
    m = STOPPED_LINE.search(out.stdout)
    if out.returncode != 0 or m is None:
        raise RuntimeError(f"fleet run failed ({out.returncode}):\n{out.stdout}\n{out.stderr}")
    sim, wall = float(m[2]), float(m[3])
    msgs = statistics.median(counts[k] for k in range(vehicles)) / sim if sim > 0 else math.nan
    return RealtimeRun(vehicles, sim, wall, sim / wall, msgs)


# --- part 2: time to full coverage with 1, 2, 4 vehicles -----------------------------------


def survey_area() -> Polygon:
    return box(SURVEY_N_M[0], SURVEY_E_M[0], SURVEY_N_M[1], SURVEY_E_M[1])


def strips(k: int) -> list[tuple[float, float, float, float]]:
    """The survey area cut into ``k`` strips of equal width along east: (n0, e0, n1, e1)."""
    (n0, n1), (e0, e1) = SURVEY_N_M, SURVEY_E_M
    w = (e1 - e0) / k
    return [(n0, e0 + i * w, n1, e0 + (i + 1) * w) for i in range(k)]


def _plan_strip(strip: tuple[float, float, float, float], scenario: Path, out: Path) -> Path:
    from autopilot.sitl.cli import build_parser
    from autopilot.tools.survey_tool import plan_survey, write_plan

    n0, e0, n1, e1 = strip
    words = [
        "plan", "survey", "--pattern", "lawnmower", "--scenario", str(scenario),
        f"--polygon={n0:g},{e0:g};{n0:g},{e1:g};{n1:g},{e1:g};{n1:g},{e0:g}",
        "--alt", f"{SURVEY_ALT_M:g}", "--speed", f"{SURVEY_SPEED_M_S:g}",
        "--overlap", f"{SURVEY_OVERLAP:g}",
    ]  # fmt: skip
    args = build_parser(words).parse_args(words)
    write_plan(out, plan_survey(args))
    return out


@dataclass(frozen=True, slots=True)
class CoverageRun:
    vehicles: int
    time_to_full_coverage_s: float
    """Sim seconds from the start to :data:`FULL_COVERAGE` of the area (nan: never)."""
    final_coverage: float
    mission_s: float
    """Sim seconds until the last vehicle landed and disarmed."""
    wall_s: float


def coverage_time_s(logs: list[dict[str, FloatArray]], area: Polygon, target: float) -> float:
    """First log time at which the union of every log's footprints covers ``target`` of
    ``area`` (bisection over the rows: coverage only grows with time)."""
    from autopilot.tools.coverage import camera_footprints

    def covered(t: float) -> float:
        fps: list[Polygon] = []
        for log in logs:
            keep = log["time_s"] <= t
            fps += camera_footprints({c: a[keep] for c, a in log.items()})
        if not fps:
            return 0.0
        return float(shapely.union_all(fps).intersection(area).area / area.area)

    times = np.unique(np.concatenate([log["time_s"] for log in logs]))
    lo, hi = 0, len(times) - 1
    if covered(float(times[hi])) < target:
        return math.nan
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if covered(float(times[mid])) >= target:
            hi = mid
        else:
            lo = mid
    return float(times[hi])


def coverage_run(vehicles: int, seed: int, work_dir: Path) -> CoverageRun:
    """Fly the survey split into ``vehicles`` strips with a fleet of that size, headless."""
    from autopilot.params.registry import default_store
    from autopilot.sitl.fleet import Fleet
    from autopilot.sitl.flight_log import COLUMNS
    from autopilot.sitl.vehicle_config import VehicleConfig
    from autopilot.tools.coverage import camera_footprints
    from sim.world import load_scenario, resolve_scenario

    scenario_path = resolve_scenario("fire_survey")
    scenario = load_scenario(scenario_path)
    plans = [
        _plan_strip(s, scenario_path, work_dir / f"strip{vehicles}_{i + 1}.plan")
        for i, s in enumerate(strips(vehicles))
    ]
    cfg = VehicleConfig(
        home=scenario.home, seed=seed, auto_start=True, scenario=scenario,
        scenario_path=scenario_path,
    )  # fmt: skip
    fleet = Fleet.build(cfg, [default_store() for _ in range(vehicles)])
    for v, plan in zip(fleet.vehicles, plans, strict=True):
        v.preload_plan(plan)
    end_us = round(MAX_SURVEY_SIM_S * 1e6)
    t0 = time.perf_counter()
    done = [False] * vehicles
    while not all(done) and fleet.now_us < end_us:
        fleet.tick()
        done = [v.landed_and_disarmed for v in fleet.vehicles]
    wall = time.perf_counter() - t0
    logs = []
    for v in fleet.vehicles:
        arr = v.log.as_array()
        logs.append({c: arr[:, i] for i, c in enumerate(COLUMNS)})
    area = survey_area()
    fps = [fp for log in logs for fp in camera_footprints(log)]
    final = float(shapely.union_all(fps).intersection(area).area / area.area) if fps else 0.0
    t_full = coverage_time_s(logs, area, FULL_COVERAGE)
    return CoverageRun(vehicles, t_full, final, fleet.now_us * 1e-6, wall)


# --- the command ----------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Real-time factor of N vehicles in one process, each with a pymavlink client "
        "process; time to full coverage of the 0.5 km^2 survey with 1, 2 and 4 vehicles."
    )
    parser.add_argument("--vehicles", type=int, default=10, help="fleet size of part 1 (10)")
    parser.add_argument("--runs", type=int, default=3, help="runs of part 1 (median; 3)")
    parser.add_argument("--sim-s", type=float, default=60.0, help="sim seconds per run (60)")
    parser.add_argument(
        "--coverage",
        default="1,2,4",
        help="fleet sizes of part 2, comma-separated ('' skips it; default 1,2,4)",
    )
    parser.add_argument("--seed", type=int, default=0, help="run seed of part 2 (0)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(w) for w in text.split(",") if w.strip()]
    except ValueError:
        raise ConfigError(f"--coverage: {text!r} is not a list of fleet sizes") from None
    if any(not 1 <= k <= 16 for k in sizes):
        raise ConfigError(f"--coverage: fleet sizes are 1..16, got {text!r}")
    return sizes


def run(args: argparse.Namespace) -> int:
    if not 1 <= args.vehicles <= 50:
        raise ConfigError(f"--vehicles: {args.vehicles} out of range 1..50")
    if args.runs < 1:
        raise ConfigError(f"--runs: {args.runs} must be >= 1")
    if not args.sim_s > 0:
        raise ConfigError(f"--sim-s: {args.sim_s:g} must be > 0")
    sizes = _sizes(args.coverage)
    rt = [realtime_run(args.vehicles, args.sim_s) for _ in range(args.runs)]
    factor = statistics.median(r.realtime_factor for r in rt)
    cov: list[CoverageRun] = []
    with tempfile.TemporaryDirectory(prefix="hexsitl-bench-fleet-") as tmp:
        for k in sizes:
            cov.append(coverage_run(k, args.seed, Path(tmp)))
    if args.json:
        out = {
            "realtime_factor_median": factor,
            "realtime_runs": [asdict(r) for r in rt],
            "coverage": [asdict(c) for c in cov],
        }
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    print(
        f"fleet of {args.vehicles}, one pymavlink client process each, --speedup max, "
        f"{args.sim_s:g} s sim x {args.runs} runs:"
    )
    for r in rt:
        print(
            f"  {r.sim_s:.1f} s sim in {r.wall_s:.2f} s wall: {r.realtime_factor:.2f}x "
            f"({r.messages_per_client_per_sim_s:.0f} messages per client per sim s)"
        )
    print(f"real-time factor (median): {factor:.2f}x")
    if cov:
        print(
            f"time to full coverage ({100 * FULL_COVERAGE:.0f} %) of the 0.495 km^2 survey, "
            f"seed {args.seed}:"
        )
        print("  vehicles  full coverage (sim s)  final coverage  mission (sim s)  wall s")
        for c in cov:
            print(
                f"  {c.vehicles:8d}  {c.time_to_full_coverage_s:21.0f}  "
                f"{100 * c.final_coverage:13.1f} %  {c.mission_s:15.0f}  {c.wall_s:6.1f}"
            )
    return 0
