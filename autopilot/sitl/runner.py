"""The SITL runner: paces the sim clock against the wall clock and moves bytes over UDP.

This is one of two places allowed to read the wall clock (the other is the transport).
Speed-up modes: real time (1), N times real time, and ``max`` (lockstep: as fast as the
CPU allows, yielding to the event loop every LOCKSTEP_LOOK_NS of wall time so clients are
still served).
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import json
import signal
import sys
import time
from collections.abc import Coroutine
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TypeVar

from autopilot.lib.clock import US_PER_S
from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.tlog import TlogWriter
from autopilot.sitl.log_store import DirectoryLogStore
from autopilot.sitl.run_logs import RunLogStream
from autopilot.sitl.sim_events import EventSchedule, SimEvent
from autopilot.sitl.transport import LinkAddress, PortInUseError, UdpLink
from autopilot.sitl.vehicle import FAST_DT_US, Vehicle

T_co = TypeVar("T_co", covariant=True)

API_REMOTE_BASE = 14540
API_LOCAL_BASE = 14580
GCS_REMOTE_PORT = 14550
GCS_LOCAL_BASE = 18570
API_REMOTE_MAX_OFFSET = 9
MAX_MODE_TICKS_PER_YIELD = 5  # 20 ms of sim time between end-condition checks (lockstep)
LOCKSTEP_LOOK_NS = 500_000
"""Lockstep: wall time between looks at the sockets (two event-loop turns, then the links
serviced; ~15 us per turn). One turn every 5 ticks was ~6 % of the process at ~90x; a look
per 0.5 ms costs the same at 90x and less the faster the tick. A client's PING round trip
stays as before (median ~1.3 ms on a loaded 2-core machine, before and after); 1 ms added
~0.5 ms to it."""
LOCKSTEP_IDLE_LOOK_NS = 2_000_000
"""Lockstep with no live peer on any link (nobody sent a valid frame within the peer
timeout): looks every 2 ms of wall time. Nobody waits for an answer then; a new client's
first datagram waits at most this long, and telemetry to the default remote goes out in
2 ms bursts. Each look, and each datagram sent to a port nobody listens on (which comes
back as an ICMP error the event loop reads), costs the run time."""
LINGER_SIM_US = 1_000_000  # after landing: 1 s of sim time and 0.5 s of wall time
LINGER_WALL_S = 0.5
MAX_CATCH_UP_TICKS = 250  # a stalled host skips ahead rather than spiralling
MAX_DATAGRAM_BYTES = 1200  # frames sent together share a datagram up to this size (MTU-safe)
LOG_FLUSH_PERIOD_US = 500_000  # wall us between log flushes (1 s asked): a kill -9 loses ~this
ROWS_WITHOUT_LOG_DIR = 3000  # 60 s of flight log at 50 Hz kept in memory without --log-dir


@dataclass(frozen=True, slots=True)
class RunOptions:
    """How to run: pace, end conditions, logs and the two links' addresses."""

    speedup: float | None = 1.0  # None: as fast as possible (lockstep)
    exit_after_s: float | None = None
    exit_on_land: bool = False
    log_dir: Path | None = None
    host: str = "127.0.0.1"  # where the links send until a peer speaks
    bind_host: str = "127.0.0.1"  # where they listen: loopback only unless --bind says so
    api_remote_port: int = API_REMOTE_BASE
    api_local_port: int = API_LOCAL_BASE
    gcs_remote_port: int = GCS_REMOTE_PORT
    gcs_local_port: int = GCS_LOCAL_BASE
    gcs_link: bool = True
    quiet: bool = False
    instance: int = 0  # named in the error when a port is taken
    events: tuple[SimEvent, ...] = ()  # applied at their sim times (--events FILE)

    @staticmethod
    def ports_for_instance(instance: int) -> dict[str, int]:
        """PX4 SITL's ports for instance ``instance`` (px4-rc.mavlink: instances above 9
        all send their API link to 14549, which keeps 14550 for the ground station)."""
        return {
            "api_remote_port": API_REMOTE_BASE + min(instance, API_REMOTE_MAX_OFFSET),
            "api_local_port": API_LOCAL_BASE + instance,
            "gcs_remote_port": GCS_REMOTE_PORT,
            "gcs_local_port": GCS_LOCAL_BASE + instance,
        }


