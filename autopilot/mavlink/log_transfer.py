"""Onboard log download (LOG_REQUEST_LIST / LOG_ENTRY / LOG_REQUEST_DATA / LOG_DATA /
LOG_REQUEST_END / LOG_ERASE), sans I/O, as PX4's mavlink_log_handler answers it.

The files come from a :class:`LogStore` the composition root provides, so the protocol is
testable without files. LOG_REQUEST_LIST takes a snapshot: the sizes listed then are the
sizes served until the next list, so a file still being written (the run's .tlog, which
only grows) downloads as its first ``size`` bytes at listing time. LOG_DATA is streamed in
90-byte chunks, at most ``max_per_call`` messages per :meth:`LogTransfer.due` and within a
byte rate on wall time, so telemetry on the same link is never starved. A new
LOG_REQUEST_DATA replaces the one in progress (how clients re-request lost chunks); a bad
id or an offset at or past the end gets one LOG_DATA with count 0, as PX4 sends.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import MAVLinkMessage

LOG_DATA_LEN = 90
"""Bytes of log in one LOG_DATA (the message's data field)."""

DEFAULT_MAX_PER_CALL = 16
"""LOG_DATA messages per outgoing call at most (one datagram stays small)."""

DEFAULT_RATE_BYTES_S = 200_000.0
"""Log bytes per wall second at most (~2200 LOG_DATA/s; PX4 paces by link bandwidth)."""

_BURST_S = 0.05
"""Wall time of budget the rate limiter may bank while idle."""

LOG_TYPES = frozenset({"LOG_REQUEST_LIST", "LOG_REQUEST_DATA", "LOG_REQUEST_END", "LOG_ERASE"})


@dataclass(frozen=True)
class LogFileInfo:
    """One log as listed: ``size_bytes`` at listing time, ``time_utc_s`` its last change."""

    name: str
    size_bytes: int
    time_utc_s: int


class LogStore(Protocol):
    """The vehicle's log files (file access lives with the composition root)."""

    def list_logs(self) -> list[LogFileInfo]:
        """The logs to serve now, in id order (flushes what is buffered first)."""
        ...

    def read(self, name: str, offset: int, count: int) -> bytes:
        """Up to ``count`` bytes of log ``name`` from ``offset`` (fewer at its end)."""
        ...

    def erase(self) -> None:
        """LOG_ERASE: stop serving every log."""
        ...


class EmptyLogStore:
    """No logs (a run without --log-dir): LOG_REQUEST_LIST answers num_logs 0."""

    def list_logs(self) -> list[LogFileInfo]:
        return []

    def read(self, name: str, offset: int, count: int) -> bytes:
        return b""

    def erase(self) -> None:
        return None


@dataclass
class _Transfer:
    log_id: int
    next_ofs: int
    end_ofs: int


class LogTransfer:
    """Log protocol state of one link: ``handle`` a request, ``due`` the replies now."""

    def __init__(
        self,
        store: LogStore | None = None,
        max_per_call: int = DEFAULT_MAX_PER_CALL,
        rate_bytes_s: float = DEFAULT_RATE_BYTES_S,
    ) -> None:
        self._store: LogStore = store if store is not None else EmptyLogStore()
        self._max_per_call = max_per_call
        self._rate_bytes_s = rate_bytes_s
        self._snapshot: list[LogFileInfo] | None = None
        self._entries: list[MAVLinkMessage] = []
        self._transfer: _Transfer | None = None
        self._budget_bytes = 0.0
        self._last_wall_us: int | None = None
        self.data_sent = 0
        """LOG_DATA messages sent so far (for tests and diagnostics)."""

    def set_store(self, store: LogStore | None) -> None:
        """Serve ``store`` from now on (None: no logs); forgets the last listing."""
        self._store = store if store is not None else EmptyLogStore()
        self._snapshot = None
        self._transfer = None
        self._entries = []

    @property
    def pending(self) -> bool:
        """Replies are waiting: ``due`` should be called at once."""
        return bool(self._entries) or self._transfer is not None

    # ---- input ---------------------------------------------------------------------------

    def handle(self, msg: MAVLinkMessage) -> None:
        t = msg.get_type()
        if t == "LOG_REQUEST_LIST":
            self._list(msg.start, msg.end)
        elif t == "LOG_REQUEST_DATA":
            self._request_data(msg.id, msg.ofs, msg.count)
        elif t == "LOG_REQUEST_END":
            self._transfer = None
        elif t == "LOG_ERASE":
            self._transfer = None
            self._entries = []
            self._store.erase()
            self._snapshot = None

    def _logs(self) -> list[LogFileInfo]:
        if self._snapshot is None:
            self._snapshot = self._store.list_logs()
        return self._snapshot

    def _list(self, start: int, end: int) -> None:
        self._snapshot = self._store.list_logs()  # a fresh snapshot for every listing
        logs = self._snapshot
        n = len(logs)
        if n == 0:
            self._entries = [mavlink2.MAVLink_log_entry_message(0, 0, 0, 0, 0)]
            return
        last = n - 1
        self._entries = [
            mavlink2.MAVLink_log_entry_message(i, n, last, logs[i].time_utc_s, logs[i].size_bytes)
            for i in range(max(start, 0), min(end, last) + 1)
        ]

    def _request_data(self, log_id: int, ofs: int, count: int) -> None:
        logs = self._logs()
        if log_id >= len(logs) or ofs >= logs[log_id].size_bytes or count == 0:
            self._transfer = _Transfer(log_id, ofs, ofs)  # one empty LOG_DATA
            return
        end = min(logs[log_id].size_bytes, ofs + count)
        self._transfer = _Transfer(log_id, ofs, end)

    # ---- output --------------------------------------------------------------------------

    def due(self, wall_us: int) -> list[MAVLinkMessage]:
        """LOG_ENTRY and LOG_DATA to send now, within the per-call and rate budgets."""
        self._refill(wall_us)
        out: list[MAVLinkMessage] = []
        while self._entries and len(out) < self._max_per_call:
            out.append(self._entries.pop(0))
        tr = self._transfer
        if tr is None or len(out) >= self._max_per_call:
            return out
        if tr.next_ofs >= tr.end_ofs:  # bad request or past the end: count 0, done
            out.append(mavlink2.MAVLink_log_data_message(tr.log_id, tr.next_ofs, 0, [0] * 90))
            self._transfer = None
            self.data_sent += 1
            return out
        n_msgs = min(
            self._max_per_call - len(out),
            int(self._budget_bytes // LOG_DATA_LEN),
            -(-(tr.end_ofs - tr.next_ofs) // LOG_DATA_LEN),
        )
        if n_msgs <= 0:
            return out
        want = min(n_msgs * LOG_DATA_LEN, tr.end_ofs - tr.next_ofs)
        name = self._logs()[tr.log_id].name
        block = self._store.read(name, tr.next_ofs, want)
        if not block:  # the file shrank or went away: end the transfer as PX4 does
            out.append(mavlink2.MAVLink_log_data_message(tr.log_id, tr.next_ofs, 0, [0] * 90))
            self._transfer = None
            self.data_sent += 1
            return out
        for i in range(0, len(block), LOG_DATA_LEN):
            piece = block[i : i + LOG_DATA_LEN]
            data = list(piece) + [0] * (LOG_DATA_LEN - len(piece))
            out.append(
                mavlink2.MAVLink_log_data_message(tr.log_id, tr.next_ofs + i, len(piece), data)
            )
        self.data_sent += -(-len(block) // LOG_DATA_LEN)
        self._budget_bytes -= len(block)
        tr.next_ofs += len(block)
        if tr.next_ofs >= tr.end_ofs:
            self._transfer = None
        return out

    def _refill(self, wall_us: int) -> None:
        last = self._last_wall_us
        self._last_wall_us = wall_us
        cap = max(self._rate_bytes_s * _BURST_S, float(self._max_per_call * LOG_DATA_LEN))
        if last is None:
            self._budget_bytes = cap
            return
        dt_s = max(0, wall_us - last) / 1e6
        self._budget_bytes = min(cap, self._budget_bytes + dt_s * self._rate_bytes_s)
