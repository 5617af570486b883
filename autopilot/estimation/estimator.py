"""The vehicle's state estimator: the navigation EKF, or ground truth on request.

:class:`NavEstimator` is what the vehicle flies on. It feeds every IMU sample, GNSS fix,
baro and mag sample to :class:`autopilot.estimation.ekf.Ekf` and hands out its
:class:`~autopilot.msg.estimate.Estimate`. With SYS_EST_TRUTH = 1 (like ArduPilot's
AHRS_EKF_TYPE = 10) the Estimate is ground truth instead (:class:`TruthAnchoredEstimator`
with ``use_truth``: truth position, velocity and attitude, IMU rates, validity from the
receiver's fix); the EKF keeps running so that switching back is seamless.

Speed: ``advance`` runs every fast tick and does only what must happen every tick (the
EKF's IMU accumulation, a prediction every EKF2_PREDICT_US); the Estimate itself (~20
fields) is built by ``current`` on first use after a tick, i.e. at the outer-loop and
telemetry rates. The inner loop, which needs only attitude and rates, takes
:meth:`NavEstimator.inner` (an :func:`inner_view`) instead.

:class:`DragWindEstimator` estimates the horizontal wind from the estimate alone (the EKF
has no wind states), for WIND_COV.
"""

from __future__ import annotations

import math
from dataclasses import fields

from autopilot.estimation.ekf import Ekf, EkfStatus
from autopilot.lib.rotation import euler_from_quat
from autopilot.msg.estimate import Estimate, Quat, Vec3
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample

# A converged EKF position error tracks the GNSS error with a long time constant;
# 30 % of eph with a 5 s correlation time is what PX4 SITL logs show for a u-blox-like fix.
_POS_ERR_FRACTION = 0.3
_DRIFT_PER_TICK = 0.0008  # first-order drift toward the target error (~5 s at 250 Hz)

# slot setters of the frozen dataclass: building through them skips the frozen __init__'s
# object.__setattr__ per field (~5 us for 19 fields -> ~1.5 us)
_SET = {f.name: getattr(Estimate, f.name).__set__ for f in fields(Estimate)}
_SET_QUAT = _SET["quat_wxyz"]
_SET_RATES = _SET["rates_body_rad_s"]
(_S_T, _S_POS, _S_VEL, _S_Q, _S_ROLL, _S_PITCH, _S_YAW, _S_RATES, _S_ACC, _S_ATT_OK, _S_LOC_OK,
 _S_GLO_OK, _S_GYRO_OK, _S_ACC_OK, _S_MAG_OK, _S_BARO_OK, _S_GPS_OK, _S_EPH,
 _S_EPV) = _SET.values()  # fmt: skip
_new = object.__new__


def inner_view(quat_wxyz: Quat, rates_body_rad_s: Vec3) -> Estimate:
    """An Estimate carrying only attitude and body rates, for the inner (attitude + rate)
    loop, which reads nothing else (ControlCascade.update_inner); reading any other field
    raises AttributeError. Costs ~0.3 us instead of a full estimate's ~3 us."""
    e = _new(Estimate)
    _SET_QUAT(e, quat_wxyz)
    _SET_RATES(e, rates_body_rad_s)
    return e