@dataclass(frozen=True, slots=True)
class RunResult:
    sim_s: float
    wall_s: float
    reason: str
    log_dir: Path | None

    @property
    def realtime_factor(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


def _wall_us() -> int:
    return time.monotonic_ns() // 1000


def datagrams(frames: list[bytes], limit: int = MAX_DATAGRAM_BYTES) -> list[bytes]:
    """Frames due together, packed into as few datagrams of at most ``limit`` bytes as
    their order allows (a frame is never split). Like PX4, which fills a UDP buffer per
    loop: every MAVLink parser reads several frames from one datagram, and each datagram
    saves a system call (~5 us) at hundreds of times real time."""
    if len(frames) < 2:
        return frames
    out: list[bytes] = []
    cur: list[bytes] = []
    size = 0
    for f in frames:
        n = len(f)
        if cur and size + n > limit:
            out.append(b"".join(cur))
            cur = []
            size = 0
        cur.append(f)
        size += n
    out.append(b"".join(cur))
    return out


class Runner:
    """Owns the links, the tlog and the pacing loop for one vehicle."""

    def __init__(self, vehicle: Vehicle, options: RunOptions) -> None:
        self.vehicle = vehicle
        self.options = options
        self.links: list[UdpLink] = []
        self._stop_reason: str | None = None
        self._arm_mark: tuple[int, float] | None = None  # (sim_us, wall_s) at first arming
        self._flight: tuple[float, float] | None = None  # (sim_s, wall_s) arm -> disarm
        self._landed_mark: tuple[int, float] | None = None
        self._epoch_unix_us = time.time_ns() // 1000
        vehicle.signing.set_unix_offset_us(self._epoch_unix_us - _wall_us())  # signing clock
        self.tlog: TlogWriter | None = None
        self.events = EventSchedule(options.events, vehicle.config.seed)
        self.logs: RunLogStream | None = None
        self._next_flush_wall_us = 0
        if options.log_dir is not None:
            options.log_dir.mkdir(parents=True, exist_ok=True)
            self.tlog = TlogWriter(options.log_dir / "flight.tlog")
            vehicle.set_frame_sink(self.frame_sink)
            vehicle.set_log_store(DirectoryLogStore([self.tlog.path], self.tlog.flush))
            vehicle.start_ulog(options.log_dir / "flight.ulg", self._epoch_unix_us)
            self.logs = RunLogStream(vehicle, options.log_dir, options.speedup)
        else:
            vehicle.log.retain_rows = ROWS_WITHOUT_LOG_DIR  # nothing reads more: stay flat

    def frame_sink(self, frame: bytes) -> None:
        """Every MAVLink frame in and out, stamped on the sim clock from the start epoch."""
        if self.tlog is not None:
            self.tlog.write(self._epoch_unix_us + self.vehicle.now_us, frame)

    def flush_logs(self) -> None:
        """Put everything logged so far on disk (the tlog, the flight log, detections,
        events, run.json); without a log dir, trim the in-memory log to its bound."""
        if self.tlog is not None:
            self.tlog.flush()
        if self.vehicle.ulog is not None:
            self.vehicle.ulog.flush()
        if self.logs is not None:
            self.logs.flush()
        else:
            self.vehicle.log.flush()

    def close_logs(self) -> None:
        """Close the streamed logs (tlog, ULog, run logs): before the end-of-run files."""
        if self.tlog is not None:
            self.tlog.close()
        if self.vehicle.ulog is not None:
            self.vehicle.ulog.close()
        if self.logs is not None:
            self.logs.close()

    def _flush_logs_if_due(self, wall_us: int) -> None:
        """flush_logs once every LOG_FLUSH_PERIOD_US of wall time."""
        if wall_us >= self._next_flush_wall_us:
            self._next_flush_wall_us = wall_us + LOG_FLUSH_PERIOD_US
            self.flush_logs()

    def stop(self, reason: str) -> None:
        self._stop_reason = reason

    async def open_links(self) -> None:
        """Bind every link's port exclusively; on a failure close those already bound."""
        o = self.options
        addresses = [LinkAddress(o.bind_host, o.api_local_port, o.host, o.api_remote_port)]
        if o.gcs_link:
            addresses.append(LinkAddress(o.bind_host, o.gcs_local_port, o.host, o.gcs_remote_port))
        try:
            for address in addresses:
                self.links.append(await UdpLink.open(address))
        except OSError:
            for link in self.links:
                link.close()
            self.links.clear()
            raise

    def _service_links(self) -> int:
        """Feed what the sockets received, then send what is due (including protocol
        retries that run on wall time). Returns the wall time (us) it read."""
        v = self.vehicle
        wall = _wall_us()
        v.set_wall_time(wall)  # peer timeouts (data link, offboard) advance even in silence
        self._flush_logs_if_due(wall)  # here: every runner's loop (a fleet's too) passes by
        now = v.now_us
        for i, link in enumerate(self.links):
            inbox = link.inbox
            ep = v.links[i]
            while inbox:
                data, addr = inbox.popleft()
                if not link.admit(data, addr, wall):
                    continue  # another peer is alive: counted, never parsed
                valid = ep.peer_frames
                v.receive(i, data, wall)
                if ep.peer_frames != valid:
                    # a CRC-checked frame (signed with our key when signing is required)
                    link.confirm(addr, wall)
            wall_due = ep.next_wall_timer_us()
            if ep.wake_us <= now or (wall_due is not None and wall_due <= wall):
                link.send(datagrams(ep.outgoing(now, wall)))
        return wall

    def _mark_flight(self) -> None:
        """Time the flight segment (first arm to the disarm after it) for benchmarks."""
        v = self.vehicle
        armed = v.commander.armed
        if self._arm_mark is None:
            if armed:
                self._arm_mark = (v.now_us, time.monotonic())
        elif self._flight is None and not armed:
            sim0, wall0 = self._arm_mark
            self._flight = ((v.now_us - sim0) / US_PER_S, time.monotonic() - wall0)

    def _ended(self) -> str | None:
        o = self.options
        v = self.vehicle
        self._mark_flight()
        if v.now_us >= self.events.next_us:
            self.events.apply_due(v)
        if self._stop_reason is not None:
            return self._stop_reason
        if o.exit_after_s is not None and v.now_us >= o.exit_after_s * US_PER_S:
            return f"exit after {o.exit_after_s:g} s"
        if o.exit_on_land and v.landed_and_disarmed:
            # linger so that clients see the disarmed heartbeat before the link goes quiet
            if self._landed_mark is None:
                self._landed_mark = (v.now_us, time.monotonic())
            sim0, wall0 = self._landed_mark
            if v.now_us - sim0 >= LINGER_SIM_US and time.monotonic() - wall0 >= LINGER_WALL_S:
                return "landed and disarmed"
        else:
            self._landed_mark = None
        return None

    def print_ready(self) -> None:
        """The one "ready" line clients and scripts wait for: sysid and each link's ports."""
        names = ["API", "GCS"]
        desc = ", ".join(
            f"{names[i]} link udp {link.address.local_host}:{link.local_port} -> "
            f"{link.address.remote_port}"
            for i, link in enumerate(self.links)
        )
        print(f"hexsitl: vehicle sysid {self.vehicle.config.sysid} ready: {desc}", flush=True)

    async def run(self) -> RunResult:
        await self.open_links()
        if not self.options.quiet:
            self.print_ready()
        v = self.vehicle
        speed = self.options.speedup
        wall0 = time.monotonic()
        sim0_us = v.now_us
        self._service_links()  # first heartbeat right away
        if speed is None:
            return self._finish(await self._run_lockstep(), time.monotonic() - wall0)
        reason: str | None = None
        while reason is None:
            target_us = sim0_us + (time.monotonic() - wall0) * speed * US_PER_S
            n = 0
            while v.now_us + FAST_DT_US <= target_us and n < MAX_CATCH_UP_TICKS:
                v.tick()
                self._send_due()
                n += 1
            if n == MAX_CATCH_UP_TICKS:  # fell behind: re-anchor instead of bursting
                wall0 = time.monotonic()
                sim0_us = v.now_us
            self._service_links()
            next_wall = wall0 + (v.now_us + FAST_DT_US - sim0_us) / (speed * US_PER_S)
            await asyncio.sleep(max(0.0, next_wall - time.monotonic()))
            reason = self._ended()
        self._service_links()
        return self._finish(reason, time.monotonic() - wall0)

    async def _run_lockstep(self) -> str:
        """``--speedup max``: ticks as fast as the CPU allows; telemetry is taken in the
        tick it becomes due (stamped with that tick's time) and sent at the next look, the
        end conditions are checked every MAX_MODE_TICKS_PER_YIELD ticks (on sim time: same
        ticks every run), and the sockets are looked at (frames sent, links serviced, one
        event-loop turn) once every LOCKSTEP_LOOK_NS of wall time while a link has a live peer,
        else every LOCKSTEP_IDLE_LOOK_NS. One look's frames share
        MTU-sized datagrams: a send per due tick was ~7 % of the run (the syscall and
        asyncio's sendto), and datagram boundaries mean nothing to MAVLink. Returns the
        stop reason."""
        v = self.vehicle
        tick = v.tick
        clock = v.clock
        pairs = list(zip(v.links, self.links, strict=False))  # fixed once the links are open
        pending: list[list[bytes]] = [[] for _ in pairs]
        monotonic_ns = time.monotonic_ns
        wall = _wall_us()  # protocol retries run on wall time: this look's reading suffices
        next_look_ns = monotonic_ns() + LOCKSTEP_LOOK_NS
        reason: str | None = None
        while reason is None:
            for _ in range(MAX_MODE_TICKS_PER_YIELD):
                tick()
                now = clock.now_us
                for k, (ep, _link) in enumerate(pairs):
                    if ep.wake_us <= now:
                        pending[k].extend(ep.outgoing(now, wall))
            if monotonic_ns() >= next_look_ns:
                self._send_pending(pairs, pending)
                # Two turns: in the first the loop polls the sockets but resumes this task
                # before it runs the read callbacks; in the second the datagrams are in the
                # inboxes, so they are served now, not one look later.
                await asyncio.sleep(0)
                await asyncio.sleep(0)
                wall = self._service_links()
                next_look_ns = monotonic_ns() + self.look_period_ns(wall)
            reason = self._ended()
        self._send_pending(pairs, pending)
        self._service_links()
        return reason

    def look_period_ns(self, wall_us: int) -> int:
        """Wall time to the next lockstep look: short while a client is there to answer."""
        live = any(link.gate.alive(wall_us) for link in self.links)
        return LOCKSTEP_LOOK_NS if live else LOCKSTEP_IDLE_LOOK_NS

    @staticmethod
    def _send_pending(
        pairs: list[tuple[LinkEndpoint, UdpLink]], pending: list[list[bytes]]
    ) -> None:
        """Send each link's frames taken since the last look, in order, and forget them."""
        for (_ep, link), frames in zip(pairs, pending, strict=True):
            if frames:
                link.send(datagrams(frames))
                frames.clear()

    def _send_due(self) -> None:
        """Send telemetry that became due in this tick, stamped with this tick's time."""
        v = self.vehicle
        now = v.now_us
        for ep, link in zip(v.links, self.links, strict=False):
            if ep.wake_us <= now:
                link.send(datagrams(ep.outgoing(now, _wall_us())))

    def link_report(self) -> list[str]:
        """One line per link: its peer and what the peer gate and codec dropped."""
        names = ["API", "GCS"]
        lines = []
        for i, (link, ep) in enumerate(zip(self.links, self.vehicle.links, strict=False)):
            g = link.gate
            peer = f"{g.peer[0]}:{g.peer[1]}" if g.confirmed else "none"
            lines.append(
                f"hexsitl: {names[i] if i < len(names) else i} link: peer {peer} "
                f"({g.peer_changes} taken), foreign_datagrams {g.foreign_datagrams} "
                f"({g.foreign_bytes} B) dropped, bad_frames {ep.codec.bad_frames}, "
                f"mavlink1_frames {ep.codec.v1_frames} dropped"
            )
        return lines

    def link_stats(self) -> list[dict[str, object]]:
        """Per link: the transport's peer counters and the codec's frame counters (written
        to links.json beside the run's logs)."""
        names = ["API", "GCS"]
        out: list[dict[str, object]] = []
        for i, (link, ep) in enumerate(zip(self.links, self.vehicle.links, strict=False)):
            c = ep.codec
            out.append(
                {
                    "link": names[i] if i < len(names) else str(i),
                    "local_port": link.local_port,
                    **link.stats(),
                    "frames_in": c.frames_in,
                    "bad_frames": c.bad_frames,
                    "unknown_frames": c.unknown_frames,
                    "mavlink1_frames": c.v1_frames,
                }
            )
        return out

    def _finish(self, reason: str, wall_s: float) -> RunResult:
        link_stats = self.link_stats()  # while the sockets still know their ports
        for link in self.links:
            link.close()
        self.close_logs()
        log_dir = self.options.log_dir
        if log_dir is not None:
            self.vehicle.save_logs(log_dir, self.options.speedup)
            (log_dir / "links.json").write_text(json.dumps(link_stats, indent=2) + "\n")
        result = RunResult(self.vehicle.now_us / US_PER_S, wall_s, reason, log_dir)
        if not self.options.quiet:
            print(
                f"hexsitl: stopped ({reason}) after {result.sim_s:.1f} s sim in "
                f"{wall_s:.1f} s wall ({result.realtime_factor:.1f}x)",
                flush=True,
            )
            if self._flight is not None:
                fs, fw = self._flight
                print(
                    f"hexsitl: flight: {fs:.3f} s sim in {fw:.3f} s wall "
                    f"({fs / fw if fw > 0 else float('inf'):.1f}x)",
                    flush=True,
                )
            for line in self.link_report():
                print(line, flush=True)
        return result


class Stoppable(Protocol[T_co]):
    """A runner: stopped by a signal, run to its end (Runner, FleetRunner)."""

    def stop(self, reason: str) -> None: ...
    def run(self) -> Coroutine[Any, Any, T_co]: ...


def run_until_stopped(runner: Stoppable[T_co], instances: str) -> T_co:
    """Run ``runner`` until an end condition or SIGINT/SIGTERM; a taken port ends with one
    line naming it and the ``instances`` that may hold it (exit 2), any other socket error
    with one line (exit 1)."""

    async def main() -> T_co:
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError, RuntimeError):
                loop.add_signal_handler(sig, runner.stop, f"signal {sig.name}")
        return await runner.run()

    # everything built so far (modules, the vehicle, its maps) lives as long as the process:
    # out of the collector's sight, the per-tick collections scan only what ticks allocate
    gc.freeze()
    try:
        return asyncio.run(main())
    except PortInUseError as exc:
        print(
            f"hexsitl: UDP {exc.host}:{exc.port} is in use ({instances} already running?)",
            file=sys.stderr,
        )
        raise SystemExit(2) from None
    except OSError as exc:
        print(f"hexsitl: error: {exc}", file=sys.stderr)
        raise SystemExit(1) from None


def run_blocking(vehicle: Vehicle, options: RunOptions) -> RunResult:
    """Run until an end condition or SIGINT/SIGTERM, then write the logs."""
    return run_until_stopped(Runner(vehicle, options), f"instance {options.instance}")
