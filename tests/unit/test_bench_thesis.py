"""autopilot.tools.bench_thesis: the scoring on a hand-built log, the CLI's input checks, and one
short case flown end to end (helix 4.4 for 8 s on ground truth with noiseless sensors, with
the run-up and from a standing start)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.lib.config_error import ConfigError
from autopilot.navigation.trajectory import RunUp, thesis_case
from autopilot.tools.bench_thesis import (
    CaseResult,
    add_arguments,
    fly_case,
    format_table,
    results_json,
    run,
    run_cases,
    thesis_ratio,
    tracking_metrics,
)


def _synthetic() -> tuple[np.ndarray, ...]:
    """Five samples at t = 0..4 s: t = 3, 4 are scored (t >= 3 s), t = 0..2 count only
    for the tilt."""
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    ref = np.zeros((5, 3))
    truth = np.array(
        [
            [9.0, 9.0, 9.0],  # transient: ignored
            [9.0, 9.0, 9.0],
            [9.0, 9.0, 9.0],
            [0.3, -0.4, 0.0],
            [-0.1, 0.0, 0.2],
        ]
    )
    roll = np.radians([30.0, -40.0, 5.0, 1.0, 2.0])
    pitch = np.radians([-10.0, 12.0, 3.0, -20.0, 4.0])
    return t, truth, ref, roll, pitch


def test_metrics_on_a_hand_built_log() -> None:
    t, truth, ref, roll, pitch = _synthetic()
    m = tracking_metrics(t, truth, ref, roll, pitch, (5.0, 5.0, 10.0), transient_s=3.0)
    x, y, z = m.axes
    # x errors 0.3, -0.1: max 0.3 m = 6 % of 5 m; rms sqrt((0.09 + 0.01) / 2) = 0.2236 m = 4.47 %
    assert (x.max_m, x.rms_m) == pytest.approx((0.3, math.sqrt(0.05)))
    assert (x.max_pct, x.rms_pct) == pytest.approx((6.0, 100 * math.sqrt(0.05) / 5))
    # y errors -0.4, 0: max 0.4 m = 8 %; rms sqrt(0.16 / 2) = 0.2828 m
    assert (y.max_m, y.rms_m, y.max_pct) == pytest.approx((0.4, math.sqrt(0.08), 8.0))
    # z errors 0, 0.2: max 0.2 m = 2 % of 10 m; rms sqrt(0.04 / 2) = 0.1414 m = 1.41 %
    assert (z.max_m, z.rms_m, z.max_pct) == pytest.approx((0.2, math.sqrt(0.02), 2.0))
    # tilt over every sample: |roll| 40 at t = 1, |pitch| 20 at t = 3
    assert (m.max_roll_deg, m.max_pitch_deg) == pytest.approx((40.0, 20.0))
    assert m.max_error_pct == pytest.approx(8.0)
    assert not m.meets_target
    # from t = 0 the 9 m transient counts: 9 / 5 = 180 % on x and y, 9 / 10 = 90 % on z
    assert m.from_t0_max_pct == pytest.approx((180.0, 180.0, 90.0))


def test_tilt_window_can_include_a_run_up() -> None:
    t, truth, ref, roll, pitch = _synthetic()
    t = t - 2.0  # samples at t = -2..2 s; scored from t >= 1 s (the last two)
    m = tracking_metrics(t, truth, ref, roll, pitch, (5.0, 5.0, 10.0), 1.0, tilt_from_s=-2.0)
    # every sample counts for the tilt: |roll| 40 at t = -1 s
    assert (m.max_roll_deg, m.max_pitch_deg) == pytest.approx((40.0, 20.0))
    m = tracking_metrics(t, truth, ref, roll, pitch, (5.0, 5.0, 10.0), 1.0)
    # default: from t = 0 only (roll 5, 1, 2; pitch 3, -20, 4)
    assert (m.max_roll_deg, m.max_pitch_deg) == pytest.approx((5.0, 20.0))
    # from t = 0: x errors 9, 0.3, -0.1 -> 9 / 5 = 180 %
    assert m.from_t0_max_pct[0] == pytest.approx(180.0)


def test_metrics_need_samples_after_the_transient() -> None:
    t, truth, ref, roll, pitch = _synthetic()
    with pytest.raises(ValueError, match="transient"):
        tracking_metrics(t, truth, ref, roll, pitch, (5.0, 5.0, 10.0), transient_s=5.0)


def test_ratio_uses_only_the_axes_the_thesis_bounds() -> None:
    t, truth, ref, roll, pitch = _synthetic()
    m = tracking_metrics(t, truth, ref, roll, pitch, (3.0, 3.0, 10.0))
    # case 4.4 bounds x 5 %, y 10 %: x 0.3/3 = 10 % -> 2.0, y 0.4/3 = 13.3 % -> 1.33
    assert thesis_ratio(thesis_case("4.4"), m) == pytest.approx(2.0)
    assert thesis_ratio(thesis_case("4.1"), m) is None  # no % bound stated


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p.parse_args(list(argv))


@pytest.mark.parametrize(
    ("argv", "flag"),
    [
        (("--cases", "4.9"), "--cases"),
        (("--columns", "perfect"), "--columns"),
        (("--param", "MPC_ACC_HOR_MAX"), "--param"),
        (("--param", "NO_SUCH_PARAM=1"), "--param"),
        (("--param", "MPC_ACC_HOR_MAX=99"), "--param"),  # outside [2, 15]
        (("--duration-s", "0"), "--duration-s"),
        (("--transient-s", "40"), "--transient-s"),
        (("--ff-lead-s", "-1"), "--ff-lead-s"),
        (("--run-up-s", "-1"), "--run-up-s"),
    ],
)
def test_bad_input_names_the_flag(argv: tuple[str, ...], flag: str) -> None:
    with pytest.raises(ConfigError, match=f"^{flag}:"):
        run(_args(*argv))


@pytest.fixture(scope="module")
def short_helix() -> list[CaseResult]:
    """Case 4.4 for 8 s, ideal with the 4 s run-up and standing (~35 s of sim, ~1 s wall)."""
    return run_cases([thesis_case("4.4", duration_s=8.0)], ("ideal", "standing"))


def test_short_helix_meets_the_target_with_the_run_up(short_helix: list[CaseResult]) -> None:
    (res,) = short_helix
    m = res.columns["ideal"]
    f = res.flights["ideal"]
    # 50 Hz rows over 4 s of run-up and 8 s of helix: ~600, from t ~ -4 s to t = 8 s
    assert 599 <= len(f.t_s) <= 601 and f.t_s[-1] == pytest.approx(8.0, abs=0.02)
    assert f.t_s[0] == pytest.approx(-4.0, abs=0.03) and f.run_up_s == 4.0
    # the run-up starts at the hover point, at rest: 3 m x 0.81 /s^2 = 2.43 m/s^2 on x and
    # 2.7 m/s on y, so p_start = -T (v0 / 2 - T a0 / 12) = (16 x 2.43 / 12, -4 x 1.35, ...)
    start = RunUp(thesis_case("4.4").trajectory, 4.0).start_ned_m
    assert start[:2] == pytest.approx((3.24, -5.4))
    assert f.truth_m[0] == pytest.approx(start, abs=0.05)
    # the target, 1 % of the 3 m radius after 3 s; measured x 0.07 %, y 0.07 %,
    # z 0.00 %, and 0.08 % from t = 0 (the vehicle is on the reference when it begins)
    assert max(a.max_pct for a in m.axes) < 0.5
    assert max(m.from_t0_max_pct) < 1.0
    assert m.meets_target and max(m.max_roll_deg, m.max_pitch_deg) < 30.0
    # the climb happened: 10 (e^{-0.8} - 1) = -5.507 m at t = 8 s
    assert f.truth_m[-1, 2] == pytest.approx(-5.507, abs=0.05)


def test_a_standing_start_is_the_thesis_transient(short_helix: list[CaseResult]) -> None:
    (res,) = short_helix
    m = res.columns["standing"]
    f = res.flights["standing"]
    assert f.t_s[0] >= 0.0 and f.run_up_s == 0.0
    # the 2.7 m/s step at t = 0 leaves the vehicle behind in the first seconds (measured
    # 32 % of 3 m on y from t = 0), and it has closed to a few % by t = 3 s (1.4 %)
    assert max(m.from_t0_max_pct) > 10.0
    assert max(a.max_pct for a in m.axes) < 5.0  # the thesis's own bound on x


def test_json_shape(short_helix: list[CaseResult]) -> None:
    doc = results_json(short_helix, 3.0, [("MPC_ACC_HOR_MAX", 5.0)])
    doc = json.loads(json.dumps(doc))  # plain JSON types only
    assert doc["transient_s"] == 3.0 and doc["params"] == {"MPC_ACC_HOR_MAX": 5.0}
    assert doc["run_up_s"] == 4.0
    assert doc["target"] == {"ideal_max_error_pct": 1.0, "tilt_limit_deg": 45.0}
    (case,) = doc["cases"]
    assert case["case"] == "4.4" and case["duration_s"] == 8.0
    assert case["amplitude_m"] == [3.0, 3.0, 10.0]
    assert case["thesis"]["error_pct"] == [5.0, 10.0, None]
    col = case["columns"]["ideal"]
    assert set(col["axes"]) == {"x", "y", "z"}
    assert set(col["axes"]["x"]) == {"max_m", "rms_m", "max_pct", "rms_pct"}
    assert set(col["from_t0_max_pct"]) == {"x", "y", "z"}
    assert set(case["columns"]) == {"ideal", "standing"}
    assert col["max_error_pct"] == max(a["max_pct"] for a in col["axes"].values())
    assert col["ratio_to_thesis"] == pytest.approx(
        max(col["axes"]["x"]["max_pct"] / 5.0, col["axes"]["y"]["max_pct"] / 10.0)
    )
    assert doc["ideal_meets_target"] is col["meets_target"]
    text = format_table(short_helix, 3.0)
    assert "4.4 helix" in text and "thesis" in text and "ideal" in text and "standing" in text
    assert "4 s run-up" in text


def test_plots_are_written(short_helix: list[CaseResult], tmp_path: Path) -> None:
    from autopilot.tools.bench_thesis import write_plots

    (path,) = write_plots(short_helix, tmp_path)
    assert path.name == "thesis_4_4.png" and path.stat().st_size > 20_000


def test_realistic_column_flies_on_the_ekf() -> None:
    # 2 s of helix on the EKF: flown and logged (the estimator's error shows as tracking
    # error, so only a loose bound: the GNSS error is ~1 m)
    f = fly_case(thesis_case("4.4", duration_s=2.0), ideal=False)
    err = np.abs(f.truth_m - f.ref_m).max()
    assert 0.0 < err < 3.0
