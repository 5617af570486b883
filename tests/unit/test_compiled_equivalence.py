"""Compiled and interpreted are one source: the standard mission's flight log hashes the same.

The mypyc build (setup.py) compiles the flight stack and the hot simulator modules. Here the
first two minutes of the benchmark mission (arming, take-off, the first legs and turns) fly
in this process on the compiled modules and in a subprocess with ``HEXSITL_PURE_PYTHON=1``
(every listed module imported from its ``.py``); the two flight logs must be the same bytes.
Both use the same EKF kernels (the C kernels where built, which the switch does not touch).
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

import autopilot.control.cascade as cascade
import sim.plant as plant
from autopilot.lib import accelerators

FLIGHT_S = 120.0
ROOT = Path(__file__).resolve().parents[2]


def flight_log_digest(plan_dir: str, seconds: float) -> str:
    """SHA-256 of the flight log of ``seconds`` of the standard mission, flown in-process."""
    from autopilot.sitl.vehicle import Vehicle, VehicleConfig
    from autopilot.tools.bench import standard_mission

    v = Vehicle(VehicleConfig(auto_start=True, links=1))
    v.preload_plan(standard_mission(Path(plan_dir) / "m.plan"))
    v.run_for(seconds)
    assert v.ever_airborne
    return hashlib.sha256(v.log.as_array().tobytes()).hexdigest()


_CHILD = """
import sys
import autopilot.control.cascade as c, sim.plant as p
from autopilot.lib.accelerators import is_compiled
from tests.unit.test_compiled_equivalence import flight_log_digest
print(is_compiled(c), is_compiled(p))
print(flight_log_digest(sys.argv[1], float(sys.argv[2])))
"""


@pytest.mark.skipif(
    not accelerators.is_compiled(cascade), reason="not compiled: nothing to compare with"
)
def test_standard_mission_log_is_the_same_compiled_and_interpreted(tmp_path: Path) -> None:
    assert accelerators.is_compiled(plant)
    env = {k: v for k, v in os.environ.items() if k != accelerators.REQUIRE_ENV}
    env[accelerators.PURE_ENV] = "1"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    child = subprocess.run(
        [sys.executable, "-c", _CHILD, str(tmp_path), str(FLIGHT_S)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=240,
        check=False,
    )
    assert child.returncode == 0, child.stderr
    flags, interpreted = child.stdout.split()[:2], child.stdout.split()[2]
    assert flags == ["False", "False"]  # the child really ran the .py sources
    assert "warning" not in child.stderr  # a requested pure run is not a missing build
    assert flight_log_digest(str(tmp_path), FLIGHT_S) == interpreted
