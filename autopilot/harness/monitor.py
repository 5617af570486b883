"""A passive MAVLink listener on a vehicle's GCS link: readiness and the vehicle's sim time.

The harness never talks on the link the test's client uses: the process is started with
its GCS link sending to this socket (bound to port 0, so the port is the kernel's and
cannot collide). The listener never sends, so it is never the vehicle's ground station:
it cannot change arming checks, data-link-loss failsafes or which peer the API link
answers. A background thread keeps the newest HEARTBEAT, SYS_STATUS, GPS_RAW_INT and the
largest ``time_boot_ms`` (the vehicle's sim clock) of the autopilot component.
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

__all__ = ["READY_SENSOR_BITS", "Health", "TelemetryMonitor"]

READY_SENSOR_BITS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mav.MAV_SYS_STATUS_SENSOR_GPS
    | mav.MAV_SYS_STATUS_AHRS
    | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | mav.MAV_SYS_STATUS_PREARM_CHECK
)
"""SYS_STATUS bits that must be present, enabled and healthy for "ready": sensors, the
EKF's attitude and position (AHRS, XY) and the arming check, as MAVSDK's health_all_ok."""
GPS_FIX_3D = 3
AUTOPILOT_COMPID = 1


@dataclass(frozen=True, slots=True)
class Health:
    """What the vehicle last said about itself (None: not heard yet)."""

    heartbeat_seen: bool
    armed: bool
    sensors_healthy: int | None
    """SYS_STATUS bits present & enabled & healthy."""
    gps_fix_type: int | None
    sim_time_s: float | None

    @property
    def ready(self) -> bool:
        """HEARTBEAT, every READY_SENSOR_BITS healthy and a 3D GNSS fix."""
        return (
            self.heartbeat_seen
            and self.sensors_healthy is not None
            and self.sensors_healthy & READY_SENSOR_BITS == READY_SENSOR_BITS
            and self.gps_fix_type is not None
            and self.gps_fix_type >= GPS_FIX_3D
        )

    def missing(self) -> str:
        """Why not ready, for an error message."""
        if not self.heartbeat_seen:
            return "no HEARTBEAT"
        if self.sensors_healthy is None:
            return "no SYS_STATUS"
        lacking = READY_SENSOR_BITS & ~self.sensors_healthy
        if lacking:
            return f"SYS_STATUS bits not healthy: {lacking:#x}"
        return f"GPS fix type {self.gps_fix_type}"


class TelemetryMonitor:
    """Listens on 127.0.0.1:``port`` (0: any) in a daemon thread until :meth:`close`."""

    def __init__(self, host: str = "127.0.0.1", port: int = 0) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))
        self._sock.settimeout(0.1)
        self.port: int = self._sock.getsockname()[1]
        self._parser = mav.MAVLink(None)
        self._parser.robust_parsing = True
        self._cond = threading.Condition()
        self._heartbeat = False
        self._armed = False
        self._health: int | None = None
        self._fix: int | None = None
        self._boot_ms: int | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name=f"hexsitl-monitor-{self.port}")
        self._thread.daemon = True
        self._thread.start()

    def _loop(self) -> None:
        while not self._closed:
            try:
                data = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            try:
                msgs = self._parser.parse_buffer(data) or []
            except mav.MAVError:
                continue
            with self._cond:
                for m in msgs:
                    self._take(m)
                self._cond.notify_all()

    def _take(self, m: mav.MAVLink_message) -> None:
        if m.get_srcComponent() != AUTOPILOT_COMPID:
            return
        t = m.get_type()
        if t == "HEARTBEAT":
            self._heartbeat = True
            self._armed = bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        elif t == "SYS_STATUS":
            self._health = (
                m.onboard_control_sensors_present
                & m.onboard_control_sensors_enabled
                & m.onboard_control_sensors_health
            )
        elif t == "GPS_RAW_INT":
            self._fix = m.fix_type
        boot_ms = getattr(m, "time_boot_ms", None)
        if isinstance(boot_ms, int) and (self._boot_ms is None or boot_ms > self._boot_ms):
            self._boot_ms = boot_ms

    def health(self) -> Health:
        with self._cond:
            return Health(
                self._heartbeat,
                self._armed,
                self._health,
                self._fix,
                None if self._boot_ms is None else self._boot_ms / 1000.0,
            )

    def wait_until(self, pred: Callable[[Health], bool], timeout_s: float) -> Health:
        """Block until ``pred(health)`` or ``timeout_s`` of wall time passes;
        the last Health either way."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                h = self.health()
                left = deadline - time.monotonic()
                if pred(h) or left <= 0:
                    return h
                self._cond.wait(min(left, 0.1))

    def close(self) -> None:
        self._closed = True
        with contextlib.suppress(OSError):
            self._sock.close()
        self._thread.join(timeout=1.0)
