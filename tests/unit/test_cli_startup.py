"""Start-up cost: ``hexsitl run`` imports neither the offline tools nor their scipy parts."""

from __future__ import annotations

import subprocess
import sys

PROBE = """
import sys
from autopilot.sitl.cli import build_parser
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
build_parser(["run"]).parse_args(["run"])
Vehicle(VehicleConfig())
heavy = ("scipy.interpolate", "scipy.signal", "scipy.sparse", "scipy.spatial",
         "autopilot.navigation.planner", "autopilot.tools.linear_model",
         "autopilot.tools.report", "sim.fire",
         "matplotlib")
print(",".join(m for m in heavy if m in sys.modules))
"""


def test_run_and_a_vehicle_without_fire_load_no_offline_tool() -> None:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                         check=True)  # fmt: skip
    assert out.stdout.strip() == "", out.stdout


def test_the_full_parser_still_knows_every_tool() -> None:
    from autopilot.sitl.cli import build_parser

    args = build_parser().parse_args(["plan", "route", "--start", "0,0", "--goal", "10,10"])
    assert args.plan_command == "route" and args.tool_module == "autopilot.tools.plan_tool"
    args = build_parser(["bench", "thesis"]).parse_args(["bench", "thesis", "--cases", "4.4"])
    assert args.cases == "4.4"
