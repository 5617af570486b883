"""One ignition, one fire on the wire: the demo's survey, flown headless in lockstep.

``hexsitl demo`` flies ``fire_survey_demo.plan`` over ``fire_survey.toml`` (one ignition)
with MAVSDK against the vehicle process (~60 s wall). Here the same plan and scenario fly in
process with auto-start, as ``hexsitl bench fire`` does (~5 s wall per seed), and a ground
station on link 0 reads what the vehicle sends: exactly one "Fire N at ..." STATUSTEXT,
every fire CAMERA_IMAGE_CAPTURED carries that N (no merge was needed), no false alarm is
announced, and the reported position lies on the true burnt area. Before the tracker asked
for 3 frames, seed 0 announced "Fire 4" and "Fire 6" (the same fire's head and its far edge,
merged half a second later) and seed 1 also announced the take-off pad's false alarm.
"""

from __future__ import annotations

import itertools
from urllib.parse import parse_qs, urlsplit

import pytest
from pymavlink.dialects.v20 import common as mav
from shapely.geometry import Point

from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.bench_fire import demo_plan_path, demo_scenario_path
from sim.fire import FireModel
from sim.world import load_scenario

MAX_SIM_S = 600.0
BURNT_AREA_MARGIN_M = 15.0
"""A report may lie this far outside the true burnt area (the merge radius): eph plus the
spread of the cells behind it."""


def fly_demo(
    seed: int,
) -> tuple[Vehicle, list[tuple[float, str]], list[tuple[float, str, float, float]]]:
    """Fly the demo headless; (vehicle, fire STATUSTEXTs, fire reports (t, url, lat, lon))."""
    path = demo_scenario_path()
    scenario = load_scenario(path)
    v = Vehicle(
        VehicleConfig(
            home=scenario.home, seed=seed, auto_start=True, scenario=scenario, scenario_path=path
        )
    )
    v.preload_plan(demo_plan_path())
    rx = mav.MAVLink(None)
    texts: list[tuple[float, str]] = []
    reports: list[tuple[float, str, float, float]] = []
    end_us = round(MAX_SIM_S * 1e6)
    while not v.landed_and_disarmed and v.now_us < end_us:
        v.tick()
        for frame in v.outgoing(0, v.now_us):
            for m in rx.parse_buffer(frame) or []:
                t = v.now_us / 1e6
                if m.get_type() == "STATUSTEXT" and m.text.startswith("Fire"):
                    texts.append((t, m.text))
                elif m.get_type() == "CAMERA_IMAGE_CAPTURED" and "//fire/" in m.file_url:
                    reports.append((t, m.file_url, m.lat / 1e7, m.lon / 1e7))
    assert v.landed_and_disarmed, "the survey did not end landed"
    return v, texts, reports


@pytest.mark.parametrize("seed", [0, 1])
def test_the_demo_reports_exactly_one_fire(seed: int) -> None:
    v, texts, reports = fly_demo(seed)
    assert len(texts) == 1, texts  # one "Fire N at ...", no merge text needed
    (t0, text) = texts[0]
    fire_id = text.split()[1]
    assert text.startswith(f"Fire {fire_id} at ")
    assert 120.0 < t0 < 200.0  # on the passes over the fire (first detection ~140 s)
    ids = {urlsplit(u).path.strip("/") for _, u, _, _ in reports}
    assert ids == {fire_id}
    queries = [parse_qs(urlsplit(u).query) for _, u, _, _ in reports]
    assert [q["new"] for q in queries].count(["1"]) == 1
    assert all("merged" not in q for q in queries)
    # updates went out only after moves: at least two reports, none within 5 s of another
    times = [t for t, _, _, _ in reports]
    assert len(times) >= 2 and all(b - a >= 5.0 - 1e-6 for a, b in itertools.pairwise(times))
    # every report lies on (or within the merge radius of) the true burnt area at its time
    fire = v.payload_sim.fire
    assert isinstance(fire, FireModel)
    home = v.config.home
    for t, _, lat, lon in reports:
        n, e, _ = home.to_ned(lat, lon, home.alt_m)
        assert fire.perimeter(t).distance(Point(n, e)) < BURNT_AREA_MARGIN_M  # x north, y east
