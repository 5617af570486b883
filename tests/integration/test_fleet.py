"""``hexsitl run --vehicles 2``: two vehicles in one process, each on its PX4 SITL ports
with its own sysid; both arm and take off from pymavlink at once."""

from __future__ import annotations

import math
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.integration.mav_client import MavClient
from tests.integration.vehicle_process import free_udp_port, start_vehicle

NAN = math.nan
ROOT = Path(__file__).resolve().parents[2]
READY_LINE = re.compile(r"hexsitl: vehicle sysid (\d+) ready: API link udp [\d.]+:(\d+) -> (\d+)")


def _two_free_ports() -> int:
    """P such that P and P+1 were both free a moment ago (vehicle k sends to P+k)."""
    for _ in range(50):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as a:
            a.bind(("127.0.0.1", 0))
            port: int = a.getsockname()[1]
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as b:
                try:
                    b.bind(("127.0.0.1", port + 1))
                except OSError:
                    continue
                return port
    raise AssertionError("no two consecutive free UDP ports")


@pytest.mark.integration
@pytest.mark.timeout(90)
def test_two_vehicles_in_one_process_arm_and_take_off(tmp_path: Path) -> None:
    port = _two_free_ports()
    gcs_port = free_udp_port()  # both GCS links send there, as PX4's all send to 14550
    vp = start_vehicle(
        tmp_path, client_port=port, log_dir=tmp_path / "logs", speedup="10",
        gcs_port=gcs_port, extra=("--vehicles", "2"),
    )  # fmt: skip
    try:
        ready = {int(s): (int(loc), int(rem)) for s, loc, rem in READY_LINE.findall(vp.console())}
        # vehicle k: sysid 1+k, its API link sends to the client's port + k (PX4's 14540+i)
        assert sorted(ready) == [1, 2]
        assert ready[1][1] == port and ready[2][1] == port + 1
        clients = [MavClient(port), MavClient(port + 1)]
        try:
            assert [c.sysid for c in clients] == [1, 2]
            deadline = time.monotonic() + 10.0
            for c in clients:
                while c.arm() != 0:  # refused until the EKF has its first GNSS fix
                    assert time.monotonic() < deadline, f"sysid {c.sysid} never armable"
                    c.collect("HEARTBEAT", 0.2)
            for c in clients:
                assert c.command_long(22, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == 0  # takeoff
            alts: dict[int, float] = {}
            lats: dict[int, float] = {}
            deadline = time.monotonic() + 10.0  # 100 s of sim at 10x; the climb takes ~5 s
            while time.monotonic() < deadline and not (len(alts) == 2 and min(alts.values()) > 2.0):
                for c in clients:
                    m = c.recv("GLOBAL_POSITION_INT", timeout_s=2.0)
                    alts[c.sysid] = m.relative_alt / 1e3
                    lats[c.sysid] = m.lat / 1e7
            # MIS_TAKEOFF_ALT is 2.5 m: both climbed there
            assert alts[1] > 2.0 and alts[2] > 2.0, alts
            # vehicle 2 stands 3 m north of vehicle 1: 3 m = 2.7e-5 deg of latitude
            assert lats[2] - lats[1] == pytest.approx(2.7e-5, abs=1.5e-5)
            # the monitor on the shared GCS port hears both: one row per sysid, both armed
            mon = subprocess.run(
                [sys.executable, "-m", "gcs_scripts.monitor", "--once", "--no-download",
                 "--url", f"udpin://0.0.0.0:{gcs_port}", "--timeout", "10"],
                cwd=ROOT, capture_output=True, text=True, timeout=40, check=False,
            )  # fmt: skip
            assert mon.returncode == 0, mon.stderr
            rows = mon.stdout.strip().splitlines()
            assert rows[0].startswith("sysid"), mon.stdout
            assert [r.split()[0] for r in rows[1:]] == ["1", "2"], mon.stdout
            assert all("ARMED" in r for r in rows[1:]), mon.stdout
        finally:
            for c in clients:
                c.close()
    finally:
        assert vp.stop() == 0, vp.console()
    for k in (1, 2):
        assert (tmp_path / "logs" / f"vehicle{k}" / "flight.tlog").stat().st_size > 0
        assert (tmp_path / "logs" / f"vehicle{k}" / "flight_log.npz").is_file()
