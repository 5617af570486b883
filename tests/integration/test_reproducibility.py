"""Same seed, same plan, no peer: two headless runs log identical flights.

Both runs fly the 10-waypoint circuit on their own (``--auto-start``) in lockstep
(``--speedup max``) for 30 s of sim time, side by side; their flight_log.npz arrays must be
equal element for element (the arrays, not the compressed file bytes).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.integration.missions import TEN_WAYPOINTS_PLAN, ten_waypoints, write_plan
from tests.integration.vehicle_process import start_vehicle

pytestmark = pytest.mark.integration


@pytest.mark.timeout(120)
def test_two_runs_with_the_same_seed_log_identical_arrays(tmp_path: Path) -> None:
    plan = TEN_WAYPOINTS_PLAN
    if not plan.is_file():
        plan = write_plan(tmp_path / "ten.plan", ten_waypoints(), acceptance_m=2.0, rtl=False)
    runs = []
    for name in ("a", "b"):
        runs.append(
            start_vehicle(
                tmp_path / name, log_dir=tmp_path / name / "log", speedup="max", seed=7,
                extra=("--mission", str(plan), "--auto-start", "--exit-after", "30"),
            )
        )  # fmt: skip
    for v in runs:
        assert v.wait_exit(timeout_s=90.0) == 0, v.console()
    arrays = []
    for name in ("a", "b"):
        with np.load(tmp_path / name / "log" / "flight_log.npz") as z:
            arrays.append((z["data"], [str(c) for c in z["columns"]]))
    (a, cols_a), (b, cols_b) = arrays
    assert cols_a == cols_b
    # 30 s at the 50 Hz outer loop: ~1500 rows, and the vehicle really flew.
    assert a.shape == b.shape and a.shape[0] >= 1400, (a.shape, b.shape)
    alt_m = -a[:, cols_a.index("d_m")]
    assert alt_m.max() > 10.0, f"did not fly (max altitude {alt_m.max():.1f} m)"
    diff = np.argwhere(~((a == b) | (np.isnan(a) & np.isnan(b))))  # NaN setpoints match
    assert diff.size == 0, (
        f"{len(diff)} cells differ, first at row {diff[0][0]} column {cols_a[diff[0][1]]}"
    )
    # run.json tells the flight report which world and seed the run used
    meta = json.loads((tmp_path / "a" / "log" / "run.json").read_text())
    assert meta["seed"] == 7 and meta["scenario_path"] is None
    assert meta["scenario_name"] == "open-field"  # the default world (open_field.toml)
    assert meta["sim_time_s"] >= 30.0
