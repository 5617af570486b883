"""``hexsitl plan route``: routed .plan and picture, figures on stdout, clear bad-input errors."""

from __future__ import annotations

import itertools
import json
import math
import struct
from pathlib import Path

import pytest

from autopilot.msg.mission_item import MISSION_TYPE_FENCE, MISSION_TYPE_MISSION
from autopilot.navigation.mission_validation import ACCEPTED, validate_plan
from autopilot.navigation.planner import mission_path_ne
from autopilot.navigation.zones import circle_zone
from autopilot.sitl import cli
from autopilot.sitl.qgc_plan import load_plan
from sim.world import default_scenario

HOME = default_scenario().home
FAST_MAP = ["--map-step", "25", "--map-extent", "400"]
"""A coarse HDOP grid: 33 x 33 points instead of 201 x 201 keeps each run under a second."""


def run_tool(*argv: str) -> int:
    """``hexsitl plan route ARGV`` through the real command line, over the urban scenario
    (its helipad and buildings) unless argv names another (the last --scenario wins)."""
    return cli.main(["plan", "route", "--scenario", "urban", *argv, *FAST_MAP])


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data[12:16] == b"IHDR"
    w, h = struct.unpack(">II", data[16:24])
    return w, h


def test_start_goal_route_round_the_helipad(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, img = tmp_path / "r.plan", tmp_path / "r.png"
    assert run_tool("--start=-250,130", "--goal=-250,380", "--out", str(out),
                    "--image", str(img)) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "straight 250.0 m" in text and "detour ratio 1.1" in text
    assert "max predicted HDOP" in text
    plan = load_plan(out)
    items = plan[MISSION_TYPE_MISSION]
    assert items[0].command == 22 and len(items) >= 4
    assert validate_plan(MISSION_TYPE_MISSION, items) == (ACCEPTED, "")
    n, e, _ = HOME.to_ned(items[-1].lat_deg, items[-1].lon_deg, HOME.alt_m)
    assert math.hypot(n + 250.0, e - 380.0) < 0.05  # degE7 rounding: ~1 cm
    # the shipped no-fly zone goes along as a geoFence exclusion circle, radius 60 m
    fence = plan[MISSION_TYPE_FENCE]
    assert [(f.command, f.param1) for f in fence] == [(5004, 60.0)]
    # the flown path keeps the margin (5 + 2 x 1 m) from the helipad
    zone = circle_zone("h", (-250.0, 250.0), 60.0, False, "scenario")
    path = mission_path_ne(items, HOME, launch_ne=(-250.0, 130.0))
    for a, b in itertools.pairwise(path):
        for t in (k / 50 for k in range(51)):
            p = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
            assert zone.distance_m(*p) >= 7.0 - 0.05
    assert png_size(img) == (1400, 720)  # 14 x 7.2 in at 100 dpi


def test_mission_with_a_blocked_leg_is_routed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "in.plan"
    items = []
    for k, (n, e) in enumerate([(-250.0, 120.0), (-250.0, 380.0)]):
        lat, lon, _ = HOME.to_geodetic(n, e, 0.0)
        items.append({"type": "SimpleItem", "command": 16, "frame": 3, "doJumpId": k + 1,
                      "autoContinue": True, "params": [0, 0, 0, None, lat, lon, 20]})  # fmt: skip
    items.append({"type": "SimpleItem", "command": 20, "frame": 2, "doJumpId": 3,
                  "autoContinue": True, "params": [0, 0, 0, 0, 0, 0, 0]})  # fmt: skip
    src.write_text(json.dumps({"fileType": "Plan", "mission": {"items": items}}))
    out = tmp_path / "out.plan"
    assert run_tool("--mission", str(src), "--out", str(out)) == 0
    assert "routed mission (+" in capsys.readouterr().out
    routed = load_plan(out)[MISSION_TYPE_MISSION]
    assert len(routed) > 3 and routed[-1].command == 20
    assert validate_plan(MISSION_TYPE_MISSION, routed) == (ACCEPTED, "")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--start", "abc", "--goal=1,2"], "--start: expected N,E"),
        (["--start=1,2"], "--goal: --start and --goal go together"),
        ([], "--start: give --start and --goal"),
        (["--start=-250,260", "--goal=0,0"], "--start: start (-250.0, 260.0) is inside zone "
         "'hospital helipad'"),
        (["--start=0,0", "--goal=-240,250"], "--goal: goal (-240.0, 250.0) is inside zone"),
        (["--start=0,0", "--goal=1,1", "--alt", "-3"], "--alt: -3 must be > 0"),
        (["--start=0,0", "--goal=1,1", "--scenario", "/nonexistent.toml"], "--scenario: no such"),
        (["--start=0,0", "--goal=1,1", "--scenario", "suburb"],
         "--scenario: no scenario file or shipped scenario named 'suburb' "
         "(shipped: fire_survey, open_field, urban)\n"),
        (["--mission", "/nonexistent.plan"], "--mission: no such file"),
        (["--start=0,0", "--goal=1,1", "--gnss-weight", "-1"], "--gnss-weight: -1 must be"),
        (["--start=0,0", "--goal=1,1", "--out", "/nonexistent/dir/x.plan"], "--out: directory"),
    ],
)  # fmt: skip
def test_bad_input_names_the_flag(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_tool(*argv) == 2
    assert capsys.readouterr().err.startswith(f"hexsitl: error: {message}")
