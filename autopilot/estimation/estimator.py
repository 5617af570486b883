"""The vehicle's state estimator: the navigation EKF, fed with sensor messages only.

:class:`NavEstimator` is what the vehicle flies on. It feeds every IMU sample, GNSS fix,
baro and mag sample to :class:`autopilot.estimation.ekf.Ekf` and hands out its
:class:`~autopilot.msg.estimate.Estimate`. It takes no ground truth: SYS_EST_TRUTH = 1
(fly on truth) is an override the composition root puts in its place
(autopilot/sitl/truth_override.py).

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

from autopilot.estimation.ekf import Ekf, EkfStatus
from autopilot.msg.estimate import AttitudeRates, Estimate, Quat, Vec3
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample


def inner_view(quat_wxyz: Quat, rates_body_rad_s: Vec3) -> AttitudeRates:
    """Attitude and body rates only, for the inner (attitude + rate) loop, which reads
    nothing else (ControlCascade.update_inner); it has no other field. Costs a fraction of
    a full estimate's ~20 fields."""
    return AttitudeRates(quat_wxyz, rates_body_rad_s)


class NavEstimator:
    """The estimator the control cascade flies on: the EKF and the Estimate it gives."""

    __slots__ = ("_cached", "_fresh", "ekf")

    def __init__(self, ekf: Ekf) -> None:
        self.ekf = ekf
        self._cached: Estimate | None = None
        self._fresh = False
        """_cached was built after the last change of the filter's inputs."""

    def advance(self, time_us: int, imu: ImuSample) -> None:
        """One fast tick: the IMU sample to the EKF (``time_us`` is the sample's tick)."""
        self.ekf.imu(imu)
        self._fresh = False

    def on_gnss(self, fix: GnssFix) -> None:
        """A fix from the receiver (on its arrival tick, after :meth:`advance`)."""
        self.ekf.gnss(fix)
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
        est = self.ekf.estimate()
        self._cached = est
        self._fresh = True
        return est

    def latest(self) -> Estimate:
        """The last Estimate built (by the outer loop, at most one outer period old), for
        telemetry and commands: rebuilding the EKF's ~10 us Estimate for every telemetry
        tick between outer ticks would cost more than the estimate is worth."""
        est = self._cached
        return est if est is not None else self.current()

    def inner(self) -> AttitudeRates:
        """Attitude and rates for the inner loop: the EKF's extrapolated attitude and
        bias-corrected gyro."""
        q, rates = self.ekf.attitude_and_rates()
        return inner_view(q, rates)

    def set_at_rest(self, at_rest: bool) -> None:
        """The commander's land detector says the vehicle stands still on the ground."""
        self.ekf.set_at_rest(at_rest)

    def preflight_fault(self) -> str | None:
        """Why the estimate is not fit to arm on, or None (PX4's EKF preflight checks)."""
        return self.ekf.preflight_fault()

    def status(self) -> EkfStatus:
        """The EKF's innovation ratios and aiding state."""
        return self.ekf.status()

    def variances(self) -> tuple[float, ...]:
        """The EKF's error-state variances."""
        return self.ekf.variances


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
