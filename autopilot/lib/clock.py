"""The one simulated clock: integer microseconds, advanced only by the runner."""

from __future__ import annotations

from typing import Final

US_PER_S: Final = 1_000_000


class SimClock:
    """Monotonic simulated time in integer microseconds.

    Integer time keeps multi-rate scheduling exact (no float drift between a 250 Hz and a
    50 Hz loop) and makes runs reproducible bit for bit.
    """

    __slots__ = ("_now_us",)

    def __init__(self, start_us: int = 0) -> None:
        if start_us < 0:
            raise ValueError("start_us must be >= 0")
        self._now_us = int(start_us)

    @property
    def now_us(self) -> int:
        return self._now_us

    @property
    def now_s(self) -> float:
        return self._now_us / US_PER_S

    def advance(self, dt_us: int) -> int:
        """Move time forward by ``dt_us`` (> 0) and return the new time."""
        if dt_us <= 0:
            raise ValueError("dt_us must be > 0")
        self._now_us += int(dt_us)
        return self._now_us


class RateDivider:
    """Fires every ``period_us`` of sim time; used to schedule loops of different rates."""

    __slots__ = ("_next_us", "period_us")

    def __init__(self, rate_hz: float, start_us: int = 0) -> None:
        if rate_hz <= 0:
            raise ValueError("rate_hz must be > 0")
        self.period_us = round(US_PER_S / rate_hz)
        self._next_us = start_us

    def due(self, now_us: int) -> bool:
        """True once per period; catches up without bursting if time jumped."""
        if now_us < self._next_us:
            return False
        self._next_us += self.period_us
        if self._next_us <= now_us:
            self._next_us = now_us + self.period_us
        return True
