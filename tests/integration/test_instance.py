"""--instance N: sysid 1+N and PX4 SITL's port offsets, so several vehicles run side by side."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.sitl.runner import RunOptions

REPO = Path(__file__).resolve().parents[2]


def test_ports_follow_px4_sitl_for_each_instance() -> None:
    # PX4 SITL: API 14580+i -> 14540+i, GCS 18570+i -> 14550 (the GCS port is shared)
    assert RunOptions.ports_for_instance(0) == {
        "api_remote_port": 14540, "api_local_port": 14580,
        "gcs_remote_port": 14550, "gcs_local_port": 18570,
    }  # fmt: skip
    assert RunOptions.ports_for_instance(3) == {
        "api_remote_port": 14543, "api_local_port": 14583,
        "gcs_remote_port": 14550, "gcs_local_port": 18573,
    }  # fmt: skip


@pytest.mark.integration
@pytest.mark.timeout(30)
def test_two_instances_fly_side_by_side_with_their_own_sysid() -> None:
    socks: list[socket.socket] = []
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for instance in (1, 2):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            s.settimeout(5.0)
            socks.append(s)
            procs.append(
                subprocess.Popen(
                    [sys.executable, "-m", "autopilot.sitl.cli", "run", "--instance", str(instance),
                     "--api-port", str(s.getsockname()[1]), "--api-local-port", "0",
                     "--no-gcs-link", "--exit-after", "20"],
                    cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                )
            )  # fmt: skip
        for instance, s in zip((1, 2), socks, strict=True):
            parser = mavlink2.MAVLink(None)
            deadline = time.monotonic() + 5.0
            sysids: set[int] = set()
            while time.monotonic() < deadline and not sysids:
                for m in parser.parse_buffer(s.recv(65536)) or []:
                    if m.get_type() == "HEARTBEAT":
                        sysids.add(m.get_srcSystem())
            assert sysids == {1 + instance}
    finally:
        for p in procs:
            p.terminate()
            p.wait(timeout=5)
        for s in socks:
            s.close()
