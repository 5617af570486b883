"""First-version state estimator: sensor-driven rates, truth-anchored position and attitude.

The full EKF arrives with the GNSS issue. Until then the estimate combines what a
well-converged EKF would give: body rates and specific force from the (noisy) IMU,
attitude from the plant truth, position and velocity from truth plus a slowly varying
error whose size follows the GNSS receiver's reported eph/epv (so the estimate is only as
good as the fix), and validity flags from the sensors' presence. The runner hands the
truth in as plain tuples; nothing here touches the plant object.
"""

from __future__ import annotations

from autopilot.estimate import Estimate
from sim.rotation import euler_from_quat
from sim.sensors import GnssFix, ImuSample

# A converged EKF position error tracks the GNSS error with a long time constant;
# 30 % of eph with a 5 s correlation time is what PX4 SITL logs show for a u-blox-like fix.
_POS_ERR_FRACTION = 0.3


class TruthAnchoredEstimator:
    """Builds :class:`Estimate` from truth plus sensor data; ``use_truth`` removes the error."""

    def __init__(self, use_truth: bool = False) -> None:
        self.use_truth = use_truth
        self._gnss: GnssFix | None = None
        self._gnss_time_us = -1
        self._err_ned_m = (0.0, 0.0, 0.0)
        self._err_target_m = (0.0, 0.0, 0.0)

    def on_gnss(self, fix: GnssFix, truth_pos_ned_m: tuple[float, float, float],
                fix_pos_ned_m: tuple[float, float, float]) -> None:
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

    def update(
        self,
        time_us: int,
        imu: ImuSample,
        truth_pos_ned_m: tuple[float, float, float],
        truth_vel_ned_m_s: tuple[float, float, float],
        truth_quat_wxyz: tuple[float, float, float, float],
    ) -> Estimate:
        """One estimate per control tick (cheap: a handful of float operations)."""
        fix = self._gnss
        gnss_ok = fix is not None and fix.fix_type >= 3 and time_us - self._gnss_time_us < 500_000
        if self.use_truth:
            pos = truth_pos_ned_m
        else:
            # first-order drift toward the target error (time constant ~5 s at 250 Hz)
            a = 0.0008
            e = self._err_ned_m
            t = self._err_target_m
            e = (e[0] + a * (t[0] - e[0]), e[1] + a * (t[1] - e[1]), e[2] + a * (t[2] - e[2]))
            self._err_ned_m = e
            pos = (truth_pos_ned_m[0] + e[0], truth_pos_ned_m[1] + e[1], truth_pos_ned_m[2] + e[2])
        roll, pitch, yaw = euler_from_quat(truth_quat_wxyz)
        eph = fix.eph_m * _POS_ERR_FRACTION if fix is not None else 99.0
        epv = fix.epv_m * _POS_ERR_FRACTION if fix is not None else 99.0
        return Estimate(
            time_us,
            pos,
            truth_vel_ned_m_s,
            truth_quat_wxyz,
            roll,
            pitch,
            yaw,
            imu.gyro_rad_s,
            imu.accel_body_m_s2,
            True,
            gnss_ok,
            gnss_ok,
            True,
            True,
            True,
            True,
            gnss_ok,
            max(eph, 0.01),
            max(epv, 0.01),
        )
