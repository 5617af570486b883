"""Failure injection at sim times: in the real process (an events mark) and in-process.

The world fails (the GNSS receiver goes silent); the flight stack learns of it only from
its sensors, and the vehicle's health says so. The in-process test steps the vehicle
itself: no sockets, a few hundred milliseconds of wall time.
"""

from __future__ import annotations

import pytest

from autopilot.harness import InProcessVehicle, ProcessVehicle, failure, gnss_outage


@pytest.mark.hexsitl(speedup="max", events=[failure(5.0, "gps", "off")])
def test_gps_failure_in_the_process(hexsitl_vehicle: ProcessVehicle) -> None:
    assert hexsitl_vehicle.health().ready  # the fixture waited for this
    hexsitl_vehicle.wait_sim_time(7.0)
    h = hexsitl_vehicle.health()
    assert h.gps_fix_type is not None and h.gps_fix_type < 3  # no 3D fix any more
    assert not h.ready


def test_gnss_outage_in_process(hexsitl_sim: InProcessVehicle) -> None:
    start = hexsitl_sim.sim_time_s
    hexsitl_sim.schedule(gnss_outage(start + 1.0, 3.0))
    hexsitl_sim.run_for(2.0)  # 1 s into the outage
    assert not hexsitl_sim.healthy()
    hexsitl_sim.run_for(4.0)  # 2 s after it ended
    assert hexsitl_sim.healthy()
    assert len(hexsitl_sim.applied_events) == 2  # GPS off, then back
