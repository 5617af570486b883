"""The fire survey's plan, made by ``hexsitl plan survey`` as a user of the product would.

The ground scripts are clients over the wire and import neither the vehicle (``autopilot``)
nor the world (``sim``). So the lawnmower comes from the plan tool, run as a child process,
which writes a QGC .plan (read back with gcs_scripts/plan_file.py) and prints its summary as
JSON (``--json``); the camera's field of view comes from the vehicle's CAMERA_INFORMATION
(sensor size and focal length, as MAVSDK's camera plugin lists it).

The tool runs as ``[sys.executable, "-m", "autopilot.sitl.cli", "plan", "survey", ...]``
rather than the ``hexsitl`` console script: the same interpreter as this script sees the same
installed packages (or, run from a checkout with ``python -m``, the same working directory and
PYTHONPATH), whereas ``hexsitl`` is only on PATH when the venv is activated and might be
another install.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from shapely.geometry import Polygon

from gcs_scripts.fire_reports import offset_ne_m
from gcs_scripts.plan_file import PlanFileError, PlanItem, load_plan

PLAN_TOOL = (sys.executable, "-m", "autopilot.sitl.cli", "plan", "survey")
PLAN_TOOL_TIMEOUT_S = 120.0
FRONT_OVERLAP = 0.5
"""Along-track photo overlap: the camera trigger distance is half the footprint length."""
ZONE_MARGIN_M = 10.0
"""Clearance from the no-fly zones (the plan tool's --margin)."""
_TOOL_FLAGS = (("--polygon-latlon", "--area-latlon"), ("--polygon", "--area"))
"""The tool's flag names in its error lines, as this script's user knows them."""


class UsageError(ValueError):
    """A bad command line; the message names the flag."""


class PlanToolError(RuntimeError):
    """``hexsitl plan survey`` refused the survey or did not run; the message says why."""


@dataclass(frozen=True, slots=True)
class Home:
    """The vehicle's home as it reports it (HOME_POSITION): degrees, metres AMSL."""

    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass(frozen=True, slots=True)
class CameraFov:
    """The camera's full fields of view, across (h) and along (v) the track at nadir."""

    hfov_rad: float
    vfov_rad: float

    @classmethod
    def from_information(
        cls, focal_length_mm: float, sensor_h_mm: float, sensor_v_mm: float
    ) -> CameraFov | None:
        """From CAMERA_INFORMATION: fov = 2 atan(sensor / 2f); None when a field is unknown
        (0 or not finite, as a camera without optics data sends it)."""
        vals = (focal_length_mm, sensor_h_mm, sensor_v_mm)
        if not all(math.isfinite(v) and v > 0.0 for v in vals):
            return None
        return cls(
            2.0 * math.atan(0.5 * sensor_h_mm / focal_length_mm),
            2.0 * math.atan(0.5 * sensor_v_mm / focal_length_mm),
        )


def swath_width_m(alt_m: float, camera: CameraFov) -> float:
    """Cross-track ground width of the camera at nadir: 2·h·tan(hfov/2)."""
    return 2.0 * alt_m * math.tan(0.5 * camera.hfov_rad)


def trigger_distance_m(alt_m: float, camera: CameraFov) -> float:
    """Photo spacing: the along-track footprint 2·h·tan(vfov/2) times (1 - front overlap),
    to the centimetre as the plan tool rounds it."""
    return round(2.0 * alt_m * math.tan(0.5 * camera.vfov_rad) * (1.0 - FRONT_OVERLAP), 2)


def parse_pairs(text: str, flag: str) -> list[tuple[float, float]]:
    """``"A,B;A,B;..."`` -> [(A, B), ...]; UsageError naming ``flag`` otherwise."""
    out: list[tuple[float, float]] = []
    for part in text.replace(" ", "").strip(";").split(";"):
        vals = part.split(",")
        if len(vals) != 2:
            raise UsageError(f"{flag}: {part!r} is not a pair 'A,B'")
        try:
            a, b = float(vals[0]), float(vals[1])
        except ValueError:
            raise UsageError(f"{flag}: {part!r} is not two numbers") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise UsageError(f"{flag}: {part!r} is not finite")
        out.append((a, b))
    return out


def polygon_from(pts: Sequence[tuple[float, float]], flag: str) -> Polygon:
    """A simple polygon with an area from its corners; UsageError naming ``flag``."""
    if len(pts) < 3:
        raise UsageError(f"{flag}: an area needs at least 3 corners, got {len(pts)}")
    poly = Polygon(pts)
    if not poly.is_valid or poly.area <= 0.0:
        raise UsageError(f"{flag}: the area is self-intersecting or has no extent")
    return poly


@dataclass(frozen=True, slots=True)
class SurveyRequest:
    """What to survey: the area (metres about home or degrees), height, speed, overlaps."""

    area_ne_m: tuple[tuple[float, float], ...] | None = None
    area_latlon_deg: tuple[tuple[float, float], ...] | None = None
    alt_m: float = 40.0
    speed_m_s: float = 8.0
    overlap: float = 0.2
    turnaround_m: float = 0.0
    scenario: Path | None = None
    """World TOML whose no-fly zones the plan keeps out of; None: no zones."""


def area_ne_about(req: SurveyRequest, home: Home) -> Polygon:
    """The survey area in metres north/east of the vehicle's home."""
    if req.area_ne_m is not None:
        return polygon_from(req.area_ne_m, "--area")
    assert req.area_latlon_deg is not None
    ne = [offset_ne_m(home.lat_deg, home.lon_deg, lat, lon) for lat, lon in req.area_latlon_deg]
    return polygon_from(ne, "--area-latlon")


@dataclass(frozen=True, slots=True)
class SurveyPlan:
    """The mission as the plan tool wrote it, with the figures of its summary."""

    items: tuple[PlanItem, ...]
    lines: int
    line_spacing_m: float
    swath_width_m: float
    path_length_m: float
    flight_time_s: float
    coverage_fraction: float

    @classmethod
    def from_tool(cls, items: tuple[PlanItem, ...], summary: dict[str, Any]) -> SurveyPlan:
        try:
            return cls(
                items, int(summary["lines"]), float(summary["line_spacing_m"]),
                float(summary["swath_width_m"]), float(summary["path_length_m"]),
                float(summary["flight_time_s"]), float(summary["coverage_fraction"]),
            )  # fmt: skip
        except (KeyError, TypeError, ValueError) as exc:
            raise PlanToolError(f"plan survey: unexpected summary ({exc!r})") from None


def tool_arguments(
    req: SurveyRequest, home: Home | None, camera: CameraFov | None, out: Path | None
) -> list[str]:
    """The ``plan survey`` command line for ``req``: the lawnmower over the area, gimbal at
    nadir, photos by distance; home None: the tool's own (the scenario's); camera None: the
    tool's default field of view."""
    args = [*PLAN_TOOL, "--pattern", "lawnmower", "--json"]
    if home is not None:
        area = area_ne_about(req, home)
        corners = list(area.exterior.coords)[:-1]
        args.append(f"--home={home.lat_deg!r},{home.lon_deg!r},{home.alt_m!r}")
    elif req.area_ne_m is not None:
        corners = list(req.area_ne_m)
    else:
        raise ValueError("tool_arguments: a lat/lon area needs the vehicle's home")
    # --flag=value throughout: a value such as "-400,5;..." must not read as an option
    args.append("--polygon=" + ";".join(f"{n!r},{e!r}" for n, e in corners))
    args += [f"--alt={req.alt_m!r}", f"--speed={req.speed_m_s!r}"]
    args += [f"--overlap={req.overlap!r}", f"--turnaround={req.turnaround_m!r}"]
    args += [f"--front-overlap={FRONT_OVERLAP!r}", f"--margin={ZONE_MARGIN_M!r}"]
    args += ["--camera=distance", "--gimbal=manager"]
    if camera is not None:
        args.append(f"--hfov-deg={math.degrees(camera.hfov_rad)!r}")
        args.append(f"--vfov-deg={math.degrees(camera.vfov_rad)!r}")
    args.append("--no-zones" if req.scenario is None else f"--scenario={req.scenario}")
    if out is not None:
        args.append(f"--out={out}")
    return args


def run_tool(args: Sequence[str]) -> dict[str, Any]:
    """Run the plan tool; its JSON summary, or PlanToolError with its error line (the tool's
    flag names translated to this script's)."""
    try:
        done = subprocess.run(
            list(args), capture_output=True, text=True, timeout=PLAN_TOOL_TIMEOUT_S, check=False
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise PlanToolError(f"plan survey did not run: {exc}") from None
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines() or [f"exit code {done.returncode}"]
        msg = lines[-1].removeprefix("hexsitl: error: ")
        for theirs, ours in _TOOL_FLAGS:
            msg = msg.replace(theirs, ours)
        raise PlanToolError(msg)
    try:
        summary = json.loads(done.stdout)
    except json.JSONDecodeError:
        raise PlanToolError(f"plan survey: no JSON summary in {done.stdout[:200]!r}") from None
    if not isinstance(summary, dict):
        raise PlanToolError("plan survey: the summary is not a JSON object")
    return summary


def check_request(req: SurveyRequest) -> None:
    """A dry run of the tool before any connection (an area in metres needs no home): the
    area too small for a line, a malformed scenario... become UsageErrors."""
    try:
        run_tool(tool_arguments(req, None, None, None))
    except PlanToolError as exc:
        raise UsageError(str(exc)) from None


def make_plan(
    req: SurveyRequest, home: Home, camera: CameraFov | None, plan_out: Path | None = None
) -> SurveyPlan:
    """The survey about the vehicle's ``home`` with its ``camera``: the tool writes the .plan
    (to ``plan_out`` when given, else a temporary file) and this reads it back."""
    with tempfile.TemporaryDirectory(prefix="fire_survey_") as tmp:
        path = plan_out if plan_out is not None else Path(tmp) / "survey.plan"
        summary = run_tool(tool_arguments(req, home, camera, path))
        try:
            items = load_plan(path).items
        except PlanFileError as exc:
            raise PlanToolError(str(exc)) from None
    return SurveyPlan.from_tool(items, summary)
