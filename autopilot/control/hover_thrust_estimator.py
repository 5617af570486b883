"""Hover-thrust estimator: PX4's ``mc_hover_thrust_estimator`` (ZeroOrderHoverThrustEkf).

One state, the normalised collective thrust T_h that holds the vehicle in hover, modelled as
constant (a random walk of HTE_HT_NOISE). Measurement: the vertical acceleration (up
positive) predicted from the vertical thrust T as a_z = g T / T_h − g, so H = −g T / T_h².
An innovation test (gate HTE_ACC_GATE sigma) rejects outliers; when the low-passed signed
test ratio shows a persistent offset (the hover thrust changed, a payload dropped) the state
variance is bumped so the filter re-converges. The measurement variance is learnt from the
residuals (2 s time constant) and inflated at high speeds (HTE_VZ_THR, HTE_VXY_THR), where
drag and prop wash bias the vertical acceleration. The estimate is *valid* after the state
variance and the test ratio have been small for 2 s; only then does the velocity controller
use it instead of MPC_THR_HOVER (MPC_USE_HTE = 1), as PX4's mc_pos_control does.

One addition to PX4's model: the configured airframe's linear drag, which this stack's
velocity loop feeds forward, is added back to the measured acceleration (see ``update``).
"""

from __future__ import annotations

import math
from typing import Final

from autopilot.msg.estimate import Estimate
from autopilot.params.registry import ParamDef, ParamStore

GRAVITY_M_S2: Final = 9.80665

PARAMS: tuple[ParamDef, ...] = (
    ParamDef(
        "HTE_HT_NOISE",
        0.0036,
        0.0001,
        1.0,
        "norm/s",
        "Hover thrust process noise (how fast the hover thrust may really change)",
    ),
    ParamDef(
        "HTE_ACC_GATE",
        3.0,
        1.0,
        10.0,
        "SD",
        "Gate size of the vertical acceleration innovation test",
    ),
    ParamDef(
        "HTE_HT_ERR_INIT",
        0.1,
        0.0,
        1.0,
        "norm",
        "Initial standard deviation of the hover thrust (around MPC_THR_HOVER)",
    ),
    ParamDef(
        "HTE_VXY_THR",
        10.0,
        1.0,
        20.0,
        "m/s",
        "Horizontal speed above which the acceleration noise is inflated",
    ),
    ParamDef(
        "HTE_VZ_THR",
        2.0,
        1.0,
        10.0,
        "m/s",
        "Vertical speed above which the acceleration noise is inflated",
    ),
    ParamDef(
        "MPC_USE_HTE",
        1,
        0,
        1,
        "",
        "Use the hover thrust estimate (once valid) instead of MPC_THR_HOVER (1 = on)",
        is_int=True,
    ),
)

LPF_TIME_CONSTANT_S: Final = 1.0
"""Low-pass of the residual and of the signed test ratio (PX4: _lpf_time_constant)."""
NOISE_LEARNING_TIME_CONSTANT_S: Final = 2.0
"""Learning time of the acceleration variance (PX4: _noise_learning_time_constant)."""
ACC_VAR_INIT_M2_S4: Final = 5.0
ACC_VAR_MIN_M2_S4: Final = 1.0
ACC_VAR_MAX_M2_S4: Final = 400.0
HOVER_THRUST_MIN: Final = 0.1
HOVER_THRUST_MAX: Final = 0.9
VALID_VAR_MAX: Final = 0.001
"""The estimate may be used once its variance is below this (std 0.032)..."""
VALID_HOLD_US: Final = 2_000_000
"""...continuously for this long (PX4's 2 s hysteresis); it becomes invalid at once."""
LARGE_OFFSET_RATIO: Final = 0.2
BUMP_FACTOR: Final = 1e3


