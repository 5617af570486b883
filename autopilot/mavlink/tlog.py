"""Telemetry log in the standard .tlog format: each frame after an 8-byte big-endian
unix-µs timestamp, as QGC and MAVProxy write it, so pymavlink, mavlogdump and QGC replay it.
"""

from __future__ import annotations

import struct
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Buffered .tlog writer; the caller passes the timestamp (no clock reads here) and
    calls :meth:`flush` on its own clock (the runner: every half wall second, so a kill -9 loses
    at most that much)."""

    def __init__(self, path: str | Path, buffer_bytes: int = 1 << 16) -> None:
        self.path = Path(path)
        self._f: BinaryIO | None = open(self.path, "wb", buffering=buffer_bytes)  # noqa: SIM115
        self.frames = 0

    def write(self, unix_us: int, frame: bytes) -> None:
        """Append one MAVLink frame stamped ``unix_us`` (µs since 1970)."""
        if self._f is None:
            raise ValueError("tlog is closed")
        self._f.write(_STAMP.pack(unix_us) + frame)  # one buffered write per frame
        self.frames += 1

    def flush(self) -> None:
        if self._f is not None:
            self._f.flush()

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
