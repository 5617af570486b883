"""MAVProxy, headless on the GCS link, loads a QGC WPL 110 waypoint file onto the vehicle.

MAVProxy reads its commands from stdin (a pipe, no terminal). ``--cmd`` does not do here:
it runs before MAVProxy has heard the vehicle, and with a ``udpin`` master nothing can be
sent until the first datagram says where the vehicle is, so the upload would go nowhere.
The test waits for "Detected vehicle", then writes ``wp load FILE``. State and logs go to a
temp dir; MAVProxy is ended by PID, then pymavlink downloads the mission over the API link
to check what MAVProxy actually sent (both links share one mission store).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.integration.mav_client import MavClient
from tests.integration.missions import ten_waypoints, write_qgc_wpl
from tests.integration.vehicle_process import VehicleProcess, free_udp_port

pytestmark = pytest.mark.integration

MAVPROXY = Path(sys.executable).parent / "mavproxy.py"


def _end(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)


def _wait_text(path: Path, needle: str, proc: subprocess.Popen[bytes], timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        text = path.read_text(errors="replace")
        if needle in text:
            return text
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    raise AssertionError(f"MAVProxy never printed {needle!r}; output:\n{path.read_text()[-3000:]}")


@pytest.mark.timeout(90)
def test_mavproxy_wp_load_uploads_the_file(vehicle_factory: object, tmp_path: Path) -> None:
    gcs_port = free_udp_port()
    v: VehicleProcess = vehicle_factory(gcs_port=gcs_port)  # type: ignore[operator]
    assert v.gcs_local_port, "ready line names no GCS link"
    wps = ten_waypoints()
    wpl = write_qgc_wpl(tmp_path / "ten.waypoints", wps, acceptance_m=2.0)
    out_path = tmp_path / "mavproxy.out"
    cmd = [
        sys.executable, str(MAVPROXY), f"--master=udpin:127.0.0.1:{gcs_port}",
        f"--state-basedir={tmp_path}",
    ]  # fmt: skip
    with out_path.open("wb") as out:
        proc = subprocess.Popen(
            cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.PIPE, cwd=tmp_path
        )
    try:
        assert proc.stdin is not None
        _wait_text(out_path, "Detected vehicle 1:1", proc, timeout_s=15.0)
        proc.stdin.write(f"wp load {wpl}\n".encode())
        proc.stdin.flush()
        text = _wait_text(out_path, f"Sent all {len(wps)} waypoints", proc, timeout_s=30.0)
    finally:
        if proc.stdin is not None:
            proc.stdin.close()
        _end(proc)
    assert f"Loaded {len(wps)} waypoints from" in text

    with MavClient(v.client_port) as c:  # the API link
        got = c.download_mission()
    assert len(got) == len(wps)
    for it, w in zip(got, wps, strict=True):
        assert it.command == 16
        assert it.frame in (3, 6)  # GLOBAL_RELATIVE_ALT (MAVProxy may send the _INT frame)
        assert abs(it.x - round(w.lat_deg * 1e7)) <= 1  # degE7, MAVProxy may truncate
        assert abs(it.y - round(w.lon_deg * 1e7)) <= 1
        assert math.isclose(it.z, w.rel_alt_m, abs_tol=1e-3)
        assert math.isclose(it.param2, 2.0, abs_tol=1e-6)  # acceptance radius column
