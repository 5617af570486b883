"""``hexsitl plan``: offline mission planning, one sub-command per job.

* ``hexsitl plan route``: route a start/goal or a .plan around no-fly zones and poor
  GNSS (autopilot/tools/route_tool.py, the planner of autopilot/navigation/planner.py);
* ``hexsitl plan survey``: generate survey, search, helix and fire-perimeter missions
  (autopilot/tools/survey_tool.py, the patterns of autopilot/tools/survey_patterns.py).
"""

from __future__ import annotations

import argparse

from autopilot.lib.config_error import ConfigError
from autopilot.tools import route_tool, survey_tool


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="plan_command", required=True)
    route = sub.add_parser(
        "route", help="route a start/goal or a .plan around no-fly zones and poor GNSS"
    )
    route_tool.add_route_arguments(route)
    survey = sub.add_parser(
        "survey", help="generate a survey / search / fire-perimeter mission (QGC .plan)"
    )
    survey_tool.add_arguments(survey)


def run(args: argparse.Namespace) -> int:
    if args.plan_command == "route":
        return route_tool.run_route(args)
    if args.plan_command == "survey":
        return survey_tool.run(args)
    raise ConfigError(f"plan: unknown command {args.plan_command!r}")
