"""Navigation EKF: IMU prediction with GNSS position/velocity, baro height and mag heading.

An error-state (multiplicative) Kalman filter in the style of PX4's EKF2, sized for Python:

* **Nominal state** (plain floats): position NED about home, velocity NED, attitude
  quaternion body->earth, gyro bias (rad/s), accelerometer bias (m/s^2), baro offset (m).
* **Error state** (16, numpy covariance): dp, dv, dtheta (earth-frame rotation,
  q_true = Exp(dtheta) q), dbg, dba, dbaro. Earth-frame attitude errors keep the
  transition matrix simple (it needs R and the specific force in NED only).
* **Prediction** runs on IMU increments summed by :class:`~.ekf_imu.ImuAccumulator`
  every EKF2_PREDICT_US (~83 Hz with a 250 Hz IMU). Measurements are fused as sequential
  scalar updates (no matrix inverse), each gated by its innovation test ratio
  nu^2 / (gate^2 S) <= 1 as PX4 does.
* **GNSS delay**: a fix is compared with the state EKF2_GPS_DELAY before the present, kept
  in a short history; the correction is applied to the present state (PX4 fuses on a
  delayed horizon and predicts forward; for the < 0.3 s delays here the error of applying
  the correction now is second order).
* **GNSS glitches**: a fix whose position fails the gate is not fused; velocity still is.
  Only if position keeps failing for 7 s (PX4's reset_timeout_max) while the receiver
  reports a good fix does the filter accept the receiver and reset to it.
* **At rest and after impacts** (estimation/ekf_health.py): zero-velocity and fake-position
  fusion while the land detector says at rest and GNSS is silent; a bad vertical accel
  (clipping, or an impact the IMU did not resolve) inflates the accel noise, fuses vertical
  innovations limited to the gate and resets the height; :meth:`Ekf.preflight_fault` is
  what arming checks.
* **Validity** comes from the covariance: horizontal position valid while
  eph < COM_POS_FS_EPH and sqrt(P_vn + P_ve) < COM_VEL_FS_EVH and horizontal aiding is
  younger than EKF2_NOAID_TOUT. eph/epv in the Estimate are sqrt(P_nn + P_ee + eph_fix^2)
  (the receiver's correlated error, which fusing fixes as if white cannot remove) and
  sqrt(P_dd).

Between predictions :meth:`Ekf.estimate` extrapolates attitude and velocity with the
not-yet-predicted IMU increments, so the output lags the IMU by one sample, not by one
prediction period.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Final

import numpy as np

from autopilot.estimation.ekf_health import (
    BADACC_PNOISE_M_S2,
    PreflightInnovations,
    VerticalAccelCheck,
    limit_to_gate,
)
from autopilot.estimation.ekf_imu import ImuAccumulator
from autopilot.estimation.ekf_kernels import default_kernels
from autopilot.estimation.ekf_params import PARAMS, EkfParams
from autopilot.estimation.ekf_quat import exp_times_quat as _exp_times_quat
from autopilot.estimation.ekf_quat import quat_times_exp as _quat_times_exp
from autopilot.estimation.ekf_quat import quat_to_rot as _quat_to_rot
from autopilot.lib.geodesy import GeoOrigin, wrap_pi
from autopilot.lib.rotation import euler_from_quat, quat_from_euler
from autopilot.msg.estimate import Estimate, Quat, Vec3
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample

__all__ = ["PARAMS", "Ekf", "EkfParams", "EkfStatus"]

GRAVITY_M_S2: Final = 9.80665
N_STATES: Final = 16
# first index of each error-state block (one Final each: mypyc inlines them)
IP: Final = 0
IV: Final = 3
ITH: Final = 6
IBG: Final = 9
IBA: Final = 12
IBB: Final = 15

_ALIGN_SAMPLES: Final = 25
"""IMU samples averaged for the initial tilt (0.1 s at 250 Hz)."""
_GNSS_RESET_S: Final = 7.0
"""Continuous GNSS position rejection after which the filter resets to the receiver (PX4)."""
_SENSOR_TIMEOUT_S: Final = 0.5
"""A baro or mag silent for this long is unhealthy."""
_GNSS_TIMEOUT_S: Final = 1.0
_FUSION_TIMEOUT_S: Final = 5.0
"""A sensor whose every sample was rejected for this long is unhealthy."""
_TILT_VALID_RAD: Final = 0.2
_AUX_FUSION_PERIOD_US: Final = 100_000
"""Baro and mag are fused at most at 10 Hz, on the mean of the samples in between."""
_HISTORY_LEN: Final = 64
"""Predictions kept for delayed fusion (0.77 s at 83 Hz: ample for EKF2_GPS_DELAY <= 0.3 s)."""
_INIT_POS_H_SIGMA_M: Final = 100.0
_INIT_POS_D_SIGMA_M: Final = 1.0
_INIT_VEL_SIGMA_M_S: Final = 0.5
_INIT_YAW_SIGMA_RAD: Final = 0.5
_INIT_BARO_SIGMA_M: Final = 1.0
_REST_PERIOD_US: Final = 200_000
"""Zero-velocity and fake-position fusion at 5 Hz, as EKF2."""
_ZVU_VAR: Final = 0.2**2
"""EKF2's zero-velocity observation variance (m/s)^2."""
_FAKE_POS_REST_VAR: Final = 0.01**2
"""EKF2's fake-position variance at rest (0.01 m)."""


