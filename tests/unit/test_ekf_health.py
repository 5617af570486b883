"""EKF2's guards in isolation: bad vertical accel evidence and probation, clipping counted,
preflight innovation limits, the land detector's at_rest, the eph honesty figures."""

from __future__ import annotations

import numpy as np

from autopilot.commander.land_detector import LandDetector
from autopilot.estimation.ekf_health import (
    ACCEL_CLIP_M_S2,
    BADACC_PROBATION_S,
    PreflightInnovations,
    VerticalAccelCheck,
    limit_to_gate,
)
from autopilot.estimation.ekf_imu import ImuAccumulator
from autopilot.msg.sensors import ImuSample
from autopilot.params.registry import default_store
from autopilot.tools.eph_honesty import eph_honesty

try:
    from tests.unit.test_commander_sim import estimate_at
except ImportError:  # collected with tests/unit as the import root
    from test_commander_sim import estimate_at  # type: ignore[no-redef]

S = 1_000_000


def test_two_independent_sensors_falling_together_declare_bad_accel_for_the_probation() -> None:
    c = VerticalAccelCheck()
    c.on_vertical_velocity(40.0, 1 * S)  # GNSS says the solution descends far too fast
    c.on_height(2.0, 1 * S)  # and the baro agrees it is below: same sign
    assert c.update(1 * S, clipped=False, predictions_per_s=50)
    # the evidence stops: the flag outlives it by BADACC_PROBATION_S, then clears
    c.on_vertical_velocity(0.0, 2 * S)
    c.on_height(0.0, 2 * S)
    assert c.update(round((1 + BADACC_PROBATION_S - 0.1) * S), False, 50)
    assert not c.update(round((1 + BADACC_PROBATION_S + 0.1) * S), False, 50)


def test_disagreeing_signs_or_stale_evidence_are_not_bad_accel() -> None:
    c = VerticalAccelCheck()
    c.on_vertical_velocity(40.0, 1 * S)
    c.on_height(-2.0, 1 * S)  # the baro says the solution is above: not a fall
    assert not c.update(1 * S, False, 50)
    c.on_height(2.0, 1 * S)
    assert not c.update(3 * S, False, 50)  # both older than 1 s: no evidence


def test_height_alone_needs_clipping() -> None:
    c = VerticalAccelCheck()
    c.on_height(5.0, 1 * S)
    assert not c.update(1 * S, clipped=False, predictions_per_s=50)
    assert c.update(1 * S, clipped=True, predictions_per_s=50)


def test_reset_is_due_once_after_half_a_second_of_falling() -> None:
    c = VerticalAccelCheck()
    c.update(0, False, 50)
    due = []
    for k in range(1, 40):
        t = k * 20_000
        c.on_vertical_velocity(10.0, t)
        c.on_height(1.0, t)
        c.update(t, False, 50)
        due.append(c.reset_due(t))
    assert due.count(True) == 1
    assert 0.5 < (due.index(True) + 1) * 0.02 <= 0.54


def test_limit_to_gate_clips_only_beyond_the_gate() -> None:
    assert limit_to_gate(1.0, 1.0, 5.0) == 1.0
    assert limit_to_gate(12.0, 1.0, 5.0) == 5.0
    assert limit_to_gate(-12.0, 4.0, 5.0) == -10.0


def test_the_accumulator_counts_clipped_samples_and_clear_resets_them() -> None:
    acc = ImuAccumulator()
    g0 = (0.0, 0.0, 0.0)
    acc.add(ImuSample(0, (0.0, 0.0, -9.8), g0))
    acc.add(ImuSample(4000, (0.0, 0.0, -9.8), g0))
    assert acc.clipped == 0
    acc.add(ImuSample(8000, (0.0, 0.0, -1.01 * ACCEL_CLIP_M_S2), g0))
    acc.add(ImuSample(12000, (1.01 * ACCEL_CLIP_M_S2, 0.0, -9.8), g0))
    assert acc.clipped == 2
    acc.clear()
    assert acc.clipped == 0


def test_preflight_innovations_name_the_first_limit_exceeded() -> None:
    p = PreflightInnovations()
    p.vel_d(0.1, 0)
    p.hgt(0.5, 0)
    p.yaw(0.1, 0)
    assert p.fault() is None
    for k in range(1, 30):  # a steady 3 m height innovation passes the low-pass in ~1 s
        p.hgt(3.0, k * 100_000)
    assert p.fault() == "height estimate not stable"
    p.vel_d(2.0, 3 * S)  # 3 s after its last sample: the low-pass takes it whole
    assert p.fault() == "vertical velocity unstable"


def test_at_rest_is_landed_and_not_pushing() -> None:
    det = LandDetector(default_store())
    ground = estimate_at((0.0, 0.0, 0.0))
    det.update(ground, 0.02, 0.0, armed=False, wants_down=False)
    assert det.landed and det.at_rest
    det.update(ground, 0.02, 0.1, armed=True, wants_down=False)
    assert det.landed and det.at_rest  # armed at idle
    det.update(ground, 0.02, 0.4, armed=True, wants_down=False)
    assert det.landed and not det.at_rest  # spooling up for take-off (> half hover)
    det.update(estimate_at((0.0, 0.0, -1.0)), 0.02, 0.6, armed=True, wants_down=False)
    assert not det.landed and not det.at_rest


def test_eph_honesty_over_the_airborne_rows() -> None:
    k = 6
    log = {
        "n_m": np.zeros(k), "e_m": np.zeros(k),
        "est_n_m": np.array([9.0, 1.0, 1.0, 2.0, 3.0, 9.0]), "est_e_m": np.zeros(k),
        "armed": np.array([0, 1, 1, 1, 1, 1.0]), "on_ground": np.array([0, 0, 0, 0, 0, 1.0]),
    }  # fmt: skip
    h = eph_honesty(log, np.full(k, 1.0))
    assert h.rows == 4  # the disarmed and the on-ground rows are left out
    assert h.median_error_over_eph == 1.5  # ratios 1, 1, 2, 3
    assert h.within_2eph_fraction == 0.5
    empty = eph_honesty({**log, "armed": np.zeros(k)}, np.full(k, 1.0))
    assert empty.rows == 0 and np.isnan(empty.median_error_over_eph)