class TruthAnchoredEstimator:
    """Builds :class:`Estimate` from truth plus sensor data; ``use_truth`` removes the error."""

    __slots__ = (
        "_cached",
        "_err_ned_m",
        "_err_target_m",
        "_fix_at",
        "_gnss",
        "_gnss_time_at",
        "_gnss_time_us",
        "_imu",
        "_pos",
        "_quat",
        "_time_us",
        "_vel",
        "use_truth",
    )

    def __init__(self, use_truth: bool = False) -> None:
        self.use_truth = use_truth
        self._gnss: GnssFix | None = None
        self._gnss_time_us = -1
        self._err_ned_m = (0.0, 0.0, 0.0)
        self._err_target_m = (0.0, 0.0, 0.0)
        self._cached: Estimate | None = None
        self._time_us = -1
        self._imu: ImuSample | None = None
        self._pos: Vec3 = (0.0, 0.0, 0.0)
        self._vel: Vec3 = (0.0, 0.0, 0.0)
        self._quat: Quat = (1.0, 0.0, 0.0, 0.0)
        self._fix_at: GnssFix | None = None
        self._gnss_time_at = -1

    def on_gnss(
        self,
        fix: GnssFix,
        truth_pos_ned_m: tuple[float, float, float],
        fix_pos_ned_m: tuple[float, float, float],
    ) -> None:
        """Take a new fix: the estimate's error drifts toward a fraction of the fix error."""
        self._gnss = fix
        self._gnss_time_us = fix.time_us
        if fix.fix_type >= 3:
            k = _POS_ERR_FRACTION
            self._err_target_m = (
                k * (fix_pos_ned_m[0] - truth_pos_ned_m[0]),
                k * (fix_pos_ned_m[1] - truth_pos_ned_m[1]),
                k * (fix_pos_ned_m[2] - truth_pos_ned_m[2]),
            )

    def advance(
        self,
        time_us: int,
        imu: ImuSample,
        truth_pos_ned_m: Vec3,
        truth_vel_ned_m_s: Vec3,
        truth_quat_wxyz: Quat,
    ) -> None:
        """One control tick: drift the position error and remember the inputs; the
        Estimate of this tick is built by :meth:`current` when someone asks for it."""
        if self.use_truth:
            self._pos = truth_pos_ned_m
        else:
            a = _DRIFT_PER_TICK
            e = self._err_ned_m
            t = self._err_target_m
            e = (e[0] + a * (t[0] - e[0]), e[1] + a * (t[1] - e[1]), e[2] + a * (t[2] - e[2]))
            self._err_ned_m = e
            self._pos = (
                truth_pos_ned_m[0] + e[0],
                truth_pos_ned_m[1] + e[1],
                truth_pos_ned_m[2] + e[2],
            )
        self._time_us = time_us
        self._imu = imu
        self._vel = truth_vel_ned_m_s
        self._quat = truth_quat_wxyz
        self._fix_at = self._gnss
        self._gnss_time_at = self._gnss_time_us
        self._cached = None

    def current(self) -> Estimate:
        """The Estimate of the last :meth:`advance` (built once, then cached)."""
        est = self._cached
        if est is not None:
            return est
        imu = self._imu
        if imu is None:
            raise RuntimeError("current() before the first advance()")
        fix = self._fix_at
        time_us = self._time_us
        gnss_ok = fix is not None and fix.fix_type >= 3 and time_us - self._gnss_time_at < 500_000
        quat = self._quat
        roll, pitch, yaw = euler_from_quat(quat)
        eph = fix.eph_m * _POS_ERR_FRACTION if fix is not None else 99.0
        epv = fix.epv_m * _POS_ERR_FRACTION if fix is not None else 99.0
        est = _new(Estimate)
        _S_T(est, time_us)
        _S_POS(est, self._pos)
        _S_VEL(est, self._vel)
        _S_Q(est, quat)
        _S_ROLL(est, roll)
        _S_PITCH(est, pitch)
        _S_YAW(est, yaw)
        _S_RATES(est, imu.gyro_rad_s)
        _S_ACC(est, imu.accel_body_m_s2)
        _S_ATT_OK(est, True)
        _S_LOC_OK(est, gnss_ok)
        _S_GLO_OK(est, gnss_ok)
        _S_GYRO_OK(est, True)
        _S_ACC_OK(est, True)
        _S_MAG_OK(est, True)
        _S_BARO_OK(est, True)
        _S_GPS_OK(est, gnss_ok)
        _S_EPH(est, max(eph, 0.01))
        _S_EPV(est, max(epv, 0.01))
        self._cached = est
        return est

    def update(
        self,
        time_us: int,
        imu: ImuSample,
        truth_pos_ned_m: tuple[float, float, float],
        truth_vel_ned_m_s: tuple[float, float, float],
        truth_quat_wxyz: tuple[float, float, float, float],
    ) -> Estimate:
        """:meth:`advance` then :meth:`current`: one full estimate per call."""
        self.advance(time_us, imu, truth_pos_ned_m, truth_vel_ned_m_s, truth_quat_wxyz)
        return self.current()


class NavEstimator:
    """The estimator the control cascade flies on: the EKF, or truth when ``use_truth``.

    A change of ``use_truth`` takes effect at the next :meth:`advance` (the truth path is
    only advanced while selected)."""

    __slots__ = ("_cached", "_fresh", "_truth_on", "ekf", "truth", "use_truth")

    def __init__(self, ekf: Ekf, use_truth: bool = False) -> None:
        self.ekf = ekf
        self.truth = TruthAnchoredEstimator(use_truth=True)
        self.use_truth = use_truth
        self._truth_on = False
        """The mode of the last advance (what current() and inner() serve)."""
        self._cached: Estimate | None = None
        self._fresh = False
        """_cached was built after the last change of the filter's inputs."""

    def advance(
        self, time_us: int, imu: ImuSample, truth_pos_ned_m: Vec3, truth_vel_ned_m_s: Vec3,
        truth_quat_wxyz: Quat,
    ) -> None:  # fmt: skip
        """One fast tick: the IMU sample to the EKF (and the truth, when selected)."""
        self.ekf.imu(imu)
        on = self.use_truth
        self._truth_on = on
        if on:
            self.truth.advance(time_us, imu, truth_pos_ned_m, truth_vel_ned_m_s, truth_quat_wxyz)
        self._fresh = False

    def on_gnss(self, fix: GnssFix, truth_pos_ned_m: Vec3) -> None:
        """A fix from the receiver (on its arrival tick, after :meth:`advance`)."""
        self.ekf.gnss(fix)
        self.truth.on_gnss(fix, truth_pos_ned_m, truth_pos_ned_m)
        self._fresh = False

    def on_baro(self, s: BaroSample) -> None:
        self.ekf.baro(s)
        self._fresh = False

    def on_mag(self, s: MagSample) -> None:
        self.ekf.mag(s)
        self._fresh = False

    def current(self) -> Estimate:
        """The Estimate of this tick (built once, then cached): what the outer loop reads."""
        if self._fresh and self._cached is not None:
            return self._cached
        est = self.truth.current() if self._truth_on else self.ekf.estimate()
        self._cached = est
        self._fresh = True
        return est

    def latest(self) -> Estimate:
        """The last Estimate built (by the outer loop, at most one outer period old), for
        telemetry and commands: rebuilding the EKF's ~10 us Estimate for every telemetry
        tick between outer ticks would cost more than the estimate is worth."""
        est = self._cached
        return est if est is not None else self.current()

    def inner(self, truth_quat_wxyz: Quat, gyro_rad_s: Vec3) -> Estimate:
        """Attitude and rates for the inner loop: the EKF's (extrapolated attitude,
        bias-corrected gyro), or truth attitude and raw gyro in truth mode."""
        if self._truth_on:
            return inner_view(truth_quat_wxyz, gyro_rad_s)
        q, rates = self.ekf.attitude_and_rates()
        return inner_view(q, rates)

    def status(self) -> EkfStatus | None:
        """The EKF's innovation ratios and aiding state (None in truth mode)."""
        return None if self._truth_on else self.ekf.status()

    def variances(self) -> tuple[float, ...] | None:
        """The EKF's error-state variances (None in truth mode)."""
        return None if self._truth_on else self.ekf.variances


