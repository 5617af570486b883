"""EKF2's guards for a filter that has nothing to hold it, or whose accelerometer lied.

* **Bad vertical acceleration** (EKF2 ``checkVerticalAccelerationHealth``): the inertial
  solution "falls" away from two independent vertical measurements (GNSS vertical velocity
  and baro height) at once, or from height alone while the accelerometer clips. Clipping, or
  an impact the IMU did not resolve (a kill, a hard landing), makes the integrated vertical
  velocity wrong, and the gates would then reject exactly the measurements that could fix
  it. While the flag stands (BADACC_PROBATION_S after the last evidence) the filter adds
  BADACC_PNOISE_M_S2 of accelerometer noise and fuses vertical measurements with their
  innovation limited to the gate instead of rejecting them.
* **Preflight innovations** (EKF2's PreFlightChecker): low-passed innovations of the
  vertical velocity, height and heading; arming is refused while one is above its limit,
  as PX4 refuses with "height estimate not stable".
"""

from __future__ import annotations

import math
from typing import Final

BADACC_PROBATION_S: Final = 10.0
"""EKF2's BADACC_PROBATION: how long the flag outlives its last evidence."""
BADACC_PNOISE_M_S2: Final = 4.9
"""EKF2's BADACC_BIAS_PNOISE: accelerometer noise while the vertical accel is bad."""
VERT_INNOV_TEST_LIM: Final = 3.0
"""EKF2's vert_innov_test_lim: normalised innovation (SD) that counts as "falling"."""
ACCEL_CLIP_M_S2: Final = 0.95 * 16.0 * 9.80665
"""A sample this close to a 16 g full scale counts as clipped (PX4's drivers flag it)."""
_RECENT_US: Final = 1_000_000
"""An innovation older than this is no evidence."""
BADACC_RESET_DELAY_US: Final = 500_000
"""EKF2's bad_acc_reset_delay_us: continuous "falling" this long resets height to the
measurement (the integrated error is too large for gated fusion to remove quickly)."""

PREFLIGHT_TAU_S: Final = 1.0
"""Time constant of the preflight innovation low-pass (PX4: ~1 s)."""
PREFLIGHT_VEL_D_LIM_M_S: Final = 0.5
PREFLIGHT_HGT_LIM_M: Final = 1.5
PREFLIGHT_YAW_LIM_RAD: Final = 0.5
"""PX4's preflight innovation limits (EKF2 PreFlightChecker)."""


class VerticalAccelCheck:
    """Declares the vertical acceleration bad from the signed vertical innovations.

    Ratios are normalised innovations nu / sqrt(S), signed so that positive means the
    inertial solution is below / descending faster than the measurement ("falling")."""

    __slots__ = (
        "_clip_count",
        "_pos_ratio",
        "_pos_us",
        "_t_bad_us",
        "_t_good_us",
        "_vel_ratio",
        "_vel_us",
        "bad",
    )

    def __init__(self) -> None:
        self.bad = False
        never = -(10**15)
        self._vel_ratio = self._pos_ratio = 0.0
        self._vel_us = self._pos_us = never
        self._t_bad_us = never
        self._t_good_us = 0
        self._clip_count = 0

    def on_vertical_velocity(self, falling_ratio: float, now_us: int) -> None:
        self._vel_ratio = falling_ratio
        self._vel_us = now_us

    def on_height(self, falling_ratio: float, now_us: int) -> None:
        self._pos_ratio = falling_ratio
        self._pos_us = now_us

    def update(self, now_us: int, clipped: bool, predictions_per_s: int) -> bool:
        """Once per prediction; returns ``bad``."""
        if clipped:
            self._clip_count = min(self._clip_count + 1, predictions_per_s)
        elif self._clip_count > 0:
            self._clip_count -= 1
        falling = False
        if now_us - self._pos_us <= _RECENT_US:
            pr, lim = self._pos_ratio, VERT_INNOV_TEST_LIM
            if now_us - self._vel_us <= _RECENT_US:
                vr = self._vel_ratio
                # two independent sensors agree against the IMU: no clipping evidence needed
                falling = (vr > lim and pr > 0.0) or (pr > lim and vr > 0.0)
            else:
                falling = pr > lim and self._clip_count > 0
        if falling:
            self._t_bad_us = now_us
        else:
            self._t_good_us = now_us
        self.bad = now_us - self._t_bad_us <= BADACC_PROBATION_S * 1e6
        return self.bad

    def reset_due(self, now_us: int) -> bool:
        """True once when the solution has been falling for BADACC_RESET_DELAY_US."""
        if self.bad and now_us - self._t_good_us > BADACC_RESET_DELAY_US:
            self._t_good_us = now_us
            return True
        return False


class PreflightInnovations:
    """Low-passed vertical-velocity, height and heading innovations (on the ground)."""

    __slots__ = ("_t", "hgt_m", "vel_d_m_s", "yaw_rad")

    def __init__(self) -> None:
        self.vel_d_m_s = self.hgt_m = self.yaw_rad = 0.0
        self._t = [-1, -1, -1]

    def _lp(self, i: int, old: float, nu: float, now_us: int) -> float:
        last = self._t[i]
        self._t[i] = now_us
        if last < 0:
            return nu
        a = min(1.0, max(0.0, (now_us - last) * 1e-6 / PREFLIGHT_TAU_S))
        return old + a * (nu - old)

    def vel_d(self, nu: float, now_us: int) -> None:
        self.vel_d_m_s = self._lp(0, self.vel_d_m_s, nu, now_us)

    def hgt(self, nu: float, now_us: int) -> None:
        self.hgt_m = self._lp(1, self.hgt_m, nu, now_us)

    def yaw(self, nu: float, now_us: int) -> None:
        self.yaw_rad = self._lp(2, self.yaw_rad, nu, now_us)

    def fault(self) -> str | None:
        """PX4's wording of the first limit exceeded, or None."""
        if abs(self.vel_d_m_s) > PREFLIGHT_VEL_D_LIM_M_S:
            return "vertical velocity unstable"
        if abs(self.hgt_m) > PREFLIGHT_HGT_LIM_M:
            return "height estimate not stable"
        if abs(self.yaw_rad) > PREFLIGHT_YAW_LIM_RAD:
            return "heading estimate not stable"
        return None


def limit_to_gate(nu: float, s_var: float, gate_sd: float) -> float:
    """The innovation clipped to the gate (EKF2 fuses this while the accel is bad)."""
    lim = gate_sd * math.sqrt(s_var)
    return max(-lim, min(lim, nu))
