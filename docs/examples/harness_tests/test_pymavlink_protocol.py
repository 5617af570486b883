"""A pymavlink protocol test: read a parameter and watch the vehicle's clock in SIM time.

``--speedup max`` (lockstep) is fine for pymavlink, which has no wall-clock timeouts of
its own; ``hexsitl_vehicle.sim_sleep`` waits sim seconds whatever the pace.
"""

from __future__ import annotations

import pytest
from pymavlink import mavutil

from autopilot.harness import ProcessVehicle


@pytest.mark.hexsitl(speedup="max")
def test_param_read_and_sim_clock(hexsitl_vehicle: ProcessVehicle) -> None:
    link = mavutil.mavlink_connection(
        hexsitl_vehicle.urls.pymavlink, source_system=255, source_component=190
    )
    try:
        hb = link.wait_heartbeat(timeout=10)
        assert hb is not None and link.target_system == hexsitl_vehicle.sysid == 1
        link.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
        msg = link.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
        assert msg is not None and msg.param_id == "MIS_TAKEOFF_ALT"
        assert msg.param_value == pytest.approx(2.5)  # PX4's default take-off altitude

        before = hexsitl_vehicle.sim_time_s
        after = hexsitl_vehicle.run(hexsitl_vehicle.sim_sleep(20.0), timeout_s=30.0)
        assert after >= before + 20.0
        # the client's own stream agrees: SYSTEM_TIME.time_boot_ms is the sim clock (read
        # on through what queued in the socket meanwhile; the stream is 1 Hz of sim time)
        boot_ms = 0
        while boot_ms < 1000 * (before + 19.0):
            st = link.recv_match(type="SYSTEM_TIME", blocking=True, timeout=5)
            assert st is not None, "SYSTEM_TIME stream stopped"
            assert st.time_boot_ms >= boot_ms  # never backwards
            boot_ms = st.time_boot_ms
    finally:
        link.close()
