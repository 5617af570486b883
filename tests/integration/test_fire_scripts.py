"""The fire ground scripts run as a user runs them (``python -m gcs_scripts.fire_survey``)
against the real vehicle process in the default fire scenario.

sim/scenarios/fire_survey.toml: ignition at t = 0 at (200, -300) m north/east of home, the
head running toward 060° at 0.5 m/s. The survey covers 200 m x 150 m around the ignition
at 40 m; by the time the vehicle is over it (~1-2 min sim) the fire is a few tens of
metres across. Every reported fire must lie on the fire: within FIRE_TOLERANCE_M of the
area burnt by the time of its last report (the scenario's fire model, rebuilt here with
the vehicle's seed; the ignition sits in the GPS-degraded strip, +2.5 m error).
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from shapely.geometry import Point

from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.sitl.vehicle_config import VehicleConfig, fire_model
from sim.fire import FireModel
from sim.world import load_scenario
from tests.integration.vehicle_process import VehicleProcess, free_udp_port

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "sim" / "scenarios" / "fire_survey.toml"
IGNITION_NE_M = (200.0, -300.0)
FIRE_TOLERANCE_M = 10.0
"""Degraded-strip error 2.5 m + the estimate's eph (~2 m there) + geolocation (p95 2.5 m
in `hexsitl bench fire`) + the spread of a track's 10 s detection mean over the front."""
VEHICLE_SEED = 1  # the vehicle_factory default (tests/integration/vehicle_process.py)


def _scenario_fire() -> FireModel:
    """The fire the vehicle process flies over: the same scenario and seed stream."""
    cfg = VehicleConfig(seed=VEHICLE_SEED, scenario=load_scenario(SCENARIO))
    # the vehicle's fourth seed child is the fire's (Vehicle.__init__: sensor, gnss, wind, fire)
    fire = fire_model(cfg.run_scenario, cfg.seed_sequence.spawn(4)[3])
    assert fire is not None
    return fire


AREA = "125,-400;125,-200;275,-200;275,-400"


def _script(name: str, *args: str, timeout_s: float) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", f"gcs_scripts.{name}", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


@pytest.mark.timeout(90)
def test_fire_survey_reports_the_ignition(
    vehicle_factory: Callable[..., VehicleProcess], tmp_path: Path
) -> None:
    vehicle = vehicle_factory(extra=("--scenario", str(SCENARIO)))
    table = tmp_path / "fires.csv"
    t0 = time.monotonic()
    # home -> 200 m x 150 m lawnmower (6 lines, ~1.3 km at 8 m/s) -> RTL: ~280 s sim
    done = _script(
        "fire_survey",
        "--connect", f"udpin://0.0.0.0:{vehicle.client_port}",
        "--area", AREA, "--alt", "40", "--speed", "8", "--csv", str(table),
        timeout_s=80,
    )  # fmt: skip
    wall_s = time.monotonic() - t0
    report = f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}\nvehicle:\n{vehicle.console()}"
    assert done.returncode == 0, report
    assert "disarmed" in done.stdout or "vehicle link closed" in done.stdout, report
    assert "track      lat deg       lon deg  first seen s" in done.stdout, report
    with table.open() as f:
        rows = list(csv.DictReader(f))
    assert rows, report
    fire = _scenario_fire()
    errors_m, off_fire_m = [], []
    for row in rows:
        n, e, _ = PX4_SITL_HOME.to_ned(float(row["lat_deg"]), float(row["lon_deg"]), 0.0)
        errors_m.append(math.hypot(n - IGNITION_NE_M[0], e - IGNITION_NE_M[1]))
        burnt = fire.perimeter(float(row["last_seen_s"]))  # x north, y east
        off_fire_m.append(burnt.distance(Point(n, e)))
    print(f"fire_survey: {len(rows)} tracks, nearest to the ignition {min(errors_m):.1f} m, "
          f"farthest off the burnt area {max(off_fire_m):.1f} m, {wall_s:.1f} s wall")  # fmt: skip
    assert max(off_fire_m) <= FIRE_TOLERANCE_M, report


@pytest.mark.timeout(30)
def test_fire_survey_without_a_vehicle_says_so() -> None:
    url = f"udpin://127.0.0.1:{free_udp_port()}"
    t0 = time.monotonic()
    done = _script("fire_survey", "--area", AREA, "--connect", url, "--timeout", "2", timeout_s=25)
    assert done.returncode == 1, done.stderr
    assert done.stderr.strip().splitlines()[-1] == (
        f"fire_survey: error: no vehicle at {url} after 2 s"
    )
    assert time.monotonic() - t0 < 15.0  # the timeout, not a hang


@pytest.mark.timeout(90)
def test_fire_track_follows_the_fire_then_lands(
    vehicle_factory: Callable[..., VehicleProcess],
) -> None:
    vehicle = vehicle_factory(extra=("--scenario", str(SCENARIO)))
    lat, lon, _ = PX4_SITL_HOME.to_geodetic(*IGNITION_NE_M, 0.0)
    t0 = time.monotonic()
    # take-off 30 m, 360 m to the fire, 120 s of following, RTL: ~250 s sim, ~40 s wall
    done = _script(
        "fire_track",
        "--connect", f"udpin://0.0.0.0:{vehicle.client_port}",
        "--lat", f"{lat:.7f}", "--lon", f"{lon:.7f}",
        "--distance", "30", "--height", "30", "--duration", "120", "--every", "1",
        timeout_s=80,
    )  # fmt: skip
    wall_s = time.monotonic() - t0
    report = f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}\nvehicle:\n{vehicle.console()}"
    assert done.returncode == 0, report
    out = done.stdout
    assert "following at 30 m stand-off, 30 m up" in out, report
    assert "followed 12" in out and "disarmed" in out, report  # 120 s, vehicle clock
    nearest = [
        float(line.split("nearest track")[1].split()[0])
        for line in out.splitlines()
        if line.startswith("t ") and "nearest track" in line
    ]
    print(f"fire_track: {len(nearest)} distance lines, nearest track {min(nearest):.1f}.."
          f"{max(nearest):.1f} m, {wall_s:.1f} s wall")  # fmt: skip
    assert len(nearest) >= 5, report
    # it stays with the fire: within the 30 m stand-off plus the burning area's extent
    assert max(nearest) < 80.0, report
