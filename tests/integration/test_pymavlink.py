"""pymavlink as a ground station: identity, telemetry, params, mission round trip, tlog.

A strict client: every request of the vehicle is recorded, so the tests check the wire
protocol (MISSION_REQUEST_INT only, ACK after the last item), not only the end result.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from tests.integration.mav_client import ItemInt, MavClient
from tests.integration.missions import HOME, Waypoint, ten_waypoints
from tests.integration.vehicle_process import VehicleProcess

pytestmark = pytest.mark.integration

MAV_TYPE_HEXAROTOR = 13
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_MISSION_ACCEPTED = 0
MAV_PARAM_TYPE_REAL32 = 9


def mission_items(wps: list[Waypoint]) -> list[ItemInt]:
    """NAV_WAYPOINTs: hold 0 s, acceptance 2 m, pass-through 0, yaw NaN (vehicle default)."""
    return [
        ItemInt(
            seq=i,
            frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            command=16,
            autocontinue=1,
            param1=0.0,
            param2=2.0,
            param3=0.0,
            param4=math.nan,
            x=round(w.lat_deg * 1e7),
            y=round(w.lon_deg * 1e7),
            z=w.rel_alt_m,
        )
        for i, w in enumerate(wps)
    ]


@pytest.fixture
def client(module_vehicle: VehicleProcess) -> Any:
    with MavClient(module_vehicle.client_port) as c:
        yield c


@pytest.mark.timeout(30)
def test_heartbeat_says_px4_hexarotor_sysid_1_compid_1(client: MavClient) -> None:
    hb = client.first_heartbeat
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert (hb.type, hb.autopilot) == (MAV_TYPE_HEXAROTOR, MAV_AUTOPILOT_PX4)
    assert hb.base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.get_msgbuf()[0] == 0xFD  # MAVLink 2 magic


@pytest.mark.timeout(30)
def test_global_position_int_is_at_px4_sitl_home_on_the_ground(client: MavClient) -> None:
    m = client.recv("GLOBAL_POSITION_INT", timeout_s=5.0)
    # 1e-5 deg of latitude ~ 1.1 m: the estimate of a vehicle sitting at home.
    assert m.lat / 1e7 == pytest.approx(HOME.lat_deg, abs=1e-5)
    assert m.lon / 1e7 == pytest.approx(HOME.lon_deg, abs=1e-5)
    assert m.alt / 1e3 == pytest.approx(HOME.alt_m, abs=2.0)  # mm AMSL
    assert m.relative_alt / 1e3 == pytest.approx(0.0, abs=1.0)


@pytest.mark.timeout(30)
def test_param_read_set_and_clamp(client: MavClient) -> None:
    pv = client.param_read("MIS_TAKEOFF_ALT")
    assert (pv.param_type, pv.param_value) == (MAV_PARAM_TYPE_REAL32, pytest.approx(2.5))
    assert 0 <= pv.param_index < pv.param_count
    assert client.param_set("MIS_TAKEOFF_ALT", 5.0).param_value == pytest.approx(5.0)
    assert client.param_read("MIS_TAKEOFF_ALT").param_value == pytest.approx(5.0)
    # Out of range (max 80 m): the answer carries the value actually stored.
    stored = client.param_set("MIS_TAKEOFF_ALT", 1000.0).param_value
    assert stored <= 80.0
    assert client.param_read("MIS_TAKEOFF_ALT").param_value == pytest.approx(stored)
    assert client.param_set("MIS_TAKEOFF_ALT", 2.5).param_value == pytest.approx(2.5)


@pytest.mark.timeout(30)
def test_mission_upload_then_download_is_identical(client: MavClient) -> None:
    items = mission_items(ten_waypoints())
    up = client.upload_mission(items)
    assert up.ack_type == MAV_MISSION_ACCEPTED, up
    assert up.plain_requests == 0, "vehicle sent MISSION_REQUEST instead of MISSION_REQUEST_INT"
    assert sorted(set(up.requested)) == list(range(10)), up.requested
    down = client.download_mission()
    assert len(down) == len(items)
    for sent, got in zip(items, down, strict=True):
        assert sent.same_as(got), f"uploaded {sent}\ndownloaded {got}"


@pytest.mark.timeout(30)
def test_mission_item_int_with_unsupported_command_is_refused(client: MavClient) -> None:
    """A bad item gets a MISSION_ACK error, and the stored plan stays as it was."""
    before = client.download_mission()
    bad = mission_items(ten_waypoints()[:2])
    bad[1] = dataclasses.replace(bad[1], command=31999)  # not a MAV_CMD
    up = client.upload_mission(bad)
    assert up.ack_type not in (None, MAV_MISSION_ACCEPTED), up
    after = client.download_mission()
    assert len(after) == len(before)
    assert all(a.same_as(b) for a, b in zip(before, after, strict=True))


@pytest.mark.timeout(60)
def test_tlog_opens_with_pymavlink_and_mavlogdump(vehicle_factory: Any, tmp_path: Path) -> None:
    log_dir = tmp_path / "tlog-run"
    v: VehicleProcess = vehicle_factory(log_dir=log_dir)
    items = mission_items(ten_waypoints())
    with MavClient(v.client_port) as c:
        assert c.upload_mission(items).ack_type == MAV_MISSION_ACCEPTED
        c.collect("HEARTBEAT", 0.5)
    assert v.stop() == 0, v.console()
    tlog = log_dir / "flight.tlog"
    assert tlog.is_file(), sorted(p.name for p in log_dir.iterdir())

    mlog = mavutil.mavlink_connection(str(tlog))
    counts: dict[str, int] = {}
    wp_xy: dict[int, tuple[int, int]] = {}
    try:
        while (m := mlog.recv_match(type=["HEARTBEAT", "MISSION_ITEM_INT"])) is not None:
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
            if m.get_type() == "MISSION_ITEM_INT":
                wp_xy[m.seq] = (m.x, m.y)
    finally:
        mlog.close()
    assert counts.get("HEARTBEAT", 0) >= 1, counts
    assert wp_xy == {it.seq: (it.x, it.y) for it in items}

    mavlogdump = Path(sys.executable).parent / "mavlogdump.py"
    out = subprocess.run(
        [sys.executable, str(mavlogdump), "--types", "HEARTBEAT,MISSION_ITEM_INT", str(tlog)],
        capture_output=True, text=True, timeout=30, check=True,
    )  # fmt: skip
    lines = out.stdout.splitlines()
    assert any("HEARTBEAT {" in ln and "autopilot : 12" in ln for ln in lines), out.stdout[:2000]
    dumped_items = [ln for ln in lines if "MISSION_ITEM_INT {" in ln]
    assert len(dumped_items) >= len(items), out.stdout[-2000:]
