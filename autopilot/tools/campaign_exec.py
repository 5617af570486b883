"""``hexsitl campaign``'s workers: the runs still to do, flown on a local process pool
(default), as Ray tasks (``--ray``), or in this process (``--workers 0``), with a progress
line on stderr.

No scheduling of our own: the pool's ``as_completed`` or Ray's ``wait`` hand back each row
as it finishes, and the driver writes it (runs/<id>/row.json) at once, so an interrupted
campaign resumes where it stopped.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TextIO

from autopilot.lib.config_error import ConfigError
from autopilot.tools.campaign_run import failed_row, fly_run, read_row, write_row
from autopilot.tools.campaign_spec import RunSpec

Row = dict[str, Any]
LOCAL_RAY = "local"
"""``--ray`` with no address: start a local Ray instance of ``--workers`` CPUs."""


def split_done(runs: Sequence[RunSpec]) -> tuple[dict[str, Row], list[RunSpec]]:
    """(rows of the runs already finished, by run id; the runs still to fly)."""
    done: dict[str, Row] = {}
    todo: list[RunSpec] = []
    for r in runs:
        row = read_row(r.run_dir)
        if row is not None and row.get("run_id") == r.run_id:
            done[r.run_id] = row
        else:
            todo.append(r)
    return done, todo


class Progress:
    """One stderr line, rewritten in place: done / total, failures, elapsed, ETA."""

    def __init__(
        self,
        total: int,
        skipped: int,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = total
        self.skipped = skipped
        self.done = 0
        self.failed = 0
        self._stream = stream if stream is not None else sys.stderr
        self._clock = clock
        self._t0 = clock()

    def line(self) -> str:
        elapsed = self._clock() - self._t0
        todo = self.total - self.skipped
        eta = elapsed / self.done * (todo - self.done) if self.done else float("nan")
        return (
            f"campaign: {self.skipped + self.done}/{self.total} runs "
            f"({self.skipped} skipped, {self.failed} failed), {elapsed:.0f} s elapsed, "
            f"ETA {eta:.0f} s"
        )

    def update(self, row: Row) -> None:
        self.done += 1
        self.failed += row.get("status") != "ok"
        self._stream.write("\r" + self.line())
        self._stream.flush()

    def close(self) -> None:
        self._stream.write("\r" + self.line() + "\n")
        self._stream.flush()


def _record(run: RunSpec, row: Row, on_row: Callable[[Row], None], persist: bool = True) -> None:
    """Hand the row on; write it (a finished run) unless its worker died: a rerun flies
    such a run again (the failure was the process's, not necessarily the run's)."""
    if persist:
        write_row(run.run_dir, row)
    on_row(row)


def run_serial(runs: Iterable[RunSpec], on_row: Callable[[Row], None]) -> None:
    """Every run in this process, in order (tests, debugging: a breakpoint works)."""
    for r in runs:
        _record(r, fly_run(r), on_row)


def run_pool(runs: Sequence[RunSpec], workers: int, on_row: Callable[[Row], None]) -> None:
    """The runs on ``workers`` local processes. A worker process that dies breaks the pool:
    the runs not finished then get failed rows that are not written (a rerun flies them)."""
    from concurrent.futures import ProcessPoolExecutor, as_completed

    if not runs:
        return
    with ProcessPoolExecutor(max_workers=min(workers, len(runs))) as pool:
        futures = {pool.submit(fly_run, r): r for r in runs}
        for fut in as_completed(futures):
            r = futures[fut]
            try:
                row = fut.result()
            except Exception as exc:  # the process died: a failed row, not persisted
                _record(r, failed_row(r, f"worker: {type(exc).__name__}: {exc}"), on_row, False)
                continue
            _record(r, row, on_row)


def import_ray() -> Any:
    """Ray, imported on demand; missing, one line naming the package to install."""
    try:
        import ray
    except ImportError:
        raise ConfigError(
            "--ray: needs the 'ray' package, which is not installed "
            "(pip install 'hexsitl[ray]' or pip install ray)"
        ) from None
    return ray


def run_ray(
    runs: Sequence[RunSpec], address: str, workers: int, on_row: Callable[[Row], None]
) -> None:
    """The runs as Ray tasks (one CPU each) on the cluster at ``address``, or on a local
    instance of ``workers`` CPUs (``address == "local"``); Ray schedules them."""
    ray = import_ray()
    if not runs:
        return
    started = False
    if not ray.is_initialized():
        if address == LOCAL_RAY:
            ray.init(
                num_cpus=workers,
                include_dashboard=False,
                log_to_driver=False,
                logging_level="ERROR",
            )
        else:
            ray.init(address=address, log_to_driver=False, logging_level="ERROR")
        started = True
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(fly_run)
        pending = {task.remote(r): r for r in runs}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                r = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except Exception as exc:  # the task's process died: not persisted
                    _record(r, failed_row(r, f"ray: {type(exc).__name__}: {exc}"), on_row, False)
                    continue
                _record(r, row, on_row)
    finally:
        if started:
            ray.shutdown()


def execute(
    runs: Sequence[RunSpec],
    *,
    workers: int,
    ray_address: str | None,
    progress: Progress | None = None,
) -> dict[str, Row]:
    """Fly ``runs`` (already filtered to those not done) and return their rows by id."""
    rows: dict[str, Row] = {}

    def on_row(row: Row) -> None:
        rows[row["run_id"]] = row
        if progress is not None:
            progress.update(row)

    if ray_address is not None:
        run_ray(runs, ray_address, max(workers, 1), on_row)
    elif workers == 0:
        run_serial(runs, on_row)
    else:
        run_pool(runs, workers, on_row)
    return rows


def ordered_rows(runs: Sequence[RunSpec], rows: dict[str, Row]) -> list[Row]:
    """The rows in matrix order (the table's order is the spec's, not the finishing one)."""
    return [rows[r.run_id] for r in runs if r.run_id in rows]
