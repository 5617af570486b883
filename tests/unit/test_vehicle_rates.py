"""The fast step's literals (written out so the compiled tick inlines them) agree with the rate."""

from __future__ import annotations

from autopilot.lib.clock import US_PER_S
from autopilot.sitl import vehicle_config as vc


def test_fast_step_literals_match_the_fast_rate() -> None:
    assert vc.FAST_DT_US == US_PER_S // vc.FAST_RATE_HZ
    assert vc.FAST_DT_US * vc.FAST_RATE_HZ == US_PER_S  # no remainder: whole microseconds
    assert vc.FAST_DT_S == vc.FAST_DT_US / US_PER_S  # the very double the division gives
    assert US_PER_S % vc.OUTER_RATE_HZ == 0 and vc.FAST_RATE_HZ % vc.OUTER_RATE_HZ == 0
