"""Start and stop the real vehicle process (``python -m autopilot.sitl.cli run``) for the tests.

The vehicle sends its API link to a UDP port the client listens on; the test picks that
port free beforehand and lets the vehicle take an ephemeral local port, read back from
the ready line. Console output goes to a file (not a pipe) so a chatty vehicle can never
block on a full pipe, and so a failing test can quote it.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

READY_RE = re.compile(
    r"hexsitl: vehicle sysid (?P<sysid>\d+) ready: "
    r"API link udp [\d.]+:(?P<api_local>\d+) -> (?P<api_remote>\d+)"
    r"(?:, GCS link udp [\d.]+:(?P<gcs_local>\d+) -> (?P<gcs_remote>\d+))?"
)
READY_TIMEOUT_S = 10.0
STOP_TIMEOUT_S = 5.0
# Fast enough to keep the suite short, slow enough for MAVSDK's wall-clock timeouts.
SPEEDUP = os.environ.get("HEXSITL_IT_SPEEDUP", "10")


def free_udp_port() -> int:
    """A UDP port that was free a moment ago (bind to port 0, read it, close)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
    return port


def vehicle_command(
    *,
    client_port: int,
    log_dir: Path | None,
    speedup: str = SPEEDUP,
    seed: int = 1,
    gcs_port: int | None = None,
    extra: tuple[str, ...] = (),
) -> list[str]:
    cmd = [
        sys.executable, "-m", "autopilot.sitl.cli", "run",
        "--speedup", speedup,
        "--seed", str(seed),
        "--api-port", str(client_port),
        "--api-local-port", "0",
    ]  # fmt: skip
    if gcs_port is None:
        cmd.append("--no-gcs-link")
    else:
        cmd += ["--gcs-port", str(gcs_port), "--gcs-local-port", "0"]
    if log_dir is not None:
        cmd += ["--log-dir", str(log_dir)]
    return cmd + list(extra)


@dataclass
class VehicleProcess:
    """A running vehicle, the ports it uses and where its console output goes."""

    proc: subprocess.Popen[bytes]
    console_path: Path
    client_port: int
    log_dir: Path | None
    speedup: float | None
    api_local_port: int = 0
    gcs_local_port: int | None = None
    sysid: int = 0
    started_wall_s: float = field(default_factory=time.monotonic)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def console(self, tail_lines: int = 40) -> str:
        try:
            lines = self.console_path.read_text(errors="replace").splitlines()
        except OSError:
            return "<no console output>"
        return "\n".join(lines[-tail_lines:])

    def wait_ready(self, timeout_s: float = READY_TIMEOUT_S) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = READY_RE.search(self.console_path.read_text(errors="replace"))
            if m is not None:
                self.sysid = int(m["sysid"])
                self.api_local_port = int(m["api_local"])
                if int(m["api_remote"]) != self.client_port:
                    raise AssertionError(
                        f"API link sends to {m['api_remote']}, not {self.client_port}"
                    )
                if m["gcs_local"] is not None:
                    self.gcs_local_port = int(m["gcs_local"])
                return
            if self.proc.poll() is not None:
                raise AssertionError(
                    f"vehicle exited with {self.proc.returncode} before ready:\n{self.console()}"
                )
            time.sleep(0.02)
        raise AssertionError(f"no ready line within {timeout_s} s:\n{self.console()}")

    def wait_exit(self, timeout_s: float) -> int:
        """Wait for a self-ending run (--exit-after, --exit-on-land); kill it if late."""
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(
                f"vehicle still running after {timeout_s} s:\n{self.console()}"
            ) from None

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=STOP_TIMEOUT_S)

    def stop(self) -> int:
        """SIGTERM, then SIGKILL after 5 s; the exit code (negative: killed by signal)."""
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.kill()
        return self.proc.returncode


def start_vehicle(
    console_dir: Path,
    *,
    log_dir: Path | None = None,
    speedup: str = SPEEDUP,
    seed: int = 1,
    client_port: int | None = None,
    gcs_port: int | None = None,
    extra: tuple[str, ...] = (),
    wait_ready: bool = True,
) -> VehicleProcess:
    """Popen the vehicle with its console in ``console_dir`` and wait for the ready line."""
    port = free_udp_port() if client_port is None else client_port
    console_dir.mkdir(parents=True, exist_ok=True)
    console_path = console_dir / f"vehicle-{port}.console"
    cmd = vehicle_command(
        client_port=port,
        log_dir=log_dir,
        speedup=speedup,
        seed=seed,
        gcs_port=gcs_port,
        extra=extra,
    )
    with console_path.open("wb") as out:
        proc = subprocess.Popen(
            cmd,
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            cwd=Path(__file__).resolve().parents[2],
        )
    vp = VehicleProcess(
        proc=proc,
        console_path=console_path,
        client_port=port,
        log_dir=log_dir,
        speedup=None if speedup == "max" else float(speedup),
    )
    if wait_ready:
        try:
            vp.wait_ready()
        except BaseException:
            vp.stop()
            raise
    return vp
