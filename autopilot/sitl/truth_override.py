"""SYS_EST_TRUTH = 1: the composition root replaces the estimate the stack flies on with truth.

The flight stack's estimator (:class:`~autopilot.estimation.estimator.NavEstimator`) never
sees the true state. Like ArduPilot's AHRS_EKF_TYPE = 10, SYS_EST_TRUTH = 1 flies on
ground truth instead: the vehicle swaps :class:`TruthOverride` in for the NavEstimator the
control loops fly on (``Vehicle.estimator``), and swaps it out again when the parameter
goes back to 0. While in, the Estimate is truth position, velocity and attitude, the IMU's
rates and specific force, validity from the receiver's fix (:class:`TruthAnchoredEstimator`
with ``use_truth``), and the inner loop gets truth attitude with the raw gyro. The EKF
keeps running underneath, so switching back is seamless. With SYS_EST_TRUTH = 0 nothing
here runs: the vehicle calls the NavEstimator directly.

:class:`TruthAnchoredEstimator` without ``use_truth`` is a cheap stand-in for a converged
estimator (truth plus a position error that follows a fraction of the GNSS error), for
tests and tools that need an estimate without an EKF.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final

from autopilot.estimation.ekf import Ekf, EkfStatus
from autopilot.estimation.estimator import NavEstimator, inner_view
from autopilot.lib.rotation import euler_from_quat
from autopilot.msg.estimate import AttitudeRates, Estimate, Quat, Vec3
from autopilot.msg.sensors import BaroSample, GnssFix, ImuSample, MagSample
from sim.plant import PlantState

# A converged EKF position error tracks the GNSS error with a long time constant;
# 30 % of eph with a 5 s correlation time is what PX4 SITL logs show for a u-blox-like fix.
_POS_ERR_FRACTION: Final = 0.3
_DRIFT_PER_TICK: Final = 0.0008  # first-order drift toward the target error (~5 s at 250 Hz)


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
        est = Estimate(
            time_us=time_us,
            pos_ned_m=self._pos,
            vel_ned_m_s=self._vel,
            quat_wxyz=quat,
            roll_rad=roll,
            pitch_rad=pitch,
            yaw_rad=yaw,
            rates_body_rad_s=imu.gyro_rad_s,
            accel_body_m_s2=imu.accel_body_m_s2,
            attitude_valid=True,
            local_position_valid=gnss_ok,
            global_position_valid=gnss_ok,
            gyro_healthy=True,
            accel_healthy=True,
            mag_healthy=True,
            baro_healthy=True,
            gps_healthy=gnss_ok,
            eph_m=max(eph, 0.01),
            epv_m=max(epv, 0.01),
        )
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


class TruthOverride:
    """The estimator interface of :class:`NavEstimator`, serving truth (SYS_EST_TRUTH = 1).

    Every sensor sample still goes to the NavEstimator (its EKF keeps running); the
    Estimate and the inner loop's attitude come from ``plant()``, the simulated state of
    the current tick. Swap it in with :meth:`activate`, which makes it serve truth at once
    (the next tick flies on it); swap the NavEstimator back in to leave."""

    __slots__ = ("_imu", "_latest", "_plant", "_quat", "_truth", "nav")

    def __init__(self, nav: NavEstimator, plant: Callable[[], PlantState]) -> None:
        self.nav = nav
        self._plant = plant
        self._truth = TruthAnchoredEstimator(use_truth=True)
        self._imu: ImuSample | None = None
        self._quat: Quat = (1.0, 0.0, 0.0, 0.0)
        self._latest: Estimate | None = None

    @property
    def ekf(self) -> Ekf:
        """The EKF still running underneath (for diagnostics)."""
        return self.nav.ekf

    def activate(self, time_us: int, imu: ImuSample, last_fix: GnssFix | None) -> None:
        """Start serving truth now: the state of the last tick, the receiver's last fix."""
        if last_fix is not None:
            p = self._plant().pos_ned_m
            self._truth.on_gnss(last_fix, p, p)
        self._latest = None
        self._advance_truth(time_us, imu)

    def _advance_truth(self, time_us: int, imu: ImuSample) -> None:
        s = self._plant()
        self._imu = imu
        self._quat = s.quat_wxyz
        self._truth.advance(time_us, imu, s.pos_ned_m, s.vel_ned_m_s, s.quat_wxyz)

    def advance(self, time_us: int, imu: ImuSample) -> None:
        """One fast tick: the IMU sample to the EKF, the tick's truth to the estimate."""
        self.nav.advance(time_us, imu)
        self._advance_truth(time_us, imu)

    def on_gnss(self, fix: GnssFix) -> None:
        """A fix: to the EKF, and its validity and accuracy to the truth estimate."""
        self.nav.on_gnss(fix)
        p = self._plant().pos_ned_m
        self._truth.on_gnss(fix, p, p)

    def on_baro(self, s: BaroSample) -> None:
        self.nav.on_baro(s)

    def on_mag(self, s: MagSample) -> None:
        self.nav.on_mag(s)

    def current(self) -> Estimate:
        """Truth at the last tick (built once per tick)."""
        est = self._truth.current()
        self._latest = est
        return est

    def latest(self) -> Estimate:
        """The last Estimate built (see :meth:`NavEstimator.latest`)."""
        est = self._latest
        return est if est is not None else self.current()

    def inner(self) -> AttitudeRates:
        """Truth attitude and the raw gyro, for the inner loop."""
        imu = self._imu
        if imu is None:
            raise RuntimeError("inner() before the first advance()")
        return inner_view(self._quat, imu.gyro_rad_s)

    def status(self) -> EkfStatus | None:
        """None: the stack does not fly on the EKF, so it reports no innovations."""
        return None

    def variances(self) -> tuple[float, ...] | None:
        """None, as :meth:`status`."""
        return None
