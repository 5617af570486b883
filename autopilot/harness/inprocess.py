"""A vehicle in the test's own process: stepped by the test, or served over UDP.

Stepped (the default): nothing advances unless the test calls :meth:`step`,
:meth:`run_for`, :meth:`run_until` or awaits :meth:`sim_sleep`: the clock is paused
between calls, no socket is opened, and the same seed and steps give the same flight log
bit for bit. Served (``serve=True``): the runner paces the clock in a background thread and
serves the API link over UDP as ``hexsitl run`` does, so real clients can connect; the
runner then owns the clock (no step or pause), and events still happen at their sim times.

The vehicle is built by ``hexsitl run``'s own argument parsing and construction, so a spec
means the same thing in-process as in a subprocess.
"""

from __future__ import annotations

import asyncio
import tempfile
import threading
import time
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any, TypeVar

from autopilot.harness.artifacts import Artifacts
from autopilot.harness.monitor import GPS_FIX_3D, READY_SENSOR_BITS
from autopilot.harness.ports import PortReservation, reserve_udp_port
from autopilot.harness.process import VehicleError
from autopilot.harness.spec import VehicleSpec
from autopilot.harness.urls import ConnectionUrls
from autopilot.lib.clock import US_PER_S
from autopilot.mavlink.telemetry.health import sensor_bits
from autopilot.sitl.runner import Runner, RunOptions, RunResult
from autopilot.sitl.sim_events import SimEvent
from autopilot.sitl.telemetry_adapter import StackTelemetryView
from autopilot.sitl.vehicle import FAST_DT_US, Vehicle

__all__ = ["InProcessVehicle", "build_vehicle", "start_in_process"]

T = TypeVar("T")
READY_SIM_TIMEOUT_S = 60.0
SLEEP_CHUNK_TICKS = 250  # sim_sleep yields to the event loop every simulated second


def build_vehicle(spec: VehicleSpec, work_dir: Path) -> Vehicle:
    """The :class:`Vehicle` ``hexsitl run`` would build for ``spec`` (events excluded: the
    caller schedules them). Raises ConfigError naming the bad field."""
    from autopilot.sitl.cli import _build_vehicle, build_parser

    words = ["run", *spec.with_(events=()).run_args(work_dir), *spec.extra_args]
    args = build_parser(words).parse_args(words)
    vehicle: Vehicle = _build_vehicle(args)
    return vehicle


