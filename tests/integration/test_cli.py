"""The ``hexsitl`` command line as a user meets it: bad arguments, the parameter table,
and how soon a started vehicle is heard on the wire."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from tests.integration.vehicle_process import READY_RE, free_udp_port, vehicle_command

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[2]
HEXSITL = Path(sys.executable).parent / "hexsitl"


def hexsitl(*args: str, timeout_s: float = 30.0) -> subprocess.CompletedProcess[str]:
    """The console script when installed, else ``python -m autopilot.sitl.cli``."""
    exe = [str(HEXSITL)] if HEXSITL.is_file() else [sys.executable, "-m", "autopilot.sitl.cli"]
    return subprocess.run(
        [*exe, *args], capture_output=True, text=True, timeout=timeout_s, cwd=REPO,
        stdin=subprocess.DEVNULL,
    )  # fmt: skip


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("--speedup", "fast"), "--speedup"),
        (("--speedup", "0"), "--speedup"),
        (("--home", "100,0,0"), "--home"),
        (("--home", "47.3,8.5"), "--home"),
        (("--params", "missing.toml"), "--params"),
        (("--mission", "missing.plan"), "--mission"),
        (("--api-port", "70000"), "--api-port"),
        (("--exit-after", "-1"), "--exit-after"),
    ],
)
def test_bad_argument_stops_with_one_line_naming_the_field(
    args: tuple[str, ...], field: str
) -> None:
    port = str(free_udp_port())
    r = hexsitl("run", "--no-gcs-link", "--api-port", port, "--exit-after", "1", *args)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert len(lines) == 1, r.stderr
    assert field in lines[0], lines[0]
    assert "Traceback" not in r.stderr
    assert "ready" not in r.stdout  # never got as far as opening links


@pytest.mark.timeout(60)
def test_bad_parameter_value_in_file_names_the_parameter(tmp_path: Path) -> None:
    params = tmp_path / "bad.params"
    params.write_text("MIS_TAKEOFF_ALT 1000\n")  # max 80 m
    r = hexsitl("run", "--no-gcs-link", "--exit-after", "1", "--params", str(params))
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(lines) == 1 and "--params" in lines[0] and "MIS_TAKEOFF_ALT" in lines[0], lines


@pytest.mark.timeout(60)
def test_params_prints_the_table_with_mis_takeoff_alt() -> None:
    r = hexsitl("params")
    assert r.returncode == 0, r.stderr
    rows = [ln for ln in r.stdout.splitlines() if ln.startswith("|")]
    assert rows[0].replace(" ", "").startswith("|name|default|min|max|")
    row = next(ln for ln in rows if "MIS_TAKEOFF_ALT" in ln)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1:5] == ["2.5", "0", "80", "m"], cells  # PX4's default, range and unit
    names = [c.split("|")[1].strip(" `") for c in rows[2:]]
    assert len(names) == len(set(names)) >= 30  # each parameter once, the whole stack


@pytest.mark.timeout(30)
def test_first_heartbeat_within_1_s_of_start(tmp_path: Path) -> None:
    """Measured from Popen to the first HEARTBEAT on the client's socket (< 1 s wanted;
    asserts < 2 s to tolerate a loaded CI host). The ready line names the real local port."""
    parser = mavlink2.MAVLink(None)
    console = tmp_path / "console.txt"
    sender_port = 0
    first_datagram_s: float | None = None
    heartbeat_s: float | None = None
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
        sock.settimeout(10.0)
        cmd = vehicle_command(
            client_port=port, log_dir=None, speedup="1", extra=("--exit-after", "5")
        )
        with console.open("wb") as out:
            t0 = time.monotonic()
            proc = subprocess.Popen(
                cmd, cwd=REPO, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
            )
        try:
            while heartbeat_s is None:
                data, (_, sender_port) = sock.recvfrom(4096)
                now = time.monotonic() - t0
                if first_datagram_s is None:
                    first_datagram_s = now
                msgs = parser.parse_buffer(data) or []
                if any(m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1 for m in msgs):
                    heartbeat_s = now
        finally:
            proc.terminate()
            proc.wait(timeout=5)
    assert first_datagram_s is not None and heartbeat_s is not None
    print(
        f"start-up: first datagram {first_datagram_s * 1000:.0f} ms, "
        f"first HEARTBEAT {heartbeat_s * 1000:.0f} ms after Popen"
    )
    text = console.read_text()
    assert proc.returncode == 0, text
    assert heartbeat_s < 2.0
    ready = READY_RE.search(text)
    assert ready is not None, text
    assert int(ready["api_local"]) == sender_port  # --api-local-port 0: the bound one
