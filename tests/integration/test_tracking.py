"""Tracking figures from the flight log of a headless 10-waypoint survey with RTL.

The vehicle flies the plan on its own (``--auto-start``, ``--exit-on-land``, lockstep
``--speedup max``, calm air) and the test reads the truth track (n_m, e_m) from
flight_log.npz. It flies on ground truth (``SYS_EST_TRUTH 1``, like ArduPilot's
AHRS_EKF_TYPE=10) so the figures measure the controller and the mission executor; with
the EKF the truth track also carries the receiver's ~1 m GNSS error (issue 3 measures that
separately). The survey has 40 m legs: the shared ten_waypoints.plan circuit has
9.9 m legs, too short to leave anything once 10 m around each corner is excluded.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from autopilot.sitl.flight_log import load_flight_log
from tests.integration.missions import survey_waypoints, write_plan
from tests.integration.vehicle_process import VehicleProcess

pytestmark = pytest.mark.integration

ACCEPTANCE_M = 2.0
CORNER_EXCLUSION_M = 10.0
CRUISE_M_S = 5.0
SURVEY_ALT_M = 20.0


@pytest.fixture(scope="module")
def survey_flight(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Fly the survey once for all tracking tests; return the log and the waypoints."""
    from tests.integration.vehicle_process import start_vehicle

    d = tmp_path_factory.mktemp("survey")
    wps = survey_waypoints(SURVEY_ALT_M)
    plan = write_plan(d / "survey.plan", wps, acceptance_m=ACCEPTANCE_M, rtl=True)
    params = d / "rtl.params"
    # return at survey height (no 60 m climb); fly on truth: controller figures, not GNSS
    params.write_text("RTL_RETURN_ALT 20\nSYS_EST_TRUTH 1\n")
    log_dir = d / "log"
    v: VehicleProcess = start_vehicle(
        d, log_dir=log_dir, speedup="max",
        extra=("--mission", str(plan), "--auto-start", "--exit-on-land",
               "--params", str(params), "--exit-after", "600"),
    )  # fmt: skip
    rc = v.wait_exit(timeout_s=150.0)
    assert rc == 0, v.console()
    console = v.console()
    assert "landed and disarmed" in console, console
    log = load_flight_log(log_dir / "flight_log.npz")
    return {"log": log, "wps": [w.ne_m for w in wps], "console": console}


def _leg_frame(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float, float]:
    """Unit direction (un, ue) and length of the leg a -> b."""
    dn, de = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dn, de)
    return dn / length, de / length, length


@pytest.mark.timeout(180)
def test_every_waypoint_reached_within_acceptance_radius(survey_flight: dict[str, Any]) -> None:
    log, wps = survey_flight["log"], survey_flight["wps"]
    n, e, alt = log["n_m"], log["e_m"], -log["d_m"]
    misses: dict[int, float] = {}
    alt_at_closest: dict[int, float] = {}
    for k, (wn, we) in enumerate(wps):
        dist = np.hypot(n - wn, e - we)  # horizontal, as PX4's NAV_ACC_RAD
        i = int(np.argmin(dist))
        misses[k] = round(float(dist[i]), 2)
        alt_at_closest[k] = round(float(alt[i]), 2)
    print(f"closest approach per waypoint (m): {misses}; altitude there: {alt_at_closest}")
    assert all(m <= ACCEPTANCE_M for m in misses.values()), misses
    assert all(abs(a - SURVEY_ALT_M) < 1.0 for a in alt_at_closest.values()), alt_at_closest


@pytest.mark.timeout(180)
def test_cross_track_error_below_1_m_on_straight_legs(survey_flight: dict[str, Any]) -> None:
    """Perpendicular distance of the truth track to each 40 m leg, 10 m from the corners,
    while the vehicle flies that leg (mission_seq = index of the leg's end waypoint)."""
    log, wps = survey_flight["log"], survey_flight["wps"]
    n, e, seq = log["n_m"], log["e_m"], log["mission_seq"]
    speed = np.hypot(log["vn_m_s"], log["ve_m_s"])
    worst: dict[int, float] = {}
    speeds: dict[int, float] = {}
    for k in range(1, len(wps)):
        a, b = wps[k - 1], wps[k]
        un, ue, length = _leg_frame(a, b)
        if length < 3 * CORNER_EXCLUSION_M:
            continue  # the 15 m steps between legs
        along = (n - a[0]) * un + (e - a[1]) * ue
        cross = -(n - a[0]) * ue + (e - a[1]) * un
        sel = (seq == k) & (along > CORNER_EXCLUSION_M) & (along < length - CORNER_EXCLUSION_M)
        # 20 m of leg at 5 m/s logged at 50 Hz: ~200 rows.
        assert np.count_nonzero(sel) > 50, f"leg {k - 1}->{k}: {np.count_nonzero(sel)} rows"
        worst[k] = round(float(np.max(np.abs(cross[sel]))), 3)
        speeds[k] = round(float(np.median(speed[sel])), 2)
    print(f"max cross-track per leg (m): {worst}; median ground speed (m/s): {speeds}")
    assert len(worst) == 5
    assert all(v == pytest.approx(CRUISE_M_S, abs=1.0) for v in speeds.values()), speeds
    assert all(v < 1.0 for v in worst.values()), worst


@pytest.mark.timeout(180)
def test_lands_within_1_m_of_home_after_rtl(survey_flight: dict[str, Any]) -> None:
    log = survey_flight["log"]
    n, e = float(log["n_m"][-1]), float(log["e_m"][-1])
    err = math.hypot(n, e)
    print(f"landing error {err:.2f} m from home; flight {log['time_s'][-1]:.1f} s sim")
    assert err < 1.0
    assert log["on_ground"][-1] == 1.0
    assert log["armed"][-1] == 0.0
    assert float(np.max(-log["d_m"])) == pytest.approx(
        SURVEY_ALT_M, abs=1.5
    )  # flew at survey height
