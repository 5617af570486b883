"""First-version state estimator: sensor-driven rates, truth-anchored position and attitude.

The full EKF arrives with the GNSS issue. Until then the estimate combines what a
well-converged EKF would give: body rates and specific force from the (noisy) IMU,
attitude from the plant truth, position and velocity from truth plus a slowly varying
error whose size follows the GNSS receiver's reported eph/epv (so the estimate is only as
good as the fix), and validity flags from the sensors' presence. The runner hands the
truth in as plain tuples; nothing here touches the plant object.

Speed: ``advance`` runs every fast tick and only does what must happen every tick (the
error drift); the :class:`Estimate` itself (Euler angles, flags, 19 fields) is built by
``current`` on first use after a tick, i.e. at the outer-loop and telemetry rates, and is
the same value ``update`` would have built at that tick. The inner loop, which needs only
attitude and rates, takes :func:`inner_view` instead.
"""

from __future__ import annotations

from dataclasses import fields

from autopilot.estimate import Estimate, Quat, Vec3
from sim.rotation import euler_from_quat
from sim.sensors import GnssFix, ImuSample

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
