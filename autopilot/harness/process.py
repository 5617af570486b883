"""The real ``hexsitl run`` process, started for a test and never outliving it.

Ports: the client port comes from :func:`~autopilot.harness.ports.reserve_udp_port` and
stays reserved until :meth:`ProcessVehicle.stop`; the vehicle binds its own ports to 0 and
prints them on its ready line; the monitor's port is bound to 0 by the harness before the
start. Lifetime: the vehicle runs in its own session (process group), gets SIGTERM when
the thread that started it dies (Linux ``PR_SET_PDEATHSIG``), and every vehicle still
running at interpreter exit has its group killed (atexit). Console output goes to a file,
never a pipe, so a chatty vehicle cannot block and a failure can quote it.
"""

from __future__ import annotations

import asyncio
import atexit
import contextlib
import ctypes
import os
import re
import signal
import subprocess
import sys
import time
import weakref
from collections.abc import Coroutine
from pathlib import Path
from typing import Any, TypeVar

from autopilot.harness.artifacts import Artifacts
from autopilot.harness.monitor import Health, TelemetryMonitor
from autopilot.harness.ports import PortReservation, reserve_udp_port
from autopilot.harness.spec import VehicleSpec
from autopilot.harness.urls import ConnectionUrls

__all__ = ["READY_RE", "ProcessVehicle", "VehicleError", "start_process", "vehicle_argv"]

T = TypeVar("T")
READY_RE = re.compile(
    r"hexsitl: vehicle sysid (?P<sysid>\d+) ready: "
    r"API link udp [\d.]+:(?P<api_local>\d+) -> (?P<api_remote>\d+)"
    r"(?:, GCS link udp [\d.]+:(?P<gcs_local>\d+) -> (?P<gcs_remote>\d+))?"
)
"""The line ``hexsitl run`` prints once its sockets are bound."""
START_TIMEOUT_S = 10.0
HEALTH_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 5.0
_PR_SET_PDEATHSIG = 1
_live: weakref.WeakSet[ProcessVehicle] = weakref.WeakSet()