class HoverThrustEstimator:
    """The 1-state Kalman filter; ``update`` once per outer tick, read ``hover_thrust``.

    ``hover_thrust`` (normalised 0..1), ``variance``, ``valid``, and for logs and tests the
    last ``innovation`` (m/s²), ``innovation_variance`` and ``test_ratio``."""

    __slots__ = (
        "_acc_var",
        "_acc_var_scale",
        "_alpha",
        "_beta",
        "_dt_s",
        "_gate",
        "_init_std",
        "_init_thrust",
        "_process_var",
        "_residual_lpf",
        "_signed_ratio_lpf",
        "_valid_since_us",
        "_vxy_thr",
        "_vz_thr",
        "hover_thrust",
        "innovation",
        "innovation_variance",
        "test_ratio",
        "valid",
        "variance",
    )

    def __init__(self, params: ParamStore) -> None:
        self._read(params)
        self.hover_thrust = self._init_thrust
        self.variance = self._init_std**2
        self._acc_var = ACC_VAR_INIT_M2_S4
        self._acc_var_scale = 1.0
        self._residual_lpf = 0.0
        self._signed_ratio_lpf = 0.0
        self._set_dt(0.02)
        self._valid_since_us = -1
        self.valid = False
        self.innovation = 0.0
        self.innovation_variance = 0.0
        self.test_ratio = 0.0
        params.on_change(lambda name, value: self._on_param(params, name))

    def _read(self, ps: ParamStore) -> None:
        self._process_var = ps.get("HTE_HT_NOISE") ** 2
        self._gate = ps.get("HTE_ACC_GATE")
        self._init_std = ps.get("HTE_HT_ERR_INIT")
        self._init_thrust = ps.get("MPC_THR_HOVER")
        self._vxy_thr = ps.get("HTE_VXY_THR")
        self._vz_thr = ps.get("HTE_VZ_THR")

    def _on_param(self, ps: ParamStore, name: str) -> None:
        if name.startswith("HTE_") or name == "MPC_THR_HOVER":
            self._read(ps)
            if name == "MPC_THR_HOVER":  # PX4 restarts the filter from the new value
                self.reset()

    def reset(self) -> None:
        """Start again from MPC_THR_HOVER with HTE_HT_ERR_INIT (on disarm, as PX4)."""
        self.hover_thrust = self._init_thrust
        self.variance = self._init_std**2
        self._acc_var = ACC_VAR_INIT_M2_S4
        self._residual_lpf = 0.0
        self._signed_ratio_lpf = 0.0
        self._valid_since_us = -1
        self.valid = False

    def update(
        self,
        est: Estimate,
        thrust: float,
        in_air: bool,
        now_us: int,
        dt_s: float,
        drag_per_mass_1_s: float = 0.0,
    ) -> None:
        """One outer tick: ``thrust`` is the collective (0..1) commanded over the last tick,
        ``in_air`` the land detector's verdict (the filter only runs flying).

        ``drag_per_mass_1_s`` (the configured airframe's, as the velocity loop feeds it
        forward) is added back to the measured acceleration, a_z + c v_up: PX4's model
        leaves drag out, and then every climb reads as extra weight and every descent as
        less (measured in the default mission: +7 % climbing at 1.5 m/s, -4 % landing)."""
        if not in_air:
            self._valid_since_us = -1
            self.valid = False
            return
        w, x, y, z = est.quat_wxyz
        fx, fy, fz = est.accel_body_m_s2
        # down component of the specific force in NED (third row of body->earth R)
        f_down = 2.0 * (x * z - w * y) * fx + 2.0 * (y * z + w * x) * fy
        f_down += (1.0 - 2.0 * (x * x + y * y)) * fz
        vn, ve, vd = est.vel_ned_m_s
        acc_up = -f_down - GRAVITY_M_S2 - drag_per_mass_1_s * vd  # v_up = -vd
        thrust_up = thrust * (1.0 - 2.0 * (x * x + y * y))
        # PX4's noise scale: 1 below the speed thresholds, growing 1 per m/s above them
        c = abs(vd) - self._vz_thr + 1.0
        c_xy = math.hypot(vn, ve) - self._vxy_thr + 1.0
        if c_xy > c:
            c = c_xy
        self._acc_var_scale = c * c if c > 1.0 else 1.0
        if dt_s != self._dt_s:
            self._set_dt(dt_s)
        self.variance += self._process_var * dt_s * dt_s  # predict: the state is constant
        self.fuse(acc_up, thrust_up)
        if self.variance < VALID_VAR_MAX and self.test_ratio < 1.0:
            if self._valid_since_us < 0:
                self._valid_since_us = now_us
            self.valid = now_us - self._valid_since_us >= VALID_HOLD_US
        else:
            self._valid_since_us = -1
            self.valid = False

    def _set_dt(self, dt_s: float) -> None:
        self._dt_s = dt_s
        self._alpha = dt_s / (LPF_TIME_CONSTANT_S + dt_s)
        self._beta = dt_s / (NOISE_LEARNING_TIME_CONSTANT_S + dt_s)

    def fuse(self, acc_up_m_s2: float, thrust_up: float) -> None:
        """One measurement: vertical acceleration (up +) under vertical thrust (up +)."""
        th = self.hover_thrust
        h = -GRAVITY_M_S2 * thrust_up / (th * th)
        r = self._acc_var * self._acc_var_scale
        p = self.variance
        s = h * p * h + r  # >= r: PX4's max(HPH + R, R) guards float rounding only
        if s < r:
            s = r
        innov = acc_up_m_s2 - (GRAVITY_M_S2 * thrust_up / th - GRAVITY_M_S2)
        ratio = innov * innov / (self._gate * self._gate * s)
        residual = innov
        if ratio < 1.0:
            k = p * h / s
            th += k * innov
            th = HOVER_THRUST_MIN if th < HOVER_THRUST_MIN else th
            th = HOVER_THRUST_MAX if th > HOVER_THRUST_MAX else th
            self.hover_thrust = th
            p = (1.0 - k * h) * p
            p = 1e-10 if p < 1e-10 else (1.0 if p > 1.0 else p)
            self.variance = p
            residual = acc_up_m_s2 - (GRAVITY_M_S2 * thrust_up / th - GRAVITY_M_S2)
        elif abs(self._signed_ratio_lpf) > LARGE_OFFSET_RATIO:
            # rejected for a while: the hover thrust really changed, or the filter diverged
            p += BUMP_FACTOR * self._process_var * self._dt_s * self._dt_s
            self.variance = p
        alpha = self._alpha
        signed = ratio if innov > 0.0 else (-ratio if innov < 0.0 else 0.0)
        signed = -1.0 if signed < -1.0 else (1.0 if signed > 1.0 else signed)
        lpf = (1.0 - alpha) * self._residual_lpf + alpha * residual
        self._residual_lpf = lpf
        self._signed_ratio_lpf = (1.0 - alpha) * self._signed_ratio_lpf + alpha * signed
        beta = self._beta
        rb = residual - lpf
        v = (1.0 - beta) * self._acc_var + beta * (rb * rb + h * p * h)
        self._acc_var = (
            ACC_VAR_MIN_M2_S4
            if v < ACC_VAR_MIN_M2_S4
            else (ACC_VAR_MAX_M2_S4 if v > ACC_VAR_MAX_M2_S4 else v)
        )
        self.innovation = innov
        self.innovation_variance = s
        self.test_ratio = ratio
