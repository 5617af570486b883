"""``hexsitl plan survey``: generate a survey / search / tracking mission as a QGC .plan.

Patterns come from autopilot/tools/survey_patterns.py; home and the no-fly zones come from the
scenario. The tool clips coverage areas by the zones (grown by --margin), bends transit
legs around them, writes the mission (and the zones as the plan's geofence), draws the
pattern, and prints the waypoints, path length, estimated flight time and planned
coverage. The mission always passes autopilot.navigation.mission_validation, the vehicle's own
upload checks.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from autopilot.lib.config_error import ConfigError
from autopilot.navigation.zones import fence_items_from_zones
from autopilot.sitl.qgc_plan import save_plan
from autopilot.tools.survey_args import (
    PATTERNS,
    add_arguments,
    area_polygon,
    parse_pairs,
    scenario_area,
)
from autopilot.tools.survey_figure import write_pattern_png
from autopilot.tools.survey_plan import SurveyPlan, flight_time_s, plan_survey

__all__ = [
    "PATTERNS",
    "SurveyPlan",
    "add_arguments",
    "area_polygon",
    "flight_time_s",
    "parse_pairs",
    "plan_survey",
    "run",
    "scenario_area",
    "summary_json",
    "summary_lines",
    "write_pattern_png",
    "write_plan",
]
"""The command's names: this module writes and prints; the options are survey_args, the
planning survey_plan, the figure survey_figure (re-exported here)."""


def write_plan(path: Path, plan: SurveyPlan, *, fence: bool = True) -> None:
    home = plan.home
    fence_items = fence_items_from_zones(plan.zones if fence else (), home)
    try:
        save_plan(Path(path), tuple(plan.items), (home.lat_deg, home.lon_deg, home.alt_m),
                  fence_items, cruise_speed_m_s=plan.speed_m_s)  # fmt: skip
    except OSError as exc:
        raise ConfigError(f"--out: {exc}") from None


def summary_lines(plan: SurveyPlan) -> list[str]:
    lines = [
        f"pattern {plan.pattern}: {len(plan.mission_ne)} waypoints, {len(plan.items)} mission items"
    ]
    lines.append(" #        N m       E m   alt m      lat deg       lon deg")
    for i, p in enumerate(plan.mission_ne):
        alt = p[2] if len(p) > 2 else plan.altitude_m
        lat, lon, _ = plan.home.to_geodetic(p[0], p[1], 0.0)
        lines.append(f"{i:2d} {p[0]:9.1f} {p[1]:9.1f} {alt:7.1f} {lat:12.7f} {lon:13.7f}")
    lines.append(f"path length {plan.path_length_m:.0f} m (home -> pattern -> home)")
    m, s = divmod(plan.flight_time_s, 60.0)
    lines.append(f"estimated flight time {int(m)} min {s:02.0f} s at {plan.speed_m_s:g} m/s")
    lines.append(f"swath {plan.swath_width_m:.2f} m at {plan.altitude_m:g} m")
    if plan.coverage_fraction is not None:
        lines.append(f"planned coverage {100.0 * plan.coverage_fraction:.1f} % of the area")
    lines.extend(plan.notes)
    return lines


def summary_json(plan: SurveyPlan) -> dict[str, Any]:
    """The summary for a script (gcs_scripts/survey_plan.py reads it), SI units, null where
    the pattern has no such figure: a ground station parses this, not the table."""
    return {
        "pattern": plan.pattern,
        "home": [plan.home.lat_deg, plan.home.lon_deg, plan.home.alt_m],
        "waypoints": len(plan.mission_ne),
        "items": len(plan.items),
        "altitude_m": plan.altitude_m,
        "speed_m_s": plan.speed_m_s,
        "swath_width_m": plan.swath_width_m,
        "lines": plan.lines,
        "line_spacing_m": plan.line_spacing_m,
        "path_length_m": plan.path_length_m,
        "flight_time_s": plan.flight_time_s,
        "coverage_fraction": plan.coverage_fraction,
        "blocked_legs": list(plan.blocked_legs),
        "notes": list(plan.notes),
    }


def run(args: argparse.Namespace) -> int:
    plan = plan_survey(args)
    if args.out is not None:
        write_plan(args.out, plan, fence=not args.no_fence)
    if args.image is not None:
        write_pattern_png(plan, args.image)
    if args.json:
        sys.stdout.write(json.dumps(summary_json(plan)) + "\n")
        return 0
    out = summary_lines(plan)
    if args.out is not None:
        out.append(f"wrote {args.out}")
    if args.image is not None:
        out.append(f"wrote {args.image}")
    sys.stdout.write("\n".join(out) + "\n")
    return 0