@dataclass(frozen=True, slots=True)
class EkfStatus:
    """Innovation test ratios (> 1: rejected) and aiding state, for ESTIMATOR_STATUS."""

    pos_horiz_ratio: float
    pos_vert_ratio: float
    vel_ratio: float
    hgt_ratio: float
    mag_ratio: float
    gnss_aiding: bool
    gnss_pos_rejections: int
    gnss_resets: int


class Ekf:
    """The filter. Feed samples as they arrive (``imu`` at the IMU rate, the others when
    new); read :meth:`estimate`. Nothing here reads a clock: time is the IMU's time."""

    def __init__(
        self,
        params: EkfParams,
        origin: GeoOrigin,
        init_pos_ned_m: Vec3 = (0.0, 0.0, 0.0),
        init_yaw_rad: float | None = None,
    ) -> None:
        """``init_pos_ned_m``: where the vehicle is believed to start (horizontal position is
        reset to the first usable GNSS fix anyway). ``init_yaw_rad``: None aligns heading on
        the first magnetometer sample, else starts from this heading and lets the
        magnetometer correct it."""
        self.params = params
        self.origin = origin
        self._acc = ImuAccumulator()
        self._time_us = 0
        self._align_n = 0
        self._align_sum = [0.0, 0.0, 0.0]
        self._tilt_aligned = False
        self._yaw_aligned = False
        self._init_yaw = init_yaw_rad
        self._p = list(init_pos_ned_m)
        self._v = [0.0, 0.0, 0.0]
        self._q: Quat = (1.0, 0.0, 0.0, 0.0)
        self._bg = [0.0, 0.0, 0.0]
        self._ba = [0.0, 0.0, 0.0]
        self._bb = 0.0
        self._baro_init = False
        self._P = np.zeros((N_STATES, N_STATES))
        self._kern = default_kernels()
        self._sig = [0.0] * N_STATES  # the variances (diagonal of P) as floats
        self._q_dt = -1.0
        self._q_diag = np.zeros(N_STATES)
        self._dx = np.zeros(N_STATES)
        self._n_pred = 0
        self._hist: deque[tuple[int, float, float, float, float, float, float]] = deque(
            maxlen=_HISTORY_LEN
        )
        self._gps_delay_us = round(params.gps_delay_s * 1e6)
        # aiding bookkeeping (times in us; -inf-like = never)
        never = -(10**15)
        self._gnss_aiding = False
        self._t_good_fix = never
        self._t_pos_fused = never
        self._t_hpos_fused = never
        self._t_vel_fused = never
        self._t_baro = never
        self._t_baro_fused = never
        self._t_mag = never
        self._t_mag_fused = never
        self._imu_ok = False
        self._t_baro_try = self._t_mag_try = never
        self._baro_sum = self._mag_sum = self._mag_bh_sum = 0.0
        self._baro_n = self._mag_n = 0
        self._ratios = [0.0, 0.0, 0.0, 0.0, 0.0]  # pos h, pos v, vel, hgt, mag
        self._n_pos_rej = 0
        self._n_resets = 0
        self._vacc = VerticalAccelCheck()
        self._pre = PreflightInnovations()
        self._bad_acc = False
        self._q_bad = np.zeros(N_STATES)
        self._at_rest = False
        self._t_rest_try = never
        self._fake_pos: tuple[float, float] | None = None
        self._corr_h_var = 0.0
        """Variance of the receiver's time-correlated horizontal error (its last eph^2): the
        filter follows it, fusing fixes as if white cannot average it out, so it is added
        to the reported eph."""

    # ---------------------------------------------------------------- prediction -------
    def imu(self, s: ImuSample) -> None:
        """Take one IMU sample; predicts when EKF2_PREDICT_US of increments are summed."""
        acc = self._acc
        self._imu_ok = acc.add(s)
        if not self._imu_ok:
            return
        self._time_us = s.time_us
        if not self._tilt_aligned:
            self._align(s)
            acc.clear()
            return
        if acc.dt_s >= self.params.predict_period_s:
            self._predict()

    def _align(self, s: ImuSample) -> None:
        a = s.accel_body_m_s2
        sm = self._align_sum
        sm[0] += a[0]
        sm[1] += a[1]
        sm[2] += a[2]
        self._align_n += 1
        if self._align_n < _ALIGN_SAMPLES:
            return
        ax, ay, az = (c / self._align_n for c in sm)
        roll = math.atan2(-ay, -az)
        pitch = math.atan2(ax, math.sqrt(ay * ay + az * az))
        yaw = self._init_yaw if self._init_yaw is not None else 0.0
        self._q = quat_from_euler(roll, pitch, yaw)
        self._tilt_aligned = True
        self._yaw_aligned = self._init_yaw is not None
        pr = self.params
        var = (
            [_INIT_POS_H_SIGMA_M**2] * 2
            + [_INIT_POS_D_SIGMA_M**2]
            + [_INIT_VEL_SIGMA_M_S**2] * 3
            + [pr.tilt_init_rad**2] * 2
            + [_INIT_YAW_SIGMA_RAD**2]
            + [pr.gyro_bias_init_rad_s**2] * 3
            + [pr.accel_bias_init_m_s2**2] * 3
            + [_INIT_BARO_SIGMA_M**2]
        )
        self._P = np.diag(var)
        self._sig = var

    def _process_noise(self, dt: float) -> np.ndarray:
        """The diagonal of Q for one prediction interval (cached: dt rarely changes)."""
        if dt != self._q_dt:
            pr = self.params
            q = np.zeros(N_STATES)
            q[IV : IV + 3] = (pr.accel_noise_m_s2 * dt) ** 2
            q[ITH : ITH + 3] = (pr.gyro_noise_rad_s * dt) ** 2
            q[IBG : IBG + 3] = (pr.gyro_bias_noise_rad_s2 * dt) ** 2
            q[IBA : IBA + 3] = (pr.accel_bias_noise_m_s3 * dt) ** 2
            q[IBB] = pr.baro_offset_noise_m_rt_s**2 * dt
            self._q_diag = q
            self._q_dt = dt
            self._q_bad = q.copy()
            self._q_bad[IV : IV + 3] = (BADACC_PNOISE_M_S2 * dt) ** 2
        return self._q_diag

    def _predict(self) -> None:
        acc = self._acc
        dt = acc.dt_s
        bg, ba = self._bg, self._ba
        dax, day, daz = acc.dax - bg[0] * dt, acc.day - bg[1] * dt, acc.daz - bg[2] * dt
        dvx, dvy, dvz = acc.dvx - ba[0] * dt, acc.dvy - ba[1] * dt, acc.dvz - ba[2] * dt
        clipped = acc.clipped > 0
        acc.clear()
        # rotation of the velocity increment during the interval (first order)
        dvx, dvy, dvz = (
            dvx + 0.5 * (day * dvz - daz * dvy),
            dvy + 0.5 * (daz * dvx - dax * dvz),
            dvz + 0.5 * (dax * dvy - day * dvx),
        )
        q = self._q
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = _quat_to_rot(*q)
        nx = r00 * dvx + r01 * dvy + r02 * dvz
        ny = r10 * dvx + r11 * dvy + r12 * dvz
        nz = r20 * dvx + r21 * dvy + r22 * dvz
        v, p = self._v, self._p
        v0n, v0e, v0d = v
        v[0] = v0n + nx
        v[1] = v0e + ny
        v[2] = v0d + nz + GRAVITY_M_S2 * dt
        h = 0.5 * dt
        p[0] += (v0n + v[0]) * h
        p[1] += (v0e + v[1]) * h
        p[2] += (v0d + v[2]) * h
        self._q = _quat_times_exp(q, dax, day, daz)
        # covariance: P <- F P F^T + Q (autopilot/estimation/ekf_kernels.py)
        # (in place, symmetrised, variances kept positive; returns the variances)
        # a clipped interval or a bad vertical accel: the increments are not trusted
        now = self._time_us
        qd = self._process_noise(dt)
        self._bad_acc = self._vacc.update(now, clipped, round(1.0 / self.params.predict_period_s))
        if self._bad_acc or clipped:
            qd = self._q_bad
        self._sig = self._kern.predict(
            self._P, (r00, r01, r02, r10, r11, r12, r20, r21, r22), (nx, ny, nz), dt, qd
        )
        self._n_pred += 1
        self._hist.append((now, p[0], p[1], p[2], v[0], v[1], v[2]))
        if now - self._t_rest_try >= _REST_PERIOD_US:
            self._rest_fusion(now)

    def set_at_rest(self, at_rest: bool) -> None:
        """The commander's land detector: the vehicle stands on the ground, not moving
        (PX4's vehicle_land_detected.at_rest). Enables zero-velocity fusion."""
        self._at_rest = at_rest

    def _rest_fusion(self, now: int) -> None:
        """EKF2's zero-velocity update and fake-position fusion at rest without GNSS, so that
        the solution stays where the vehicle stands instead of integrating IMU errors.

        In the air without aiding it dead-reckons as before (no fake position: EKF2 fuses one
        with EKF2_NOAID_NOISE = 10 m there, which on a moving vehicle pulled the solution
        back towards where aiding was lost, 50 m off after 15 s at 5 m/s, while its
        covariance claimed 4 m); the position is invalid after EKF2_NOAID_TOUT anyway."""
        self._t_rest_try = now
        at_rest = self._at_rest
        gnss_us = _GNSS_TIMEOUT_S * 1e6
        fused = False
        if at_rest and now - self._t_vel_fused > gnss_us:
            v = self._v
            for i in range(3):
                self._fuse((IV + i,), (1.0,), -v[i], _ZVU_VAR)
            fused = True
        if at_rest and now - self._t_hpos_fused > gnss_us:
            p = self._p
            if self._fake_pos is None:
                self._fake_pos = (p[0], p[1])  # where it stopped
            fp = self._fake_pos
            self._fuse((IP,), (1.0,), fp[0] - p[0], _FAKE_POS_REST_VAR)
            self._fuse((IP + 1,), (1.0,), fp[1] - p[1], _FAKE_POS_REST_VAR)
            fused = True
        else:
            self._fake_pos = None
        if fused:
            self._inject()

    # ---------------------------------------------------------------- fusion -----------
    def _ratio(self, i: int, nu: float, r: float, gate: float) -> float:
        return nu * nu / (gate * gate * (float(self._P[i, i]) + r))

    def _fuse(self, idx: tuple[int, ...], coef: tuple[float, ...], nu: float, r: float) -> None:
        """Scalar update with H = sum coef_k e_idx_k; the correction is summed into _dx so
        that several scalar updates see each other's effect before one injection."""
        self._kern.fuse(self._P, self._dx, idx, coef, nu, r)

    def _inject(self) -> None:
        """Add the summed error-state correction to the nominal state and clear it."""
        d = self._dx.tolist()
        p, v, bg, ba = self._p, self._v, self._bg, self._ba
        for i in range(3):
            p[i] += d[IP + i]
            v[i] += d[IV + i]
            bg[i] += d[IBG + i]
            ba[i] += d[IBA + i]
        self._bb += d[IBB]
        self._q = _exp_times_quat(d[ITH], d[ITH + 1], d[ITH + 2], self._q)
        self._dx[:] = 0.0
        self._sig = self._kern.diag(self._P)

    def _history_at(self, t_us: int) -> tuple[float, float, float, float, float, float]:
        """Position and velocity the filter had at t_us (nearest older prediction)."""
        for h in reversed(self._hist):
            if h[0] <= t_us:
                return h[1], h[2], h[3], h[4], h[5], h[6]
        if self._hist:
            h = self._hist[0]
            return h[1], h[2], h[3], h[4], h[5], h[6]
        p, v = self._p, self._v
        return p[0], p[1], p[2], v[0], v[1], v[2]

    def gnss(self, fix: GnssFix) -> None:
        """Fuse a fix (position and velocity), gated; starts GNSS aiding on the first
        usable fix by resetting horizontal position and velocity to it."""
        if not self._tilt_aligned:
            return
        pr = self.params
        n, e, d = self.origin.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m)
        vn, ve, vd = fix.vel_ned_m_s
        if not math.isfinite(n + e + d + vn + ve + vd + fix.eph_m + fix.epv_m):
            return
        if fix.fix_type < 3 or fix.satellites < pr.gps_req_sats or fix.eph_m > pr.gps_req_eph_m:
            return
        now = self._time_us
        self._t_good_fix = now
        self._corr_h_var = fix.eph_m * fix.eph_m
        sig_h = max(pr.gps_pos_noise_m, fix.eph_m)
        sig_v = max(pr.gps_pos_noise_m, fix.epv_m)
        r_h, r_v = sig_h * sig_h, sig_v * sig_v
        r_vel = pr.gps_vel_noise_m_s**2
        if not self._gnss_aiding:
            self._reset_horizontal(n, e, r_h)
            self._reset_velocity(vn, ve, vd, r_vel)
            if self._ratio(IP + 2, d - self._p[2], r_v, pr.gps_pos_gate_sd) > 1.0:
                self._reset_vertical(d, r_v)  # started far from where it was told
            self._gnss_aiding = True
            self._t_pos_fused = self._t_hpos_fused = self._t_vel_fused = now
            return
        hp = self._history_at(now - self._gps_delay_us)
        nu = (n - hp[0], e - hp[1], d - hp[2], vn - hp[3], ve - hp[4], vd - hp[5])
        g_p, g_v = pr.gps_pos_gate_sd, pr.gps_vel_gate_sd
        r_n = self._ratio(IP, nu[0], r_h, g_p)
        r_e = self._ratio(IP + 1, nu[1], r_h, g_p)
        r_d = self._ratio(IP + 2, nu[2], r_v, g_p)
        r_vel_t = max(self._ratio(IV + i, nu[3 + i], r_vel, g_v) for i in range(3))
        rh = max(r_n, r_e)
        self._ratios[0], self._ratios[1], self._ratios[2] = rh, r_d, r_vel_t
        P = self._P
        s_vd = float(P[IV + 2, IV + 2]) + r_vel
        self._vacc.on_vertical_velocity(-nu[5] / math.sqrt(s_vd), now)  # > 0: falling
        self._pre.vel_d(nu[5], now)
        bad = self._bad_acc
        if self._vacc.reset_due(now):
            # EKF2: height and its rate to the measurement (this fix is used for that only);
            # the baro offset is kept, the baro having been right all along
            self._p[2], self._v[2] = d, vd
            self._reset_states((IP + 2,), r_v)
            self._reset_states((IV + 2,), r_vel)
            self._hist.clear()
            self._t_pos_fused = self._t_vel_fused = now
            return
        fused = False
        if r_vel_t <= 1.0 or bad:
            for i in range(3):
                s_i = float(P[IV + i, IV + i]) + r_vel
                self._fuse((IV + i,), (1.0,), limit_to_gate(nu[3 + i], s_i, g_v), r_vel)
            self._t_vel_fused = now
            fused = True
        if rh <= 1.0:
            self._fuse((IP,), (1.0,), nu[0], r_h)
            self._fuse((IP + 1,), (1.0,), nu[1], r_h)
            self._t_hpos_fused = now
            fused = True
        else:
            self._n_pos_rej += 1
        d_fused = r_d <= 1.0 or bad  # a bad vertical accel: fused, limited to the gate
        if d_fused:
            s_d = float(P[IP + 2, IP + 2]) + r_v
            self._fuse((IP + 2,), (1.0,), limit_to_gate(nu[2], s_d, g_p), r_v)
        if rh <= 1.0 and d_fused:
            self._t_pos_fused = now
        if fused or d_fused:
            self._inject()
        # the receiver has been consistently "wrong" for too long: believe it (PX4)
        reset_us = _GNSS_RESET_S * 1e6
        if now - self._t_hpos_fused > reset_us:
            self._reset_horizontal(n, e, r_h)
            self._t_hpos_fused = now
            self._n_resets += 1
        if now - self._t_pos_fused > reset_us:
            self._reset_vertical(d, r_v)
            self._t_pos_fused = now
        if now - self._t_vel_fused > reset_us:
            self._reset_velocity(vn, ve, vd, r_vel)
            self._t_vel_fused = now

    def _reset_states(self, idx: tuple[int, ...], var: float) -> None:
        P = self._P
        for i in idx:
            P[i, :] = 0.0
            P[:, i] = 0.0
            P[i, i] = var
        self._sig = self._kern.diag(P)

    def _reset_horizontal(self, n: float, e: float, var: float) -> None:
        self._p[0], self._p[1] = n, e
        self._reset_states((IP, IP + 1), var)
        self._hist.clear()

    def _reset_vertical(self, d: float, var: float) -> None:
        # keep the baro consistent: measurement -d + b must not jump with the reset
        self._bb += d - self._p[2]
        self._p[2] = d
        self._reset_states((IP + 2,), var)
        self._hist.clear()

    def _reset_velocity(self, vn: float, ve: float, vd: float, var: float) -> None:
        self._v[:] = (vn, ve, vd)
        self._reset_states((IV, IV + 1, IV + 2), var)
        self._hist.clear()

    def baro(self, s: BaroSample) -> None:
        """Fuse barometric height: h_baro - h_home = -p_d + baro offset."""
        if not self._tilt_aligned or not math.isfinite(s.alt_amsl_m):
            return
        pr = self.params
        z = s.alt_amsl_m - self.origin.alt_m
        self._t_baro = self._time_us
        if not self._baro_init:
            self._bb = z + self._p[2]
            self._baro_init = True
            self._t_baro_fused = self._time_us
            return
        # average the samples of one fusion period (fusing each costs ~10 us of numpy)
        self._baro_sum += z
        self._baro_n += 1
        if self._time_us - self._t_baro_try < _AUX_FUSION_PERIOD_US:
            return
        self._t_baro_try = self._time_us
        z = self._baro_sum / self._baro_n
        self._baro_sum, self._baro_n = 0.0, 0
        nu = z - (-self._p[2] + self._bb)
        r = pr.baro_noise_m**2
        P = self._P
        s_var = float(P[IP + 2, IP + 2] + P[IBB, IBB] - 2.0 * P[IP + 2, IBB]) + r
        ratio = nu * nu / (pr.baro_gate_sd**2 * s_var)
        self._ratios[3] = ratio
        self._vacc.on_height(nu / math.sqrt(s_var), self._time_us)  # > 0: falling
        self._pre.hgt(nu, self._time_us)
        if ratio <= 1.0 or self._bad_acc:
            nu = limit_to_gate(nu, s_var, pr.baro_gate_sd)
            self._fuse((IP + 2, IBB), (-1.0, 1.0), nu, r)
            self._inject()
            self._t_baro_fused = self._time_us

    def mag(self, s: MagSample) -> None:
        """Fuse magnetic heading: the body field rotated to earth by the current attitude
        points at the declination when the heading is right."""
        if not self._tilt_aligned:
            return
        bx, by, bz = s.field_body_gauss
        if not math.isfinite(bx + by + bz):
            return
        pr = self.params
        self._t_mag = self._time_us
        if not self._yaw_aligned:
            r, pt, _ = euler_from_quat(self._q)
            self._q = quat_from_euler(r, pt, 0.0)
            mn, me = self._mag_horizontal(bx, by, bz)
            yaw = wrap_pi(pr.mag_declination_rad - math.atan2(me, mn))
            self._q = quat_from_euler(r, pt, yaw)
            self._yaw_aligned = True
            self._t_mag_fused = self._time_us
            return
        mn, me = self._mag_horizontal(bx, by, bz)
        bh = math.hypot(mn, me)
        if bh < 1e-6:
            return
        # average the innovations of one fusion period (each against the attitude then)
        self._mag_sum += wrap_pi(pr.mag_declination_rad - math.atan2(me, mn))
        self._mag_bh_sum += bh
        self._mag_n += 1
        if self._time_us - self._t_mag_try < _AUX_FUSION_PERIOD_US:
            return
        self._t_mag_try = self._time_us
        nu = self._mag_sum / self._mag_n
        bh = self._mag_bh_sum / self._mag_n
        self._mag_sum = self._mag_bh_sum = 0.0
        self._mag_n = 0
        sig = max(pr.heading_noise_rad, pr.mag_noise_gauss / bh)
        r = sig * sig
        # d(yaw)/d(dtheta) for an earth-frame rotation error (exact for any tilt)
        r00, _, _, r10, _, _, r20, _, _ = _quat_to_rot(*self._q)
        den = r00 * r00 + r10 * r10
        if den < 1e-6:  # pitched +-90 deg: heading undefined
            return
        coef = (-r00 * r20 / den, -r10 * r20 / den, 1.0)
        P = self._P
        ph = P[ITH : ITH + 3, ITH : ITH + 3] @ coef
        s_var = float(np.dot(coef, ph)) + r
        ratio = nu * nu / (pr.heading_gate_sd**2 * s_var)
        self._ratios[4] = ratio
        self._pre.yaw(nu, self._time_us)
        if ratio <= 1.0:
            self._fuse((ITH, ITH + 1, ITH + 2), coef, nu, r)
            self._inject()
            self._t_mag_fused = self._time_us

    def _mag_horizontal(self, bx: float, by: float, bz: float) -> tuple[float, float]:
        r00, r01, r02, r10, r11, r12, _, _, _ = _quat_to_rot(*self._q)
        return r00 * bx + r01 * by + r02 * bz, r10 * bx + r11 * by + r12 * bz

    # ---------------------------------------------------------------- output -----------
    @property
    def covariance(self) -> np.ndarray:
        """A copy of the 16 x 16 error covariance (order: p, v, theta, bg, ba, baro)."""
        return self._P.copy()

    @property
    def gyro_bias_rad_s(self) -> Vec3:
        b = self._bg
        return b[0], b[1], b[2]

    @property
    def accel_bias_m_s2(self) -> Vec3:
        b = self._ba
        return b[0], b[1], b[2]

    @property
    def variances(self) -> tuple[float, ...]:
        """The 16 error-state variances (diagonal of P; order as ``covariance``)."""
        return tuple(self._sig)

    def attitude_and_rates(self) -> tuple[Quat, Vec3]:
        """Attitude extrapolated over the IMU increments not yet predicted, and the
        bias-corrected body rates: what the 250 Hz inner loop needs, without building a
        full :meth:`estimate` (~1.5 us instead of ~10 us)."""
        acc = self._acc
        bg = self._bg
        g = acc.gyro
        rates = (g[0] - bg[0], g[1] - bg[1], g[2] - bg[2])
        pdt = acc.dt_s
        if pdt > 0.0:
            # q (x) (1, a/2), renormalised: first order in the rotation vector a, whose
            # angle error |a|^3 / 12 is < 1e-4 rad for |a| < 0.1 rad (5 rad/s over 20 ms)
            ax = 0.5 * (acc.dax - bg[0] * pdt)
            ay = 0.5 * (acc.day - bg[1] * pdt)
            az = 0.5 * (acc.daz - bg[2] * pdt)
            w, x, y, z = self._q
            rw = w - x * ax - y * ay - z * az
            rx = x + w * ax + y * az - z * ay
            ry = y - x * az + w * ay + z * ax
            rz = z + x * ay - y * ax + w * az
            n = 1.0 / math.sqrt(rw * rw + rx * rx + ry * ry + rz * rz)
            return (rw * n, rx * n, ry * n, rz * n), rates
        return self._q, rates

    @property
    def bad_vertical_accel(self) -> bool:
        """EKF2's bad_acc_vertical fault flag (see estimation/ekf_health.py)."""
        return self._bad_acc

    def preflight_fault(self) -> str | None:
        """Why the estimate is not fit to arm on (PX4's EKF preflight checks), or None."""
        if not (self._tilt_aligned and self._yaw_aligned):
            return "estimate not aligned"
        if self._bad_acc:
            return "vertical acceleration inconsistent (impact or clipping)"
        return self._pre.fault()

    def status(self) -> EkfStatus:
        r = self._ratios
        return EkfStatus(
            r[0], r[1], r[2], r[3], r[4], self._gnss_aiding, self._n_pos_rej, self._n_resets
        )

    def estimate(self) -> Estimate:
        """The present estimate, extrapolated over the IMU increments not yet predicted."""
        acc = self._acc
        bg, ba = self._bg, self._ba
        q = self._q
        v, p = self._v, self._p
        pdt = acc.dt_s
        if pdt > 0.0:
            dvx, dvy, dvz = acc.dvx - ba[0] * pdt, acc.dvy - ba[1] * pdt, acc.dvz - ba[2] * pdt
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = _quat_to_rot(*q)
            vel: Vec3 = (
                v[0] + r00 * dvx + r01 * dvy + r02 * dvz,
                v[1] + r10 * dvx + r11 * dvy + r12 * dvz,
                v[2] + r20 * dvx + r21 * dvy + r22 * dvz + GRAVITY_M_S2 * pdt,
            )
            h = 0.5 * pdt
            pos: Vec3 = (
                p[0] + (v[0] + vel[0]) * h,
                p[1] + (v[1] + vel[1]) * h,
                p[2] + (v[2] + vel[2]) * h,
            )
            q = _quat_times_exp(
                q, acc.dax - bg[0] * pdt, acc.day - bg[1] * pdt, acc.daz - bg[2] * pdt
            )
        else:
            vel = (v[0], v[1], v[2])
            pos = (p[0], p[1], p[2])
        roll, pitch, yaw = euler_from_quat(q)
        g, a = acc.gyro, acc.accel
        d = self._sig
        eph = math.sqrt(d[IP] + d[IP + 1] + self._corr_h_var)
        epv = math.sqrt(d[IP + 2])
        evh = math.sqrt(d[IV] + d[IV + 1])
        tilt = math.sqrt(d[ITH] + d[ITH + 1])
        now = self._time_us
        pr = self.params
        att_ok = self._tilt_aligned and self._yaw_aligned and tilt < _TILT_VALID_RAD
        aided = self._gnss_aiding and (
            now - max(self._t_hpos_fused, self._t_vel_fused) <= pr.no_aid_timeout_s * 1e6
        )
        local_ok = att_ok and aided and eph < pr.valid_eph_m and evh < pr.valid_evh_m_s
        to = _SENSOR_TIMEOUT_S * 1e6
        fo = _FUSION_TIMEOUT_S * 1e6
        go = _GNSS_TIMEOUT_S * 1e6
        est = Estimate(
            time_us=now,
            pos_ned_m=pos,
            vel_ned_m_s=vel,
            quat_wxyz=q,
            roll_rad=roll,
            pitch_rad=pitch,
            yaw_rad=yaw,
            rates_body_rad_s=(g[0] - bg[0], g[1] - bg[1], g[2] - bg[2]),
            accel_body_m_s2=(a[0] - ba[0], a[1] - ba[1], a[2] - ba[2]),
            attitude_valid=att_ok,
            local_position_valid=local_ok,
            global_position_valid=local_ok and epv < pr.valid_epv_m,
            gyro_healthy=self._imu_ok,
            accel_healthy=self._imu_ok,
            mag_healthy=now - self._t_mag <= to and now - self._t_mag_fused <= fo,
            baro_healthy=now - self._t_baro <= to and now - self._t_baro_fused <= fo,
            gps_healthy=now - self._t_good_fix <= go and now - self._t_hpos_fused <= go,
            eph_m=eph,
            epv_m=epv,
        )
        return est
