"""Fixtures that run the real vehicle process on ephemeral loopback ports.

``module_vehicle`` is one vehicle shared by a test module (tests using it leave it landed
and disarmed); ``vehicle_factory`` starts fresh ones for tests that need their own logs or
an end condition. Every process is ended by PID at teardown (SIGTERM, SIGKILL after 5 s)
and must have exited cleanly (code 0): a vehicle that crashed during a test fails it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.integration.vehicle_process import VehicleProcess, start_vehicle


def _stop_all(vehicles: list[VehicleProcess]) -> list[str]:
    problems = []
    for vp in vehicles:
        was_running = vp.proc.poll() is None
        rc = vp.stop()
        if rc != 0:
            how = "after SIGTERM" if was_running else "on its own"
            problems.append(f"vehicle pid {vp.pid} exited {how} with {rc}:\n{vp.console()}")
    return problems


@pytest.fixture
def vehicle_factory(tmp_path: Path) -> Iterator[Callable[..., VehicleProcess]]:
    """``factory(**start_vehicle kwargs)`` -> a started vehicle, stopped at teardown."""
    started: list[VehicleProcess] = []

    def factory(**kwargs: Any) -> VehicleProcess:
        kwargs.setdefault("log_dir", tmp_path / f"log{len(started)}")
        vp = start_vehicle(tmp_path, **kwargs)
        started.append(vp)
        return vp

    yield factory
    problems = _stop_all(started)
    if problems:
        pytest.fail("\n".join(problems))


@pytest.fixture(scope="module")
def module_vehicle(tmp_path_factory: pytest.TempPathFactory) -> Iterator[VehicleProcess]:
    """One vehicle for a whole module (API link only, logs in a temp dir)."""
    d = tmp_path_factory.mktemp("vehicle")
    vp = start_vehicle(d, log_dir=d / "log")
    yield vp
    problems = _stop_all([vp])
    if problems:
        pytest.fail("\n".join(problems))
