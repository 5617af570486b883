"""The run's log files as the log protocol serves them (the file I/O behind LogStore).

With ``--log-dir`` the vehicle serves ``flight.tlog`` (the runner flushes it every wall
second; the streamed flight log and CSVs beside it are not served). Listing flushes the
.tlog writer first, so the size listed is all the file holds then; the file only grows, so
its first ``size`` bytes stay what was listed. LOG_ERASE hides the logs for the rest of the
run: the files stay on disk, they are the run's output that ``--log-dir`` asked for.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from autopilot.mavlink.log_transfer import LogFileInfo


class DirectoryLogStore:
    """Serves the given files (those that exist), ids in the given order."""

    def __init__(self, paths: Sequence[Path], flush: Callable[[], None] | None = None) -> None:
        self._paths = {p.name: p for p in paths}
        self._flush = flush
        self._erased = False

    def list_logs(self) -> list[LogFileInfo]:
        if self._erased:
            return []
        if self._flush is not None:
            self._flush()
        out: list[LogFileInfo] = []
        for name, path in self._paths.items():
            try:
                st = path.stat()
            except OSError:
                continue
            out.append(LogFileInfo(name, st.st_size, int(st.st_mtime)))
        return out

    def read(self, name: str, offset: int, count: int) -> bytes:
        path = self._paths.get(name)
        if path is None or self._erased:
            return b""
        try:
            with path.open("rb") as f:
                f.seek(offset)
                return f.read(count)
        except OSError:
            return b""

    def erase(self) -> None:
        self._erased = True
