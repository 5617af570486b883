"""Scalar PID with conditional-integration anti-windup and a filtered derivative on measurement.

The thesis's controllers are y = KP e + KI ∫e + KD de/dt (chapter 3). Taking the derivative
of the measurement instead of the error keeps setpoint steps from kicking the output, and a
first-order low-pass on it keeps sensor noise out. The integrator stops growing whenever the
output (or a stage downstream, told through ``limit_dir``) is saturated in the direction the
error pushes, so it never winds up while the actuators cannot follow.
"""

from __future__ import annotations

import math
from typing import Final

INF: Final = math.inf


class PID:
    """One axis: ``update(error, measurement, dt)`` -> output, clamped to ±``output_limit``."""

    __slots__ = (
        "_d_filt",
        "_d_tau_s",
        "_have_prev",
        "_prev_meas",
        "integral",
        "integral_limit",
        "kd",
        "ki",
        "kp",
        "output_limit",
        "saturated",
    )

    def __init__(
        self,
        kp: float,
        ki: float = 0.0,
        kd: float = 0.0,
        *,
        integral_limit: float = INF,
        output_limit: float = INF,
        d_cutoff_hz: float = 0.0,
    ) -> None:
        self.kp = kp
        self.ki = ki
        self.kd = kd
        self.integral_limit = integral_limit
        self.output_limit = output_limit
        self._d_tau_s = 0.0
        self.set_d_cutoff(d_cutoff_hz)
        self.integral = 0.0  # KI-weighted, in output units
        self.saturated = 0.0  # sign of the last clamp of the output (0: not clamped)
        self._prev_meas = 0.0
        self._d_filt = 0.0
        self._have_prev = False

    def set_d_cutoff(self, d_cutoff_hz: float) -> None:
        """Cut-off of the derivative low-pass; 0 (or less) means unfiltered."""
        self._d_tau_s = 1.0 / (2.0 * math.pi * d_cutoff_hz) if d_cutoff_hz > 0.0 else 0.0

    def set_gains(self, kp: float, ki: float, kd: float) -> None:
        self.kp = kp
        self.ki = ki
        self.kd = kd

    def reset(self, integral: float = 0.0) -> None:
        """Forget the integrator and the derivative history (on arming, mode switch)."""
        self.integral = integral
        self.saturated = 0.0
        self._d_filt = 0.0
        self._have_prev = False

    def update(
        self,
        error: float,
        measurement: float,
        dt_s: float,
        limit_dir: float = 0.0,
        hold: bool = False,
    ) -> float:
        """One step. ``limit_dir`` > 0 (< 0): downstream saturated high (low) last time;
        ``hold``: do not integrate at all this step (e.g. during a limited manoeuvre).

        Output = KP e + I − KD d(measurement)/dt, with I += KI e dt only when that does not
        push further into a saturation (conditional integration) and |I| ≤ integral_limit.
        """
        if dt_s <= 0.0:
            dt_s = 0.0
        # derivative on measurement, first-order low-pass
        d_term = 0.0
        if self.kd != 0.0:
            if self._have_prev and dt_s > 0.0:
                raw = (measurement - self._prev_meas) / dt_s
                tau = self._d_tau_s
                if tau > 0.0:
                    self._d_filt += (raw - self._d_filt) * (dt_s / (tau + dt_s))
                else:
                    self._d_filt = raw
            d_term = -self.kd * self._d_filt
        self._prev_meas = measurement
        self._have_prev = True

        p_term = self.kp * error
        integral = self.integral
        if self.ki != 0.0 and not hold and not (limit_dir * error > 0.0):
            cand = integral + self.ki * error * dt_s
            lim = self.integral_limit
            if cand > lim:
                cand = lim
            elif cand < -lim:
                cand = -lim
            out_c = p_term + cand + d_term
            olim = self.output_limit
            # keep the old integral if the new one would only deepen an output saturation
            if not ((out_c > olim and error > 0.0) or (out_c < -olim and error < 0.0)):
                integral = cand
                self.integral = cand
        out = p_term + integral + d_term
        olim = self.output_limit
        if out > olim:
            self.saturated = 1.0
            return olim
        if out < -olim:
            self.saturated = -1.0
            return -olim
        self.saturated = 0.0
        return out
