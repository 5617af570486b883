"""Issue 3's flown GNSS and wind figures, in-process (autopilot.tools.gnss_figures; the tables in
docs/gnss_model.md and docs/estimator_and_wind.md come from the same functions).

The vehicle flies on the EKF (SYS_EST_TRUTH 0) over the default scenario's receiver:
the same 360 m leg at 5 m/s in open sky and along the street canyon, and the standard
survey in 8 m/s of wind with moderate Dryden turbulence. Seeds 1-3 here (the docs list
1-5); the bounds are what holds for every one of seeds 1-5, with margin.
"""

from __future__ import annotations

import statistics

import pytest

from autopilot.tools.gnss_figures import (
    LegRun,
    SurveyRun,
    fly_leg,
    fly_wind_survey,
)

pytestmark = pytest.mark.integration

SEEDS = (1, 2, 3)
FLYABLE_STREET_ALT_M = 18.0
"""Above the 20 m east block, below the 24 m west block: 6-7 satellites, fixes every seed."""
LOW_STREET_ALT_M = 12.0
"""Inside the canyon: 5 satellites or fewer, below EKF2_REQ_NSATS = 6."""


@pytest.fixture(scope="module")
def legs() -> dict[tuple[str, int], LegRun]:
    runs = {("open", s): fly_leg("open", s, alt_m=FLYABLE_STREET_ALT_M) for s in SEEDS}
    runs |= {("street", s): fly_leg("street", s, alt_m=FLYABLE_STREET_ALT_M) for s in SEEDS}
    return runs


@pytest.mark.timeout(120)
def test_open_sky_leg_is_tracked_within_the_issues_figure(
    legs: dict[tuple[str, int], LegRun],
) -> None:
    for s in SEEDS:
        r = legs["open", s]
        st = r.stats
        assert st is not None and r.completed and r.modes == ("Mission",), r
        print(f"open seed {s}: {st}")
        assert st.speed_median_m_s == pytest.approx(5.0, abs=0.2)
        assert st.sats_min >= 7 and st.hdop_median < 1.2  # the open-sky receiver
        # truth against the leg: RMS < 1 m and max < 1.5 m (issue 3) for seeds 1-5
        assert st.cross_rms_m < 1.0
        assert st.cross_max_m < 1.5
        assert st.est_err_rms_m < 1.0  # the estimate's own error (max 1.52 m for seed 4)


@pytest.mark.timeout(120)
def test_street_canyon_at_18_m_is_flown_but_worse_than_open_sky(
    legs: dict[tuple[str, int], LegRun],
) -> None:
    for s in SEEDS:
        o, r = legs["open", s].stats, legs["street", s]
        st = r.stats
        assert o is not None and st is not None and r.completed, r
        print(f"street seed {s}: {st}")
        assert st.sats_min < o.sats_min  # the blocks hide satellites
        assert st.hdop_median > o.hdop_median
        assert st.est_err_rms_m > o.est_err_rms_m  # fewer satellites + multipath
        assert st.est_err_max_m > o.est_err_max_m
    cross = {w: statistics.mean(legs[w, s].stats.cross_rms_m for s in SEEDS)  # type: ignore[union-attr]
             for w in ("open", "street")}  # fmt: skip
    assert cross["street"] > cross["open"], cross


@pytest.mark.timeout(120)
def test_street_canyon_at_12_m_loses_gnss_and_the_failsafe_lands() -> None:
    r = fly_leg("street", 1, alt_m=LOW_STREET_ALT_M)
    print(r)
    assert not r.completed
    # the canyon starts 30 m along the leg; EKF2_NOAID_TOUT (5 s at 5 m/s = 25 m) later
    # the local position is invalid and the GNSS failsafe switches Mission -> Land
    assert 30.0 < r.left_mission_along_m < 90.0, r.left_mission_along_m
    assert r.modes[:2] == ("Mission", "Land"), r.modes
    assert r.stats is not None and r.stats.sats_min <= 5


@pytest.fixture(scope="module")
def windy_survey() -> SurveyRun:
    return fly_wind_survey(2)


@pytest.mark.timeout(120)
def test_survey_legs_in_8_m_s_moderate_turbulence_are_flown_and_tracked(
    windy_survey: SurveyRun,
) -> None:
    r = windy_survey
    print(r)
    # every 240 m leg was flown in AUTO.MISSION (no failsafe before the RTL item)
    assert all(leg is not None for leg in r.legs), r
    for leg in r.legs:
        assert leg is not None
        assert leg.speed_median_m_s == pytest.approx(5.0, abs=0.3)
        assert leg.cross_rms_m < 1.5  # seeds 1-5: <= 1.28 m (calm: <= 1.26 m)
        assert leg.cross_max_m < 2.5  # seeds 1-5: <= 1.85 m


@pytest.mark.timeout(120)
def test_survey_in_8_m_s_moderate_turbulence_completes(windy_survey: SurveyRun) -> None:
    r = windy_survey
    assert r.mission_complete and r.landed_and_disarmed, r
    assert r.landing_error_m < 2.0