class InProcessVehicle:
    """One :class:`Vehicle` with its event schedule, logs and (served) UDP runner."""

    def __init__(
        self,
        vehicle: Vehicle,
        spec: VehicleSpec,
        log_dir: Path | None,
        serve: bool,
        reservation: PortReservation | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.spec = spec
        self.log_dir = log_dir
        self.serve = serve
        self._reservation = reservation
        client = reservation.port if reservation is not None else 0
        self.runner = Runner(
            vehicle,
            RunOptions(
                speedup=spec.speedup_factor,
                log_dir=log_dir,
                api_remote_port=client,
                api_local_port=0,
                gcs_link=False,
                quiet=True,
                events=spec.events,
            ),
        )
        """Owns the tlog and the event schedule in both modes; runs only when served."""
        self._view = StackTelemetryView(vehicle, vehicle.vibration)
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._result: RunResult | None = None
        self._error: BaseException | None = None
        self._stopped = False

    # ------------------------------------------------------------ state
    @property
    def now_us(self) -> int:
        return self.vehicle.now_us

    @property
    def sim_time_s(self) -> float:
        return self.vehicle.now_us / US_PER_S

    @property
    def client_port(self) -> int:
        return self.runner.options.api_remote_port

    @property
    def urls(self) -> ConnectionUrls:
        """Client connection strings (served mode only)."""
        if not self.serve or not self.runner.links:
            raise VehicleError("not served: start with serve=True to connect clients")
        return ConnectionUrls("127.0.0.1", self.client_port, self.runner.links[0].local_port)

    @property
    def artifacts(self) -> Artifacts | None:
        return None if self.log_dir is None else Artifacts(self.log_dir)

    def healthy(self) -> bool:
        """The same test as over the wire: READY_SENSOR_BITS healthy and a 3D fix."""
        _, _, ok = sensor_bits(self._view)
        fix = self.vehicle.gnss
        return ok & READY_SENSOR_BITS == READY_SENSOR_BITS and (
            fix is not None and fix.fix_type >= GPS_FIX_3D
        )

    # ------------------------------------------------------------ time (stepped)
    def _stepping(self) -> None:
        if self.serve:
            raise VehicleError("served: the runner paces the clock (start with serve=False)")
        if self._stopped:
            raise VehicleError("stopped")

    def step(self, ticks: int = 1) -> int:
        """Advance ``ticks`` fast steps (4 ms each); events due on the way happen on the
        tick they fall due. The sim time after, µs."""
        self._stepping()
        v = self.vehicle
        ev = self.runner.events
        tick = v.tick
        for _ in range(ticks):
            tick()
            if v.now_us >= ev.next_us:
                ev.apply_due(v)
        return v.now_us

    def run_for(self, sim_s: float) -> int:
        """Advance ``sim_s`` seconds of sim time; the sim time after, µs."""
        return self.step(max(0, round(sim_s * US_PER_S) // FAST_DT_US))

    def run_until(self, pred: Callable[[Vehicle], bool], timeout_sim_s: float) -> float:
        """Step until ``pred(vehicle)``, checked every 20 ms of sim time; the sim time it
        held. VehicleError after ``timeout_sim_s``."""
        end_us = self.now_us + round(timeout_sim_s * US_PER_S)
        while not pred(self.vehicle):
            if self.now_us >= end_us:
                raise VehicleError(f"not within {timeout_sim_s:g} s of sim time")
            self.step(5)
        return self.sim_time_s

    def wait_ready(self, timeout_sim_s: float = READY_SIM_TIMEOUT_S) -> float:
        """Stepped: step until healthy. Served: wait (wall) until healthy. The sim time."""
        if not self.serve:
            return self.run_until(lambda _v: self.healthy(), timeout_sim_s)
        budget = 3.0 * timeout_sim_s / (self.spec.speedup_factor or 20.0) + 10.0
        deadline = time.monotonic() + budget
        while not self.healthy():
            self._check_thread()
            if time.monotonic() > deadline:
                raise VehicleError(f"not healthy within {budget:.1f} s wall")
            time.sleep(0.01)
        return self.sim_time_s

    async def sim_sleep(self, sim_s: float) -> float:
        """``await vehicle.sim_sleep(30)``: 30 s of sim time pass; stepped, the vehicle is
        stepped in 1 s chunks with the event loop served between them. The sim time after."""
        target_us = self.now_us + round(sim_s * US_PER_S)
        if not self.serve:
            while self.now_us < target_us:
                left = (target_us - self.now_us + FAST_DT_US - 1) // FAST_DT_US
                self.step(min(SLEEP_CHUNK_TICKS, left))
                await asyncio.sleep(0)
            return self.sim_time_s
        while self.now_us < target_us:
            self._check_thread()
            await asyncio.sleep(0.005)
        return self.sim_time_s

    def run(self, coro: Coroutine[Any, Any, T], timeout_s: float = 120.0) -> T:
        """Run an async test body on a fresh event loop with a wall-time limit."""

        async def bounded() -> T:
            async with asyncio.timeout(timeout_s):
                return await coro

        return asyncio.run(bounded())

    # ------------------------------------------------------------ events
    def schedule(self, *events: SimEvent) -> None:
        """Add events (autopilot.harness.failure/wind/gnss_outage); one already due
        happens on the next tick."""
        for e in events:
            if self._loop is not None:  # served: the runner's thread owns the schedule
                self._loop.call_soon_threadsafe(self.runner.events.add, e)
            else:
                self.runner.events.add(e)

    @property
    def applied_events(self) -> list[tuple[int, SimEvent, bool]]:
        """(sim µs, event, produced) of the events that happened so far."""
        return list(self.runner.events.applied)

    # ------------------------------------------------------------ serving
    def _start_serving(self, timeout_s: float = 10.0) -> None:
        def serve() -> None:
            async def main() -> RunResult:
                self._loop = asyncio.get_running_loop()
                return await self.runner.run()

            try:
                self._result = asyncio.run(main())
            except BaseException as exc:  # reported to the test's thread
                self._error = exc

        self._thread = threading.Thread(target=serve, name="hexsitl-inprocess", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not (self.runner.links and self._loop is not None):
            self._check_thread()
            if time.monotonic() > deadline:
                raise VehicleError(f"links not open within {timeout_s} s")
            time.sleep(0.005)

    def _check_thread(self) -> None:
        if self._error is not None:
            raise VehicleError(f"the runner failed: {self._error!r}") from self._error
        if self._thread is not None and not self._thread.is_alive() and not self._stopped:
            raise VehicleError("the runner ended on its own")

    # ------------------------------------------------------------ the end
    def stop(self) -> None:
        """End the run and write the logs (tlog, flight log, run.json). Idempotent."""
        if self._stopped:
            return
        self._stopped = True
        try:
            if self._thread is not None and self._loop is not None:
                self._loop.call_soon_threadsafe(self.runner.stop, "harness stop")
                self._thread.join(timeout=10.0)
                if self._error is not None:
                    raise VehicleError(f"the runner failed: {self._error!r}") from self._error
            else:
                self.runner.close_logs()
                if self.log_dir is not None:
                    self.vehicle.save_logs(self.log_dir, self.spec.speedup_factor)
        finally:
            if self._reservation is not None:
                self._reservation.release()

    def __enter__(self) -> InProcessVehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def start_in_process(
    spec: VehicleSpec | None = None,
    work_dir: Path | None = None,
    *,
    log_dir: Path | bool | None = True,
    serve: bool = False,
    wait: bool = True,
    timeout_sim_s: float = READY_SIM_TIMEOUT_S,
) -> InProcessVehicle:
    """Build the vehicle of ``spec`` in this process; ``wait``: until healthy (stepped:
    by stepping it, before any client could connect, so still reproducible).

    ``log_dir=True`` keeps the logs in ``work_dir/log``; ``serve=True`` then opens its API
    link on a reserved client port and runs it in a background thread."""
    spec = spec if spec is not None else VehicleSpec()
    if work_dir is None:
        work_dir = Path(tempfile.mkdtemp(prefix="hexsitl-"))
    work_dir.mkdir(parents=True, exist_ok=True)
    logs = work_dir / "log" if log_dir is True else (log_dir or None)
    vehicle = build_vehicle(spec, work_dir)
    reservation = reserve_udp_port() if serve else None
    iv = InProcessVehicle(vehicle, spec, logs, serve=False, reservation=reservation)
    try:
        if wait:
            iv.wait_ready(timeout_sim_s)
        if serve:
            iv.serve = True
            iv._start_serving()
    except BaseException:
        iv.stop()
        raise
    return iv
