"""Start and stop the real vehicle process for the tests: thin wrappers over the public
harness (autopilot.harness), kept so that the integration tests read as before.

The vehicle sends its API link to a UDP port the client listens on; that port is reserved
by the harness (a lock no other harness user, e.g. another xdist worker, will take) and
the vehicle takes an ephemeral local port, read back from the ready line. Console output
goes to a file (not a pipe) so a chatty vehicle can never block on a full pipe, and so a
failing test can quote it. Errors are AssertionErrors here: a vehicle that does not start
fails the test.
"""

from __future__ import annotations

import os
from pathlib import Path

from autopilot.harness import READY_RE, ProcessVehicle, VehicleError, VehicleSpec, claim_udp_port
from autopilot.harness.process import START_TIMEOUT_S, start_process, vehicle_argv

__all__ = [
    "READY_RE",
    "SPEEDUP",
    "VehicleProcess",
    "free_udp_port",
    "start_vehicle",
    "vehicle_command",
]

READY_TIMEOUT_S = START_TIMEOUT_S
# Fast enough to keep the suite short, slow enough for MAVSDK's wall-clock timeouts.
SPEEDUP = os.environ.get("HEXSITL_IT_SPEEDUP", "10")
_REPO = Path(__file__).resolve().parents[2]


def free_udp_port() -> int:
    """A UDP port reserved for this test process (harness.claim_udp_port)."""
    return claim_udp_port()


def _spec(speedup: str, seed: int, extra: tuple[str, ...]) -> VehicleSpec:
    return VehicleSpec(seed=seed, speedup=speedup, extra_args=extra)


def vehicle_command(
    *,
    client_port: int,
    log_dir: Path | None,
    speedup: str = SPEEDUP,
    seed: int = 1,
    gcs_port: int | None = None,
    extra: tuple[str, ...] = (),
) -> list[str]:
    return vehicle_argv(
        _spec(speedup, seed, extra),
        _REPO,
        client_port=client_port,
        log_dir=log_dir,
        gcs_port=gcs_port,
    )


class VehicleProcess(ProcessVehicle):
    """A running vehicle, the ports it uses and where its console output goes."""

    def wait_ready(self, timeout_s: float = READY_TIMEOUT_S) -> None:
        try:
            self.wait_started(timeout_s)
        except VehicleError as exc:
            raise AssertionError(str(exc)) from None

    def wait_exit(self, timeout_s: float) -> int:
        """Wait for a self-ending run (--exit-after, --exit-on-land); kill it if late."""
        try:
            return super().wait_exit(timeout_s)
        except VehicleError as exc:
            raise AssertionError(str(exc)) from None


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
    vp = start_process(
        _spec(speedup, seed, extra),
        console_dir,
        log_dir=log_dir,
        client_port=client_port,
        monitor=False,
        gcs_port=gcs_port,
        wait=False,
        cwd=_REPO,
        vehicle_class=VehicleProcess,
    )
    assert isinstance(vp, VehicleProcess)
    if wait_ready:
        try:
            vp.wait_ready()
        except BaseException:
            vp.stop()
            raise
    return vp
