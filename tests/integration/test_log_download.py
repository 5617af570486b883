"""Onboard log download from the real vehicle process with pymavlink as the client.

With ``--log-dir`` the vehicle lists ``flight.tlog`` and serves it as it was at listing
time: the download equals the file's first ``size`` bytes, byte for byte, while the
vehicle's telemetry keeps flowing. Without ``--log-dir`` the list is empty (num_logs 0).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest

from tests.integration.mav_client import MavClient
from tests.integration.vehicle_process import VehicleProcess

pytestmark = pytest.mark.integration

LOG_DATA_LEN = 90


def _download(c: MavClient, log_id: int, size: int, timeout_s: float) -> tuple[bytes, int]:
    """Whole log: ask for everything, then re-request each gap after a quiet 0.5 s.
    Returns the bytes and how many telemetry messages arrived meanwhile."""
    buf = bytearray(size)
    have = bytearray(-(-size // LOG_DATA_LEN))
    telemetry = 0
    c.mav.log_request_data_send(c.sysid, 1, log_id, 0, 0xFFFFFFFF)
    deadline = time.monotonic() + timeout_s
    last_rx = time.monotonic()
    while not all(have):
        assert time.monotonic() < deadline, f"{have.count(0)} of {len(have)} chunks missing"
        m = c.conn.recv_match(type=["LOG_DATA", "ATTITUDE"], blocking=True, timeout=0.1)
        if m is not None and m.get_type() == "ATTITUDE":
            telemetry += 1
        elif m is not None and m.id == log_id and m.count:
            buf[m.ofs : m.ofs + m.count] = bytes(m.data[: m.count])
            have[m.ofs // LOG_DATA_LEN] = 1
            last_rx = time.monotonic()
        elif time.monotonic() - last_rx > 0.5:
            first = have.index(0)
            end = have.find(1, first)
            end = len(have) if end < 0 else end
            c.mav.log_request_data_send(
                c.sysid, 1, log_id, first * LOG_DATA_LEN, (end - first) * LOG_DATA_LEN
            )
            last_rx = time.monotonic()
    c.mav.log_request_end_send(c.sysid, 1)
    return bytes(buf), telemetry


@pytest.mark.timeout(90)
def test_tlog_downloads_byte_identical_while_telemetry_flows(
    vehicle_factory: Any, tmp_path: Path
) -> None:
    log_dir = tmp_path / "logs"
    v: VehicleProcess = vehicle_factory(log_dir=log_dir, speedup="3")
    with MavClient(v.client_port) as c:
        c.collect("HEARTBEAT", 2.0)  # let the .tlog grow past its write buffer
        c.mav.log_request_list_send(c.sysid, 1, 0, 0xFFFF)
        entry = c.recv("LOG_ENTRY", timeout_s=5.0)
        assert (entry.id, entry.num_logs, entry.last_log_num) == (0, 1, 0)
        assert entry.size > 1000
        assert abs(entry.time_utc - time.time()) < 120
        data, telemetry = _download(c, 0, entry.size, timeout_s=60.0)
        assert telemetry > 0  # ATTITUDE kept coming during the transfer
        c.mav.log_request_data_send(c.sysid, 1, 5, 0, 90)  # no such log
        bad = c.recv("LOG_DATA", timeout_s=5.0, id=5)
        assert bad.count == 0
    assert v.stop() == 0  # flushes and closes the .tlog
    served = (log_dir / "flight.tlog").read_bytes()
    assert len(served) > entry.size  # the file grew on after the listing ...
    assert data == served[: entry.size]  # ... and the snapshot is what was listed


@pytest.mark.timeout(60)
def test_without_log_dir_the_list_is_empty(vehicle_factory: Any) -> None:
    v: VehicleProcess = vehicle_factory(log_dir=None)
    with MavClient(v.client_port) as c:
        c.mav.log_request_list_send(c.sysid, 1, 0, 0xFFFF)
        entry = c.recv("LOG_ENTRY", timeout_s=5.0)
        assert (entry.num_logs, entry.size) == (0, 0)
