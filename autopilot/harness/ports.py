"""UDP ports for test vehicles that never collide, also across pytest-xdist workers.

Only one port per vehicle must be known before anything binds it: the one the user's
client listens on (``udpin``), to which the vehicle's API link sends. Every other port is
bound to 0 and read back (the vehicle's own local ports, the harness's monitor socket), so
the kernel makes those unique. For the client port the design is:

- the range is below Linux's ephemeral range (``ip_local_port_range``, 32768-60999 by
  default), so no socket bound to port 0 anywhere on the machine is ever given one of ours;
- a port is *reserved* by holding an exclusive ``flock`` on ``<tmp>/hexsitl-ports-<uid>/<port>``:
  every harness user on the machine (other xdist workers, other pytest sessions) skips a
  locked port, and the kernel drops the lock when the holder dies, so nothing goes stale;
- a bind probe skips ports some other program already holds;
- each xdist worker starts its search in its own block (``PYTEST_XDIST_WORKER`` = gwN), so
  workers rarely even contend for the same lock.

What remains is a program outside the harness binding a fixed port in our range after the
probe: nobody can exclude that, and it is why the range avoids well-known ports (PX4's
14540.., 14550, 18570..).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import tempfile
from pathlib import Path

__all__ = ["PORT_RANGE", "PortReservation", "claim_udp_port", "reserve_udp_port"]

PORT_RANGE = (20000, 32000)
"""[first, last) of the client ports the harness hands out."""
WORKER_BLOCK = 400
"""Ports per xdist worker's starting block (30 workers before blocks wrap)."""
_held: list[PortReservation] = []  # claim_udp_port's, until the process exits


def _ephemeral_range() -> tuple[int, int]:
    try:
        lo, hi = Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()
        return int(lo), int(hi)
    except (OSError, ValueError):
        return 32768, 60999


def _worker_index() -> int:
    w = os.environ.get("PYTEST_XDIST_WORKER", "")
    return int(w[2:]) if w.startswith("gw") and w[2:].isdigit() else 0


def _lock_dir() -> Path:
    """Per user: a directory another user created could not take our lock files (other
    users' vehicles are still skipped by the bind probe)."""
    d = Path(tempfile.gettempdir()) / f"hexsitl-ports-{os.getuid()}"
    d.mkdir(mode=0o700, exist_ok=True)
    return d


class PortReservation:
    """A UDP port held for this process until :meth:`release` (or the process's end)."""

    __slots__ = ("_fd", "port")

    def __init__(self, port: int, fd: int) -> None:
        self.port = port
        self._fd: int | None = fd

    def release(self) -> None:
        """Let other harness users take the port again (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self) -> PortReservation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __repr__(self) -> str:
        return f"PortReservation({self.port}, held={self._fd is not None})"


def _try(port: int, host: str, lock_dir: Path) -> PortReservation | None:
    fd = os.open(lock_dir / str(port), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            os.close(fd)
            return None
    return PortReservation(port, fd)


def reserve_udp_port(host: str = "127.0.0.1") -> PortReservation:
    """A free UDP port on ``host`` that no other harness user will be given while held."""
    first, last = PORT_RANGE
    eph_lo, eph_hi = _ephemeral_range()
    span = last - first
    start = (_worker_index() * WORKER_BLOCK + os.getpid() % WORKER_BLOCK) % span
    lock_dir = _lock_dir()
    for i in range(span):
        port = first + (start + i) % span
        if eph_lo <= port <= eph_hi:
            continue
        r = _try(port, host, lock_dir)
        if r is not None:
            return r
    raise OSError(f"no free UDP port in {first}..{last - 1} on {host}")


def claim_udp_port(host: str = "127.0.0.1") -> int:
    """:func:`reserve_udp_port` held until this process exits, for a port handed to code
    the harness does not manage (a client the test starts itself)."""
    r = reserve_udp_port(host)
    _held.append(r)
    return r.port


def release_all_claims() -> None:
    """Drop every :func:`claim_udp_port` reservation (tests of this module)."""
    while _held:
        with contextlib.suppress(OSError):
            _held.pop().release()