class VehicleError(RuntimeError):
    """The vehicle did not start, did not become ready, or ended badly (console quoted)."""


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """The child gets SIGTERM (a clean stop, logs written) when its parent thread dies."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)


@atexit.register
def _kill_leftovers() -> None:
    for v in list(_live):
        v.kill()


class ProcessVehicle:
    """A started ``hexsitl run``: its ports, URLs, readiness, sim time and artifacts."""

    def __init__(
        self,
        proc: subprocess.Popen[bytes],
        spec: VehicleSpec,
        console_path: Path,
        client_port: int,
        log_dir: Path | None,
        monitor: TelemetryMonitor | None,
        reservation: PortReservation | None,
    ) -> None:
        self.proc = proc
        self.spec = spec
        self.console_path = console_path
        self.client_port = client_port
        self.log_dir = log_dir
        self.monitor = monitor
        self._reservation = reservation
        self.speedup: float | None = spec.speedup_factor
        """The speed-up as a number (None: max), to size wall-clock waits."""
        self.api_local_port = 0
        self.gcs_local_port: int | None = None
        self.sysid = 0
        self.started_wall_s = time.monotonic()
        _live.add(self)

    # ------------------------------------------------------------ identity
    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def urls(self) -> ConnectionUrls:
        """Client connection strings (valid once the ready line was read)."""
        return ConnectionUrls("127.0.0.1", self.client_port, self.api_local_port)

    @property
    def artifacts(self) -> Artifacts | None:
        """The run's files (None: started without a log directory)."""
        if self.log_dir is None:
            return None
        return Artifacts(self.log_dir, self.console_path)

    def console(self, tail_lines: int = 40) -> str:
        """The last lines of the vehicle's stdout/stderr."""
        try:
            lines = self.console_path.read_text(errors="replace").splitlines()
        except OSError:
            return "<no console output>"
        return "\n".join(lines[-tail_lines:])

    # ------------------------------------------------------------ readiness
    def wait_started(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Wait for the ready line (sockets bound) and read the vehicle's ports from it."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = READY_RE.search(self.console_path.read_text(errors="replace"))
            if m is not None:
                self.sysid = int(m["sysid"])
                self.api_local_port = int(m["api_local"])
                if int(m["api_remote"]) != self.client_port:
                    raise VehicleError(
                        f"API link sends to {m['api_remote']}, not {self.client_port}"
                    )
                if m["gcs_local"] is not None:
                    self.gcs_local_port = int(m["gcs_local"])
                return
            if self.proc.poll() is not None:
                raise VehicleError(
                    f"vehicle exited with {self.proc.returncode} before ready:\n{self.console()}"
                )
            time.sleep(0.02)
        raise VehicleError(f"no ready line within {timeout_s} s:\n{self.console()}")

    def health(self) -> Health:
        """The monitor's newest view (raises without a monitor)."""
        return self._monitor().health()

    def wait_healthy(self, timeout_s: float = HEALTH_TIMEOUT_S) -> Health:
        """Wait (wall time) for HEARTBEAT, healthy sensors/EKF/arming check and a 3D fix."""
        h = self._monitor().wait_until(lambda h: h.ready or self.proc.poll() is not None, timeout_s)
        if not h.ready:
            state = (
                f"exited with {self.proc.returncode}" if self.proc.poll() is not None else
                f"not healthy within {timeout_s} s ({h.missing()})"
            )  # fmt: skip
            raise VehicleError(f"vehicle {state}:\n{self.console()}")
        return h

    def wait_ready(self, timeout_s: float = HEALTH_TIMEOUT_S) -> Health | None:
        """Ready line, then health when monitored (None without a monitor)."""
        self.wait_started(min(timeout_s, START_TIMEOUT_S))
        return self.wait_healthy(timeout_s) if self.monitor is not None else None

    def _monitor(self) -> TelemetryMonitor:
        if self.monitor is None:
            raise VehicleError("started without a monitor (monitor=False): no health, no sim time")
        return self.monitor

    # ------------------------------------------------------------ sim time
    @property
    def sim_time_s(self) -> float:
        """The vehicle's sim clock as its telemetry last said (time_boot_ms)."""
        t = self._monitor().health().sim_time_s
        return 0.0 if t is None else t

    def wait_sim_time(self, sim_s: float, timeout_s: float | None = None) -> float:
        """Block until the vehicle's clock reads ``sim_s``; the default wall budget is 3x
        what the speed-up promises plus 10 s."""
        budget = self._budget_s(sim_s - self.sim_time_s) if timeout_s is None else timeout_s
        h = self._monitor().wait_until(
            lambda h: (h.sim_time_s or 0.0) >= sim_s or self.proc.poll() is not None, budget
        )
        if (h.sim_time_s or 0.0) < sim_s:
            raise VehicleError(
                f"sim time {h.sim_time_s} s, not {sim_s} s within {budget:.1f} s wall:\n"
                f"{self.console()}"
            )
        return h.sim_time_s or 0.0

    def sim_sleep_blocking(self, sim_s: float) -> float:
        """Block for ``sim_s`` seconds of the vehicle's sim time; the clock reading after."""
        return self.wait_sim_time(self.sim_time_s + sim_s)

    async def sim_sleep(self, sim_s: float, poll_s: float = 0.01) -> float:
        """``await vehicle.sim_sleep(30)``: 30 s of SIM time pass (other tasks keep
        running); the clock reading after."""
        target = self.sim_time_s + sim_s
        deadline = time.monotonic() + self._budget_s(sim_s)
        while self.sim_time_s < target:
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise VehicleError(f"sim time stuck at {self.sim_time_s} s:\n{self.console()}")
            await asyncio.sleep(poll_s)
        return self.sim_time_s

    def _budget_s(self, sim_s: float) -> float:
        rate = self.speedup if self.speedup is not None else 20.0  # max: >= 20x on a busy box
        return 3.0 * max(sim_s, 0.0) / rate + 10.0

    def run(self, coro: Coroutine[Any, Any, T], timeout_s: float = 120.0) -> T:
        """Run an async test body on a fresh event loop with a wall-time limit (so tests
        need no pytest-asyncio)."""

        async def bounded() -> T:
            async with asyncio.timeout(timeout_s):
                return await coro

        return asyncio.run(bounded())

    # ------------------------------------------------------------ the end
    def wait_exit(self, timeout_s: float) -> int:
        """Wait for a self-ending run (--exit-after, --exit-on-land); kill it if late."""
        try:
            return self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            raise VehicleError(
                f"vehicle still running after {timeout_s} s:\n{self.console()}"
            ) from None
        finally:
            self._release()

    def kill(self) -> None:
        """SIGKILL the vehicle's process group (no logs but the tlog)."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=STOP_TIMEOUT_S)
        self._release()

    def stop(self) -> int:
        """SIGTERM (the vehicle writes its logs), SIGKILL after 5 s; the exit code
        (negative: killed by that signal). Idempotent."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.kill()
        self._release()
        return self.proc.returncode

    def _release(self) -> None:
        if self.proc.poll() is None:
            return
        if self.monitor is not None:
            self.monitor.close()
        if self._reservation is not None:
            self._reservation.release()
        _live.discard(self)

    def __enter__(self) -> ProcessVehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def vehicle_argv(
    spec: VehicleSpec,
    work_dir: Path,
    *,
    client_port: int,
    log_dir: Path | None,
    gcs_port: int | None,
) -> list[str]:
    """The full ``python -m autopilot.sitl.cli run`` command line."""
    cmd = [
        sys.executable, "-m", "autopilot.sitl.cli", "run",
        *spec.run_args(work_dir),
        "--api-port", str(client_port),
        "--api-local-port", "0",
    ]  # fmt: skip
    if gcs_port is None:
        cmd.append("--no-gcs-link")
    else:
        cmd += ["--gcs-port", str(gcs_port), "--gcs-local-port", "0"]
    if log_dir is not None:
        cmd += ["--log-dir", str(log_dir)]
    return cmd + list(spec.extra_args)


def start_process(
    spec: VehicleSpec | None = None,
    work_dir: Path | None = None,
    *,
    log_dir: Path | bool | None = True,
    client_port: int | None = None,
    monitor: bool = True,
    gcs_port: int | None = None,
    wait: bool = True,
    timeout_s: float = HEALTH_TIMEOUT_S,
    cwd: Path | None = None,
    vehicle_class: type[ProcessVehicle] = ProcessVehicle,
) -> ProcessVehicle:
    """Start ``hexsitl run`` for ``spec`` and (``wait``) return once it is ready.

    ``work_dir`` holds the console, generated params/events files and (``log_dir=True``)
    the logs in ``work_dir/log``; a fresh temporary directory when None. ``monitor`` points
    the GCS link at the harness's listener (health, sim time); with ``monitor=False`` the
    GCS link goes to ``gcs_port`` (None: no GCS link)."""
    import tempfile

    spec = spec if spec is not None else VehicleSpec()
    if work_dir is None:
        work_dir = Path(tempfile.mkdtemp(prefix="hexsitl-"))
    work_dir.mkdir(parents=True, exist_ok=True)
    logs = work_dir / "log" if log_dir is True else (log_dir or None)
    reservation = None
    if client_port is None:
        reservation = reserve_udp_port()
        client_port = reservation.port
    mon = TelemetryMonitor() if monitor else None
    console_path = work_dir / f"vehicle-{client_port}.console"
    try:
        cmd = vehicle_argv(
            spec,
            work_dir,
            client_port=client_port,
            log_dir=logs,
            gcs_port=mon.port if mon is not None else gcs_port,
        )
        with console_path.open("wb") as out:
            proc = subprocess.Popen(
                cmd,
                stdout=out,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                cwd=cwd,
                start_new_session=True,
                preexec_fn=_die_with_parent if sys.platform == "linux" else None,
            )
    except BaseException:
        if mon is not None:
            mon.close()
        if reservation is not None:
            reservation.release()
        raise
    v = vehicle_class(proc, spec, console_path, client_port, logs, mon, reservation)
    if wait:
        try:
            v.wait_ready(timeout_s)
        except BaseException:
            v.stop()
            raise
    return v
