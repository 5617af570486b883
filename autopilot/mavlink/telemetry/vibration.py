"""Vibration levels and accelerometer clipping from the IMU samples the stack receives.

As ArduPilot's and PX4's vibration metrics: the specific force minus its 5 Hz low-pass
(the "floor": attitude and manoeuvres) is the vibration; its square is low-passed at
2 Hz and the square root is the RMS level per axis (m/s^2) that VIBRATION reports. At
rest only the sensor's white noise remains: sigma = density x sqrt(rate), 0.004 x
sqrt(250) = 0.063 m/s^2 for the default IMU, of which the high-pass keeps
(1 - a) sqrt(1 + a / (2 - a)) = 0.914 (a = 0.112, the floor's gain at 250 Hz): 0.058.
Clipping counts the samples at the accelerometer's full scale (the stack
knows its IMU's range a priori, as PX4 knows the driver's): VIBRATION's clipping_0.

Cheap on the hot path: each tick only appends the sample to a one-second window
(:meth:`push`, a bound ``deque.append``, ~0.05 us); the filters run over the samples not
yet seen when VIBRATION is built. Read at least once a second (any VIBRATION stream of
>= 1 Hz), every sample passes through the filters and the clipping count exactly once;
after a longer gap the filters restart on the window (a second is ~12 time constants of
the 2 Hz low-pass, so the level is settled) and the samples that left it unread are not
counted as clipped.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Final

from autopilot.msg.estimate import Vec3
from autopilot.msg.sensors import ImuSample

ACCEL_RANGE_M_S2: Final = 16.0 * 9.80665
"""Full scale of the fitted accelerometer (+-16 g, ICM-class IMU): 156.9 m/s^2."""
FLOOR_CUTOFF_HZ: Final = 5.0
"""Below this the specific force is flight, not vibration."""
RMS_CUTOFF_HZ: Final = 2.0
"""Low-pass of the squared vibration: the RMS "window" (0.08 s time constant)."""
WINDOW_S: Final = 1.2
"""Samples kept between two reads: a second and some slack for a 1 Hz stream's phase."""


def _alpha(cutoff_hz: float, dt_s: float) -> float:
    """First-order low-pass gain for one sample of ``dt_s``."""
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt_s / (dt_s + rc)


class VibrationMonitor:
    """Per-axis vibration RMS and a clipping counter over the IMU samples pushed."""

    __slots__ = ("_af", "_av", "_clip_m_s2", "_clipped", "_f", "_last_us", "_v", "_window", "push")

    def __init__(self, sample_dt_s: float, accel_range_m_s2: float = ACCEL_RANGE_M_S2) -> None:
        if not sample_dt_s > 0.0:
            raise ValueError("VibrationMonitor needs a positive sample period")
        self._af = _alpha(FLOOR_CUTOFF_HZ, sample_dt_s)
        self._av = _alpha(RMS_CUTOFF_HZ, sample_dt_s)
        self._clip_m_s2 = accel_range_m_s2
        self._window: deque[ImuSample] = deque(maxlen=max(1, round(WINDOW_S / sample_dt_s)))
        self.push = self._window.append
        """One IMU sample as the stack received it (a repeated, stale sample is ignored)."""
        self._last_us = -1
        """time_us of the newest sample through the filters (-1: none yet)."""
        self._f: Vec3 = (0.0, 0.0, 0.0)
        self._v: Vec3 = (0.0, 0.0, 0.0)
        self._clipped = 0

    def _catch_up(self) -> None:
        w = self._window
        if not w or w[-1].time_us <= self._last_us:
            return
        last = self._last_us
        if last < 0 or w[0].time_us > last:  # first read, or the window turned over: restart
            first = w[0].accel_body_m_s2
            fx, fy, fz = first  # the floor starts at the first sample (no step of g)
            vx = vy = vz = 0.0
            last = w[0].time_us - 1
        else:
            fx, fy, fz = self._f
            vx, vy, vz = self._v
        af, av, c = self._af, self._av, self._clip_m_s2
        clipped = 0
        for s in w:
            t = s.time_us
            if t <= last:
                continue
            last = t
            x, y, z = s.accel_body_m_s2
            fx += af * (x - fx)
            fy += af * (y - fy)
            fz += af * (z - fz)
            dx, dy, dz = x - fx, y - fy, z - fz
            vx += av * (dx * dx - vx)
            vy += av * (dy * dy - vy)
            vz += av * (dz * dz - vz)
            if abs(x) >= c or abs(y) >= c or abs(z) >= c:
                clipped += 1
        self._last_us = last
        self._f = (fx, fy, fz)
        self._v = (vx, vy, vz)
        self._clipped += clipped

    @property
    def vibration_m_s2(self) -> Vec3:
        self._catch_up()
        vx, vy, vz = self._v
        return (math.sqrt(vx), math.sqrt(vy), math.sqrt(vz))

    @property
    def clipping(self) -> int:
        """Samples with any axis at (or beyond) full scale (uint32 in MAVLink)."""
        self._catch_up()
        return self._clipped
