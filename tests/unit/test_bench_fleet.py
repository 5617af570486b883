"""hexsitl bench fleet's pieces that need no flight: the strips, the coverage clock, the
arguments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import box

from autopilot.lib.config_error import ConfigError
from autopilot.sitl.flight_log import COLUMNS
from autopilot.tools import bench_fleet as bf


def test_strips_split_the_half_square_km_evenly() -> None:
    # 750 m x 660 m = 0.495 km^2; 4 strips of 165 m along east, west first
    s = bf.strips(4)
    assert s[0] == (100.0, -420.0, 850.0, -255.0)
    assert s[-1] == (100.0, 75.0, 850.0, 240.0)
    assert sum((n1 - n0) * (e1 - e0) for n0, e0, n1, e1 in s) == pytest.approx(495_000.0)
    assert bf.survey_area().area == pytest.approx(495_000.0)


def _line_log(t_end_s: float = 10.0) -> dict[str, np.ndarray]:
    """A vehicle at 80 m flying north along e = 0 at 10 m/s, logged at 50 Hz."""
    t = np.arange(0, round(t_end_s * 50) + 1) / 50.0
    cols = dict.fromkeys(COLUMNS)
    log = {c: np.zeros_like(t) for c in cols}
    log.update(time_s=t, n_m=10.0 * t, d_m=np.full_like(t, -80.0), armed=np.ones_like(t))
    return log


def test_full_coverage_is_the_first_frame_that_completes_the_area() -> None:
    # nadir from 80 m, heading north: the footprint reaches 80 tan(35 deg / 2) = 25.2 m
    # ahead (the 35 deg vertical field of view lies along the track). The area n 40..60
    # is complete once n + 25.2 >= 60, n >= 34.8 m, t >= 3.48 s; frames come every 0.5 s
    # from the first airborne row: the frame at t = 3.5 s.
    area = box(40.0, -5.0, 60.0, 5.0)
    t = bf.coverage_time_s([_line_log()], area, 0.99)
    assert t == pytest.approx(3.5, abs=1e-9)
    # two vehicles: the second one's log adds nothing here but must not delay it
    assert bf.coverage_time_s([_line_log(), _line_log(2.0)], area, 0.99) == pytest.approx(3.5)


def test_an_area_never_covered_has_no_time() -> None:
    assert math.isnan(bf.coverage_time_s([_line_log()], box(500.0, 500.0, 510.0, 510.0), 0.99))


@pytest.mark.parametrize(("text", "sizes"), [("1,2,4", [1, 2, 4]), ("", []), ("3", [3])])
def test_coverage_sizes(text: str, sizes: list[int]) -> None:
    assert bf._sizes(text) == sizes


@pytest.mark.parametrize("text", ["a", "0", "1,17"])
def test_bad_coverage_sizes_name_the_flag(text: str) -> None:
    with pytest.raises(ConfigError, match="--coverage"):
        bf._sizes(text)


def test_the_stopped_line_of_a_fleet_and_of_a_lone_vehicle_parse() -> None:
    fleet = "hexsitl: fleet of 10 stopped (exit after 60 s) after 60.0 s sim in 28.3 s wall (2.1x)"
    lone = "hexsitl: stopped (exit after 5 s) after 5.0 s sim in 0.5 s wall (10.3x)"
    for line, sim, wall in ((fleet, 60.0, 28.3), (lone, 5.0, 0.5)):
        m = bf.STOPPED_LINE.search(line)
        assert m is not None
        assert (float(m[2]), float(m[3])) == (sim, wall)
