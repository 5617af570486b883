"""`hexsitl run --log-dir` writes a PX4 ULog that pyulog opens: after a clean stop over the
whole run, and after kill -9 up to the last wall-second flush."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
from pyulog import ULog

from tests.integration.vehicle_process import start_vehicle

pytestmark = pytest.mark.integration

TOPICS = ("vehicle_local_position", "vehicle_attitude", "vehicle_status", "sensor_gps")


def test_clean_run_writes_a_ulog_over_the_whole_run(tmp_path: Path) -> None:
    log_dir = tmp_path / "logs"
    vp = start_vehicle(tmp_path, log_dir=log_dir, speedup="max", extra=("--exit-after", "20"))
    assert vp.wait_exit(60.0) == 0, vp.console()
    log = ULog(str(log_dir / "flight.ulg"))
    for name in TOPICS:
        t_s = log.get_dataset(name).data["timestamp"] / 1e6
        assert t_s[0] < 0.5 and t_s[-1] > 19.0, name
    assert log.initial_parameters["MAV_SYS_ID"] == 1


def test_ulog_survives_kill_9(tmp_path: Path) -> None:
    """Killed without warning at 20x: the ULog holds the flight up to about the last flush
    (once a wall second, i.e. at most ~20 sim s before the kill plus the OS buffer)."""
    log_dir = tmp_path / "logs"
    vp = start_vehicle(tmp_path, log_dir=log_dir, speedup="20")
    time.sleep(4.0)
    vp.proc.send_signal(signal.SIGKILL)
    vp.proc.wait(10.0)
    log = ULog(str(log_dir / "flight.ulg"))
    t_s = log.get_dataset("vehicle_local_position").data["timestamp"] / 1e6
    # 4 wall s at 20x is ~80 sim s flown (less start-up); at most one wall second is lost
    assert t_s[-1] > 40.0
