"""The harness's process path: a bad start is a VehicleError quoting the console, a stop
frees everything, and a fleet's vehicles are distinct instances."""

from __future__ import annotations

from pathlib import Path

import pytest

from autopilot.harness import VehicleError, VehicleSpec, start_fleet, start_process
from autopilot.harness import ports as ports_mod

pytestmark = pytest.mark.integration


@pytest.mark.timeout(60)
def test_bad_scenario_is_a_vehicle_error_with_the_console(tmp_path: Path) -> None:
    with pytest.raises(VehicleError, match=r"exited with 2 before ready(.|\n)*--scenario"):
        start_process(VehicleSpec(scenario="no_such_world"), tmp_path)


@pytest.mark.timeout(90)
def test_fleet_of_two_then_stop_frees_ports_and_processes(tmp_path: Path) -> None:
    fleet = start_fleet(VehicleSpec(speedup="max"), 2, tmp_path)
    try:
        assert [v.sysid for v in fleet] == [1, 2]
        assert len({v.client_port for v in fleet}) == 2
        assert all(v.health().ready for v in fleet)
        assert {v.spec.seed for v in fleet} == {1, 2}
    finally:
        codes = [v.stop() for v in fleet]
    assert codes == [0, 0]  # SIGTERM: a clean stop, logs written
    for v in fleet:
        assert v.proc.poll() is not None
        assert v.artifacts is not None and v.artifacts.flight_log.is_file()
        # the reservation is gone: the port can be locked again
        r = ports_mod._try(v.client_port, "127.0.0.1", ports_mod._lock_dir())
        assert r is not None
        r.release()


@pytest.mark.timeout(60)
def test_served_in_process_vehicle_talks_udp_and_applies_events(tmp_path: Path) -> None:
    from pymavlink import mavutil

    from autopilot.harness import gnss_outage, start_in_process

    served = start_in_process(VehicleSpec(speedup=10), tmp_path, serve=True)
    link = mavutil.mavlink_connection(served.urls.pymavlink, source_system=255)
    try:
        assert link.wait_heartbeat(timeout=5) is not None
        assert link.target_system == 1
        with pytest.raises(VehicleError, match="served"):
            served.step(1)  # the runner owns the clock
        at_s = served.sim_time_s + 0.5
        served.schedule(gnss_outage(at_s, 1.0))
        after = served.run(served.sim_sleep(2.0), timeout_s=20.0)
        assert after >= at_s + 1.5
        # GPS off at at_s, back 1 s later, each within one runner loop (a few ms) of due
        times = [t / 1e6 for t, _, _ in served.applied_events]
        assert times == [pytest.approx(at_s, abs=0.05), pytest.approx(at_s + 1.0, abs=0.05)]
    finally:
        link.close()
        served.stop()
    assert served.artifacts is not None and served.artifacts.tlog.stat().st_size > 0
