"""A duplicate instance (issue 11): a second ``hexsitl run --instance 0`` on the ports of a
running one stops at start with one line naming the port and the instance, exit 2, and
the first vehicle goes on serving its client.

The ports are instance 0's layout with free local ports passed explicitly, so the test
never collides with a vehicle someone else runs on this machine on 14580/18570.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from tests.integration.vehicle_process import free_udp_port

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
START_TIMEOUT_S = 20.0


def run_cmd(api_port: int, api_local: int, gcs_local: int) -> list[str]:
    return [
        sys.executable, "-m", "autopilot.sitl.cli", "run", "--instance", "0",
        "--speedup", "1", "--api-port", str(api_port), "--api-local-port", str(api_local),
        "--gcs-port", str(free_udp_port()), "--gcs-local-port", str(gcs_local),
    ]  # fmt: skip


def heartbeats_from(sock: socket.socket, seconds: float) -> int:
    """HEARTBEATs of the autopilot (1/1) heard on ``sock`` within ``seconds``."""
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    sock.settimeout(0.2)
    n = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            data = sock.recv(65536)
        except TimeoutError:
            continue
        for m in parser.parse_buffer(data) or []:
            if m.get_type() == "HEARTBEAT" and (m.get_srcSystem(), m.get_srcComponent()) == (1, 1):
                n += 1
    return n


def test_second_instance_on_taken_ports_exits_2_with_one_line(tmp_path: Path) -> None:
    api_local, gcs_local = free_udp_port(), free_udp_port()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as client:
        client.bind(("127.0.0.1", 0))
        api_port = client.getsockname()[1]
        console = tmp_path / "first.console"
        with console.open("wb") as out:
            first = subprocess.Popen(
                run_cmd(api_port, api_local, gcs_local), stdout=out, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, cwd=ROOT,
            )  # fmt: skip
        try:
            deadline = time.monotonic() + START_TIMEOUT_S
            while b" ready: " not in console.read_bytes():
                assert first.poll() is None and time.monotonic() < deadline, console.read_text()
                time.sleep(0.05)
            # the same ports again (API taken first), then only the GCS port taken
            cases = [(api_local, gcs_local, api_local), (free_udp_port(), gcs_local, gcs_local)]
            for api, gcs, taken in cases:
                second = subprocess.run(
                    run_cmd(api_port, api, gcs), capture_output=True, cwd=ROOT,
                    timeout=START_TIMEOUT_S, check=False,
                )  # fmt: skip
                err = second.stderr.decode()
                assert second.returncode == 2, err
                assert (
                    err
                    == f"hexsitl: UDP 127.0.0.1:{taken} is in use (instance 0 already running?)\n"
                )
                assert b"ready" not in second.stdout
            assert first.poll() is None, console.read_text()  # the first runs on, unharmed
            assert heartbeats_from(client, 1.5) >= 1
        finally:
            first.terminate()
            rc = first.wait(timeout=10)
    assert rc == 0, console.read_text()
