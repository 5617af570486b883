"""Parameters of the navigation EKF (estimation/ekf.py): PX4 EKF2 names, meanings and defaults.

Noise parameters follow PX4's conventions so PX4 tunings carry over: the IMU noises are
per-sample standard deviations applied to the prediction interval (variance added per
prediction = (noise x dt)^2, as in PX4's ``predictCovariance``), the measurement noises are
standard deviations, and the gates are in standard deviations of the innovation.

The validity thresholds COM_POS_FS_EPH / COM_VEL_FS_EVH are PX4 *commander* parameters; they
live here because the EKF turns its covariance into the Estimate's validity flags. The
commander should read them from this module rather than declare them again.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.params.registry import ParamDef

PARAMS: tuple[ParamDef, ...] = (
    # --- prediction -------------------------------------------------------------------
    ParamDef("EKF2_PREDICT_US", 20000, 1000, 50000, "us",
             "EKF prediction period; IMU samples are summed over it (PX4 default 10000)",
             True),
    ParamDef("EKF2_GYR_NOISE", 0.015, 0.0001, 0.1, "rad/s",
             "Rate gyro noise for covariance prediction"),
    ParamDef("EKF2_ACC_NOISE", 0.35, 0.01, 1.0, "m/s^2",
             "Accelerometer noise for covariance prediction"),
    ParamDef("EKF2_GYR_B_NOISE", 0.001, 0.0, 0.01, "rad/s^2",
             "Process noise for the IMU rate gyro bias"),
    ParamDef("EKF2_ACC_B_NOISE", 0.003, 0.0, 0.01, "m/s^3",
             "Process noise for the IMU accelerometer bias"),
    ParamDef("EKF2_BAR_B_NOISE", 0.01, 0.0, 0.1, "m/sqrt(s)",
             "Random walk of the baro offset state (hexsitl name; PX4 estimates it apart)"),
    # --- initial uncertainty ----------------------------------------------------------
    ParamDef("EKF2_GBIAS_INIT", 0.1, 0.0, 0.2, "rad/s", "1-sigma initial gyro bias uncertainty"),
    ParamDef("EKF2_ABIAS_INIT", 0.2, 0.0, 0.5, "m/s^2",
             "1-sigma initial accelerometer bias uncertainty"),
    ParamDef("EKF2_ANGERR_INIT", 0.1, 0.0, 0.5, "rad",
             "1-sigma tilt error after initial alignment"),
    # --- GNSS -------------------------------------------------------------------------
    ParamDef("EKF2_GPS_P_NOISE", 0.5, 0.01, 10.0, "m",
             "Lower limit of the GNSS position observation noise (receiver eph used if larger)"),
    ParamDef("EKF2_GPS_V_NOISE", 0.3, 0.01, 5.0, "m/s", "GNSS velocity observation noise"),
    ParamDef("EKF2_GPS_P_GATE", 5.0, 1.0, 10.0, "SD", "Gate size for GNSS position fusion"),
    ParamDef("EKF2_GPS_V_GATE", 5.0, 1.0, 10.0, "SD", "Gate size for GNSS velocity fusion"),
    ParamDef("EKF2_GPS_DELAY", 110.0, 0.0, 300.0, "ms",
             "GNSS measurement delay relative to IMU measurements"),
    ParamDef("EKF2_REQ_EPH", 3.0, 2.0, 100.0, "m",
             "Required GNSS EPH to start and keep using a fix"),
    ParamDef("EKF2_REQ_NSATS", 6, 4, 12, "", "Required satellite count to use a fix", True),
    # --- barometer --------------------------------------------------------------------
    ParamDef("EKF2_BARO_NOISE", 3.5, 0.01, 15.0, "m", "Barometric altitude measurement noise"),
    ParamDef("EKF2_BARO_GATE", 5.0, 1.0, 10.0, "SD", "Gate size for barometric height fusion"),
    # --- magnetometer -----------------------------------------------------------------
    ParamDef("EKF2_MAG_NOISE", 0.05, 0.001, 1.0, "gauss",
             "Magnetometer noise; over the horizontal field it bounds the heading noise"),
    ParamDef("EKF2_HEAD_NOISE", 0.3, 0.01, 1.0, "rad",
             "Lower limit of the magnetic heading observation noise"),
    ParamDef("EKF2_HDG_GATE", 2.6, 1.0, 10.0, "SD", "Gate size for magnetic heading fusion"),
    ParamDef("EKF2_MAG_DECL", 3.0, -180.0, 180.0, "deg",
             "Magnetic declination at home (hexsitl default: the sensor model's)"),
    # --- validity ---------------------------------------------------------------------
    ParamDef("EKF2_NOAID_TOUT", 5000000, 500000, 10000000, "us",
             "Dead-reckoning time after which the horizontal solution is invalid", True),
    ParamDef("COM_POS_FS_EPH", 5.0, 0.0, 1000.0, "m",
             "Horizontal position is valid while sqrt(P_nn + P_ee) is below this"),
    ParamDef("COM_POS_FS_EPV", 10.0, 0.0, 1000.0, "m",
             "Vertical position is valid while sqrt(P_dd) is below this"),
    ParamDef("COM_VEL_FS_EVH", 1.0, 0.0, 100.0, "m/s",
             "Horizontal velocity is valid while sqrt(P_vn + P_ve) is below this"),
)  # fmt: skip

_DEFAULTS = {d.name: d.default for d in PARAMS}


@dataclass(frozen=True, slots=True)
class EkfParams:
    """The EKF's tunables in SI units (built from the parameter registry's values)."""

    predict_period_s: float = 0.02
    gyro_noise_rad_s: float = 0.015
    accel_noise_m_s2: float = 0.35
    gyro_bias_noise_rad_s2: float = 0.001
    accel_bias_noise_m_s3: float = 0.003
    baro_offset_noise_m_rt_s: float = 0.01
    """Random walk density: variance grows by noise^2 x dt."""
    gyro_bias_init_rad_s: float = 0.1
    accel_bias_init_m_s2: float = 0.2
    tilt_init_rad: float = 0.1
    gps_pos_noise_m: float = 0.5
    gps_vel_noise_m_s: float = 0.3
    gps_pos_gate_sd: float = 5.0
    gps_vel_gate_sd: float = 5.0
    gps_delay_s: float = 0.11
    gps_req_eph_m: float = 3.0
    gps_req_sats: int = 6
    baro_noise_m: float = 3.5
    baro_gate_sd: float = 5.0
    mag_noise_gauss: float = 0.05
    heading_noise_rad: float = 0.3
    heading_gate_sd: float = 2.6
    mag_declination_rad: float = math.radians(3.0)
    no_aid_timeout_s: float = 5.0
    valid_eph_m: float = 5.0
    valid_epv_m: float = 10.0
    valid_evh_m_s: float = 1.0

    @classmethod
    def from_params(cls, get: Callable[[str], float]) -> EkfParams:
        """Build from a lookup by parameter name (``ParamStore.get``)."""
        return cls(
            predict_period_s=get("EKF2_PREDICT_US") * 1e-6,
            gyro_noise_rad_s=get("EKF2_GYR_NOISE"),
            accel_noise_m_s2=get("EKF2_ACC_NOISE"),
            gyro_bias_noise_rad_s2=get("EKF2_GYR_B_NOISE"),
            accel_bias_noise_m_s3=get("EKF2_ACC_B_NOISE"),
            baro_offset_noise_m_rt_s=get("EKF2_BAR_B_NOISE"),
            gyro_bias_init_rad_s=get("EKF2_GBIAS_INIT"),
            accel_bias_init_m_s2=get("EKF2_ABIAS_INIT"),
            tilt_init_rad=get("EKF2_ANGERR_INIT"),
            gps_pos_noise_m=get("EKF2_GPS_P_NOISE"),
            gps_vel_noise_m_s=get("EKF2_GPS_V_NOISE"),
            gps_pos_gate_sd=get("EKF2_GPS_P_GATE"),
            gps_vel_gate_sd=get("EKF2_GPS_V_GATE"),
            gps_delay_s=get("EKF2_GPS_DELAY") * 1e-3,
            gps_req_eph_m=get("EKF2_REQ_EPH"),
            gps_req_sats=round(get("EKF2_REQ_NSATS")),
            baro_noise_m=get("EKF2_BARO_NOISE"),
            baro_gate_sd=get("EKF2_BARO_GATE"),
            mag_noise_gauss=get("EKF2_MAG_NOISE"),
            heading_noise_rad=get("EKF2_HEAD_NOISE"),
            heading_gate_sd=get("EKF2_HDG_GATE"),
            mag_declination_rad=math.radians(get("EKF2_MAG_DECL")),
            no_aid_timeout_s=get("EKF2_NOAID_TOUT") * 1e-6,
            valid_eph_m=get("COM_POS_FS_EPH"),
            valid_epv_m=get("COM_POS_FS_EPV"),
            valid_evh_m_s=get("COM_VEL_FS_EVH"),
        )

    @classmethod
    def defaults(cls) -> EkfParams:
        """The registry defaults (equal to the dataclass defaults; a test keeps them so)."""
        return cls.from_params(_DEFAULTS.__getitem__)
