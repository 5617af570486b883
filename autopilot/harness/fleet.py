"""N vehicles for one test: today N separate processes, one instance number each.

The one-world fleet (``hexsitl run --vehicles N``: N vehicles in one process over one
scenario) is built separately; once merged, :func:`start_fleet` is the one function to
switch onto it. Its contract stays: N started, ready vehicles with sysids 1..N, each with
its own client port and artifacts, stopped by the caller.
"""

from __future__ import annotations

from pathlib import Path

from autopilot.harness.process import ProcessVehicle, start_process
from autopilot.harness.spec import VehicleSpec

__all__ = ["start_fleet"]


def start_fleet(spec: VehicleSpec, n: int, work_dir: Path) -> list[ProcessVehicle]:
    """``n`` vehicles of ``spec`` as instances 0..n-1 (sysid 1+i, seed + i), each in
    ``work_dir/vehicle<i>``; all stopped again if one fails to start."""
    if n < 1:
        raise ValueError(f"n: {n} must be >= 1")
    started: list[ProcessVehicle] = []
    try:
        for i in range(n):
            vspec = spec.with_(instance=spec.instance + i, seed=spec.seed + i)
            started.append(start_process(vspec, work_dir / f"vehicle{i}", wait=False))
        for v in started:
            v.wait_ready()
    except BaseException:
        for v in started:
            v.stop()
        raise
    return started