class DragWindEstimator:
    """Horizontal wind from the estimate: a multirotor's linear drag makes the body-frame
    horizontal specific force -(aT/m) times the air-relative velocity (thesis eq. 2.29;
    thrust is along body z only), so air velocity = -accel_xy m / aT, and wind = ground
    velocity - air velocity (PX4's EKF2 fuses the same relation with EKF2_MCOEF).

    Vertical wind is not observable this way and is taken as zero. The raw estimate is
    low-passed with ``tau_s``; ``accuracy`` is its 1-sigma (the low-passed raw scatter plus
    the velocity estimate's uncertainty), ``variability`` the RMS of the raw estimate
    about the low-passed one (turbulence plus accelerometer noise). Only airborne samples
    count; on the ground there is no estimate (:attr:`valid` false)."""

    __slots__ = ("_a", "_k", "_n", "_tau_s", "_var_e", "_var_n", "valid", "wind_ned_m_s")

    def __init__(self, drag_over_mass_1_s: float, tau_s: float = 5.0) -> None:
        if not drag_over_mass_1_s > 0.0:
            raise ValueError("DragWindEstimator needs a positive drag coefficient aT/m")
        self._k = drag_over_mass_1_s
        self._tau_s = tau_s
        self.wind_ned_m_s: Vec3 = (0.0, 0.0, 0.0)
        self._var_n = self._var_e = 0.0
        self._n = 0
        self._a = 1.0
        self.valid = False

    def update(self, est: Estimate, airborne: bool, dt_s: float) -> None:
        if not airborne or not est.local_position_valid:
            self.valid = False
            self._n = 0
            return
        w, x, y, z = est.quat_wxyz
        r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
        r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
        r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        vn, ve, vd = est.vel_ned_m_s
        ax, ay, _ = est.accel_body_m_s2
        k = self._k
        # wind in body axes: ground velocity (R^T v) minus air velocity (-a / k)
        wx = r00 * vn + r10 * ve + r20 * vd + ax / k
        wy = r01 * vn + r11 * ve + r21 * vd + ay / k
        if abs(r22) < 0.2:  # tilted past ~78 degrees: no usable horizontal relation
            return
        wz = -(r20 * wx + r21 * wy) / r22  # body z chosen so the wind has no vertical part
        raw_n = r00 * wx + r01 * wy + r02 * wz
        raw_e = r10 * wx + r11 * wy + r12 * wz
        if self._n == 0:
            self.wind_ned_m_s = (raw_n, raw_e, 0.0)
            self._var_n = self._var_e = 0.0
        a = min(1.0, dt_s / self._tau_s) if self._n > 0 else 1.0
        fn, fe, _ = self.wind_ned_m_s
        dn, de = raw_n - fn, raw_e - fe
        self.wind_ned_m_s = (fn + a * dn, fe + a * de, 0.0)
        self._var_n += a * (dn * dn - self._var_n)
        self._var_e += a * (de * de - self._var_e)
        self._n += 1
        self._a = a
        # settled after a few time constants (before that the low-pass still moves)
        self.valid = self._n * dt_s >= self._tau_s

    @property
    def variability_m_s(self) -> float:
        """RMS of the raw estimate about the low-passed one (horizontal)."""
        return math.sqrt(self._var_n + self._var_e)

    def accuracy_m_s(self, evh_m_s: float) -> float:
        """1-sigma of the low-passed estimate: an EWMA of factor a = dt/tau over white
        scatter of variance s^2 has variance s^2 a / (2 - a); plus the velocity's own."""
        a = self._a
        return math.sqrt((self._var_n + self._var_e) * a / (2.0 - a) + evh_m_s * evh_m_s)
