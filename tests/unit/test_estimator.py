"""The estimator's split (advance every tick, Estimate on demand) gives what one full
update per tick gave; the inner loop's view carries attitude and rates only."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.estimation.estimator import inner_view
from autopilot.lib.rotation import euler_from_quat, quat_from_euler
from autopilot.msg.estimate import AttitudeRates
from autopilot.msg.sensors import GnssFix, ImuSample
from autopilot.sitl.truth_override import TruthAnchoredEstimator

IMU = ImuSample(0, (0.1, -0.2, -9.8), (0.01, 0.02, -0.03))


def fix(t_us: int, fix_type: int = 3) -> GnssFix:
    return GnssFix(t_us, 47.0, 8.0, 500.0, (1.0, 0.0, 0.0), fix_type, 12, 1.0, 1.5,
                   0.8, 1.2, 0.0)  # fmt: skip


def test_current_is_what_update_builds() -> None:
    # truth 10 m north, level, yaw 90 deg; fix 2 m off in north: the error drifts by
    # 0.0008 of 0.3 * 2 = 0.6 m per tick -> 0.00048 m after one tick
    q = quat_from_euler(0.0, 0.0, 1.5707963267948966)
    a, b = TruthAnchoredEstimator(), TruthAnchoredEstimator()
    for e in (a, b):
        e.on_gnss(fix(0), (10.0, 0.0, -5.0), (12.0, 0.0, -5.0))
    est_a = a.update(4000, IMU, (10.0, 0.0, -5.0), (1.0, 0.0, 0.0), q)
    b.advance(4000, IMU, (10.0, 0.0, -5.0), (1.0, 0.0, 0.0), q)
    est_b = b.current()
    assert est_a == est_b
    assert est_b.pos_ned_m[0] == pytest.approx(10.0 + 0.0008 * 0.6, abs=1e-15)
    assert est_b.yaw_rad == pytest.approx(1.5707963267948966)
    assert est_b.local_position_valid and est_b.eph_m == pytest.approx(0.3)
    assert b.current() is est_b  # built once per tick


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.integers(1, 200_000),  # time step
            st.booleans(),  # a fix this tick
            st.sampled_from([0, 3]),
            st.floats(-1.0, 1.0),
            st.booleans(),  # read the estimate this tick
        ),
        min_size=1,
        max_size=40,
    )
)
def test_lazy_estimates_equal_eager_ones_over_any_sequence(
    ticks: list[tuple[int, bool, int, float, bool]],
) -> None:
    eager, lazy = TruthAnchoredEstimator(), TruthAnchoredEstimator()
    t = 0
    for dt, has_fix, ftype, x, read in ticks:
        t += dt
        truth = (x, 2.0 * x, -3.0)
        if has_fix:
            for e in (eager, lazy):
                e.on_gnss(fix(t, ftype), truth, (x + 1.0, 2.0 * x, -3.5))
        q = quat_from_euler(0.1 * x, -0.2 * x, x)
        want = eager.update(t, IMU, truth, (x, 0.0, 0.0), q)
        lazy.advance(t, IMU, truth, (x, 0.0, 0.0), q)
        if read:
            assert lazy.current() == want
    assert lazy.current() == want


def test_the_estimate_of_a_tick_does_not_see_a_later_fix() -> None:
    e = TruthAnchoredEstimator()
    e.advance(600_000, IMU, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    e.on_gnss(fix(600_000), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # arrives after the tick
    assert not e.current().local_position_valid  # this tick had no fix yet


def test_inner_view_carries_attitude_and_rates_only() -> None:
    q = quat_from_euler(0.1, 0.2, 0.3)
    v = inner_view(q, (1.0, 2.0, 3.0))
    assert isinstance(v, AttitudeRates)
    assert v.quat_wxyz == q and v.rates_body_rad_s == (1.0, 2.0, 3.0)
    with pytest.raises(AttributeError):
        _ = v.pos_ned_m
    assert euler_from_quat(q) == pytest.approx((0.1, 0.2, 0.3))


def test_current_before_any_advance_is_a_misuse() -> None:
    with pytest.raises(RuntimeError):
        TruthAnchoredEstimator().current()
