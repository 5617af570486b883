"""gcs_scripts/cooperative_survey.py as a user runs it, against ``hexsitl run --vehicles 2``
at ``--speedup max``: each vehicle flies its own strip of the area, at the same time.

A small variant (40 m x 40 m at 20 m near home, on the open field) keeps it to ~20 s of
wall time; the merge of fire reports is tested on its own in
tests/unit/test_cooperative_survey.py, and the full survey is ``hexsitl bench fleet``.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.integration.test_fleet import _two_free_ports
from tests.integration.vehicle_process import start_vehicle

pytestmark = pytest.mark.integration
ROOT = Path(__file__).resolve().parents[2]
AREA = "20,-20;20,20;60,20;60,-20"
"""n 20..60 m, e -20..20 m about vehicle 1's home: strips e -20..0 (vehicle 1), 0..20 (2)."""


@pytest.mark.timeout(90)
def test_two_vehicles_fly_their_own_strips_at_once(tmp_path: Path) -> None:
    port = _two_free_ports()
    logs = tmp_path / "logs"
    # 10x, not max: the client starts the two vehicles a fraction of a wall second apart,
    # which at max speed is tens of sim seconds; at 10x "at once" means within ~10 sim s
    vp = start_vehicle(
        tmp_path, client_port=port, log_dir=logs, speedup="10",
        extra=("--vehicles", "2", "--exit-on-land"),
    )  # fmt: skip
    t0 = time.monotonic()
    try:
        done = subprocess.run(
            [sys.executable, "-m", "gcs_scripts.cooperative_survey", "--vehicles", "2",
             "--urls", f"udpin://0.0.0.0:{port},udpin://0.0.0.0:{port + 1}",
             "--area", AREA, "--alt", "20", "--speed", "5"],
            cwd=ROOT, capture_output=True, text=True, timeout=75, check=False,
        )  # fmt: skip
        wall_s = time.monotonic() - t0
        report = f"stdout:\n{done.stdout}\nstderr:\n{done.stderr}\nvehicle:\n{vp.console()}"
        assert done.returncode == 0, report
        assert "vehicle 1: flown" in done.stdout and "vehicle 2: flown" in done.stdout, report
        assert "merged: 0 reports from 2 vehicles -> 0 fires" in done.stdout, report  # no fire
        assert "[1] strip n 20..60 m, e -20..0 m" in done.stdout, report
        assert "[2] strip n 20..60 m, e 0..20 m" in done.stdout, report
        assert vp.wait_exit(15.0) == 0, report  # --exit-on-land: both landed and disarmed
    finally:
        vp.stop()
    # each vehicle flew over its own strip: along the survey lines (above 15 m) its east
    # positions stay in its half (the swath at 20 m is 16.6 m: two lines per strip)
    flew: dict[int, tuple[float, float, float]] = {}
    for k in (1, 2):
        log = np.load(logs / f"vehicle{k}" / "flight_log.npz")
        names = [str(c) for c in log["columns"]]
        arr = log["data"]
        col = {c: arr[:, i] for i, c in enumerate(names)}
        high = (-col["d_m"] > 15.0) & (col["n_m"] > 25.0) & (col["n_m"] < 55.0)
        assert high.any()
        e = col["e_m"][high]
        flew[k] = (float(e.min()), float(e.max()), float(col["time_s"][high].min()))
    assert flew[1][0] >= -20.0 and flew[1][1] <= 1.0, flew
    assert flew[2][0] >= -1.0 and flew[2][1] <= 20.0, flew
    assert abs(flew[1][2] - flew[2][2]) < 20.0, flew  # at once: over their strips together
    print(f"cooperative survey: {wall_s:.1f} s wall, strips flown {flew}")
