"""Sensors on the simulated vehicle: IMU, barometer, magnetometer, GNSS (first version).

Each reads the true :class:`~sim.plant.PlantState` and adds realistic errors: white noise,
slowly wandering biases (first-order Gauss–Markov processes) and, for GNSS, a correlated
position error, a fixed rate and a latency. Default magnitudes are those of the parts such
vehicles carry (InvenSense MPU/ICM-class IMU, MS5611 barometer, u-blox M8/M9 receiver).

Random numbers come from the Generator passed in: each sensor gets its own child stream
(``rng.spawn``), so sampling one sensor more or less often does not change the others'
noise, and normals are drawn 1024 at a time to keep the per-call cost low. Same seed and
same calls -> same samples.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Final, Protocol

import numpy as np

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.sensors import (
    GPS_FIX_TYPE_3D_FIX,
    BaroSample,
    GnssFix,
    ImuSample,
    MagSample,
)
from sim.plant import PlantState
from sim.vehicle_params import GRAVITY_M_S2

Vec3 = tuple[float, float, float]


# ISA troposphere (ICAO Doc 7488): p = p0 (1 - L h / T0)^(g M / (R L))
ISA_P0_PA: Final = 101325.0
ISA_T0_K: Final = 288.15
ISA_LAPSE_K_M: Final = 0.0065
ISA_EXPONENT = GRAVITY_M_S2 * 0.0289644 / (8.31446 * ISA_LAPSE_K_M)  # = 5.2559


def isa_pressure_pa(alt_amsl_m: float) -> float:
    """Static pressure of the ISA troposphere at a geopotential altitude."""
    return ISA_P0_PA * (1.0 - ISA_LAPSE_K_M * alt_amsl_m / ISA_T0_K) ** ISA_EXPONENT


def isa_altitude_m(pressure_pa: float) -> float:
    """Inverse of :func:`isa_pressure_pa` (what a barometric altimeter computes)."""
    return ISA_T0_K / ISA_LAPSE_K_M * (1.0 - (pressure_pa / ISA_P0_PA) ** (1.0 / ISA_EXPONENT))


def isa_temperature_c(alt_amsl_m: float) -> float:
    """ISA air temperature at altitude."""
    return ISA_T0_K - ISA_LAPSE_K_M * alt_amsl_m - 273.15


@dataclass(frozen=True, slots=True)
class SensorParams:
    """Error model of the sensor suite (SI units; densities per sqrt(Hz))."""

    imu_rate_hz: float = 250.0
    """Rate the runner samples the IMU at; white-noise sigma = density x sqrt(rate)."""
    accel_noise_density_m_s2_rt_hz: float = 0.004
    """PX4 Gazebo IMU plugin (typhoon_h480.sdf accelerometerNoiseDensity); ~400 ug/rtHz
    covers an ICM-20689's 100-300 ug/rtHz plus airframe vibration."""
    gyro_noise_density_rad_s_rt_hz: float = 0.0003394
    """PX4 Gazebo IMU plugin gyroscopeNoiseDensity (~0.02 deg/s/rtHz)."""
    accel_turn_on_bias_sigma_m_s2: float = 0.05
    """Residual after the accelerometer calibration PX4 performs (Gazebo's uncalibrated
    0.196 would need the estimator to learn biases first)."""
    gyro_turn_on_bias_sigma_rad_s: float = 0.002
    """Residual after the at-rest gyro calibration at boot (~0.1 deg/s)."""
    accel_bias_wander_sigma_m_s2: float = 0.02
    """Stationary sigma of the wandering part of the accelerometer bias."""
    accel_bias_corr_time_s: float = 300.0
    """Gazebo accelerometerBiasCorrelationTime."""
    gyro_bias_wander_sigma_rad_s: float = 0.0005
    gyro_bias_corr_time_s: float = 1000.0
    """Gazebo gyroscopeBiasCorrelationTime."""
    baro_noise_pa: float = 1.2
    """MS5611 at OSR 4096: 0.012 mbar RMS (~0.1 m)."""
    baro_drift_sigma_pa: float = 3.0
    """Slow drift (temperature, weather), ~0.25 m; Gauss–Markov."""
    baro_drift_corr_time_s: float = 600.0
    mag_strength_gauss: float = 0.482
    """Earth field near Zurich (47.4 N, 8.5 E), WMM: ~48.2 uT total intensity."""
    mag_inclination_rad: float = math.radians(63.7)
    mag_declination_rad: float = math.radians(3.0)
    mag_noise_gauss: float = 0.002
    gnss_rate_hz: float = 10.0
    gnss_latency_s: float = 0.1
    """Receiver + transport delay (PX4's EKF2_GPS_DELAY default is 110 ms)."""
    gnss_h_sigma_m: float = 0.5
    """Per-axis horizontal position error sigma (0.7 m horizontal RMS, u-blox M8/M9
    without RTK under open sky)."""
    gnss_v_sigma_m: float = 0.8
    gnss_pos_corr_time_s: float = 30.0
    """Correlation time of the position error (multipath, atmosphere change slowly)."""
    gnss_vel_sigma_m_s: float = 0.05
    """u-blox M8 velocity accuracy 0.05 m/s."""
    gnss_uere_m: float = 1.2
    """User equivalent range error: eph = hdop x UERE, epv = vdop x UERE."""
    gnss_hdop_at_13_sats: float = 0.8
    gnss_vdop_at_13_sats: float = 1.2
    gnss_min_satellites: int = 10
    gnss_max_satellites: int = 16

    def __post_init__(self) -> None:
        for name in (
            "imu_rate_hz",
            "accel_bias_corr_time_s",
            "gyro_bias_corr_time_s",
            "baro_drift_corr_time_s",
            "gnss_rate_hz",
            "gnss_pos_corr_time_s",
            "mag_strength_gauss",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"SensorParams.{name} must be > 0, got {v!r}")
        if self.gnss_latency_s < 0.0:
            raise ValueError("SensorParams.gnss_latency_s must be >= 0")
        if not 0 < self.gnss_min_satellites <= self.gnss_max_satellites:
            raise ValueError("SensorParams: need 0 < gnss_min_satellites <= gnss_max_satellites")


class _Normals:
    """Standard normals from one Generator stream, drawn in batches of 1024."""

    __slots__ = ("_buf", "_i", "_rng")

    def __init__(self, rng: np.random.Generator) -> None:
        self._rng = rng
        self._buf: list[float] = []
        self._i = 0

    def take(self, n: int) -> list[float]:
        i = self._i
        j = i + n
        if j > len(self._buf):
            self.refill()
            i, j = 0, n
        self._i = j
        return self._buf[i:j]

    def refill(self) -> list[float]:
        """Draw the next batch (what is left of the old one is dropped) and return it."""
        self._buf = self._rng.standard_normal(1024).tolist()
        self._i = 0
        return self._buf


def _gauss_markov_coeffs(dt_s: float, corr_time_s: float, sigma: float) -> tuple[float, float]:
    """(phi, q) with x <- phi x + q n keeping the stationary sigma of x (n ~ N(0, 1))."""
    phi = math.exp(-dt_s / corr_time_s)
    return phi, sigma * math.sqrt(max(0.0, 1.0 - phi * phi))


_BIAS_UPDATE_US: Final = 100_000
"""IMU biases wander over minutes; updating them every 0.1 s is plenty and cheap."""


class SampleSource(Protocol):
    """What the vehicle samples each tick: a :class:`SensorSuite`, or a wrapper around one
    that passes its samples through injected failures (``sim.failures.FailingSensors``;
    composed, since a compiled class cannot be subclassed by interpreted code)."""

    def imu(self, s: PlantState, time_us: int) -> ImuSample: ...
    def baro(self, s: PlantState, time_us: int) -> BaroSample: ...
    def mag(self, s: PlantState, time_us: int) -> MagSample: ...
    def gnss(self, s: PlantState, time_us: int) -> GnssFix | None: ...


class SensorSuite:
    """IMU, baro, mag and GNSS of one vehicle. Each method takes the true state and the
    sim time (int microseconds); nothing reads a clock."""

    def __init__(self, params: SensorParams, origin: GeoOrigin, rng: np.random.Generator) -> None:
        self.params = params
        self.origin = origin
        r_imu, r_baro, r_mag, r_gnss = rng.spawn(4)
        self._n_imu = _Normals(r_imu)
        self._n_baro = _Normals(r_baro)
        self._n_mag = _Normals(r_mag)
        self._n_gnss = _Normals(r_gnss)
        sp = params
        rt = math.sqrt(sp.imu_rate_hz)
        self._acc_sigma = sp.accel_noise_density_m_s2_rt_hz * rt
        self._gyr_sigma = sp.gyro_noise_density_rad_s_rt_hz * rt
        z = self._n_imu.take(12)
        self._acc_bias_on = tuple(sp.accel_turn_on_bias_sigma_m_s2 * v for v in z[0:3])
        self._gyr_bias_on = tuple(sp.gyro_turn_on_bias_sigma_rad_s * v for v in z[3:6])
        # wandering parts start from their stationary distribution
        self._acc_bias = [sp.accel_bias_wander_sigma_m_s2 * v for v in z[6:9]]
        self._gyr_bias = [sp.gyro_bias_wander_sigma_rad_s * v for v in z[9:12]]
        dt_b = _BIAS_UPDATE_US * 1e-6
        self._acc_gm = _gauss_markov_coeffs(
            dt_b, sp.accel_bias_corr_time_s, sp.accel_bias_wander_sigma_m_s2
        )
        self._gyr_gm = _gauss_markov_coeffs(
            dt_b, sp.gyro_bias_corr_time_s, sp.gyro_bias_wander_sigma_rad_s
        )
        self._bias_next_us: int | None = None
        self._baro_drift = sp.baro_drift_sigma_pa * self._n_baro.take(1)[0]
        self._baro_last_us: int | None = None
        self._baro_gm: tuple[int, float, float] = (-1, 0.0, 0.0)
        # earth magnetic field in NED
        h = sp.mag_strength_gauss * math.cos(sp.mag_inclination_rad)
        self._mag_ned = (
            h * math.cos(sp.mag_declination_rad),
            h * math.sin(sp.mag_declination_rad),
            sp.mag_strength_gauss * math.sin(sp.mag_inclination_rad),
        )
        # GNSS
        self._gnss_period_us = round(1e6 / sp.gnss_rate_hz)
        self._gnss_latency_us = round(sp.gnss_latency_s * 1e6)
        self._gnss_next_us: int | None = None
        self._gnss_pending: deque[GnssFix] = deque()
        self._gnss_wake_us = -1
        """Earliest time at which ``gnss`` has a fix to measure or to deliver."""
        zg = self._n_gnss.take(3)
        self._gnss_err = [
            sp.gnss_h_sigma_m * zg[0],
            sp.gnss_h_sigma_m * zg[1],
            sp.gnss_v_sigma_m * zg[2],
        ]
        phi, _ = _gauss_markov_coeffs(self._gnss_period_us * 1e-6, sp.gnss_pos_corr_time_s, 1.0)
        self._gnss_phi = phi
        self._gnss_q = math.sqrt(max(0.0, 1.0 - phi * phi))
        self._sats = (sp.gnss_min_satellites + sp.gnss_max_satellites + 1) // 2

    # IMU ---------------------------------------------------------------------------------
    def imu(self, s: PlantState, time_us: int) -> ImuSample:
        """Specific force and body rates + turn-on bias + wandering bias + white noise."""
        nb = self._bias_next_us
        if nb is None:
            self._bias_next_us = time_us + _BIAS_UPDATE_US
        elif time_us >= nb:
            self._walk_biases()
            nb += _BIAS_UPDATE_US
            # time jumped: do not burst
            self._bias_next_us = nb if nb > time_us else time_us + _BIAS_UPDATE_US
        # _Normals.take(6) inlined (this runs at 250 Hz)
        nrm = self._n_imu
        i = nrm._i
        j = i + 6
        buf = nrm._buf
        if j > len(buf):
            buf = nrm.refill()
            i, j = 0, 6
        nrm._i = j
        n1, n2, n3, n4, n5, n6 = buf[i:j]
        sa, sg = self._acc_sigma, self._gyr_sigma
        a = s.accel_body_m_s2
        w = s.rates_body_rad_s
        ab, gb = self._acc_bias, self._gyr_bias
        ao, go = self._acc_bias_on, self._gyr_bias_on
        return ImuSample(
            time_us,
            (
                a[0] + ao[0] + ab[0] + sa * n1,
                a[1] + ao[1] + ab[1] + sa * n2,
                a[2] + ao[2] + ab[2] + sa * n3,
            ),
            (
                w[0] + go[0] + gb[0] + sg * n4,
                w[1] + go[1] + gb[1] + sg * n5,
                w[2] + go[2] + gb[2] + sg * n6,
            ),
        )

    def _walk_biases(self) -> None:
        z = self._n_imu.take(6)
        phi, q = self._acc_gm
        ab = self._acc_bias
        for i in range(3):
            ab[i] = phi * ab[i] + q * z[i]
        phi, q = self._gyr_gm
        gb = self._gyr_bias
        for i in range(3):
            gb[i] = phi * gb[i] + q * z[3 + i]

    @property
    def imu_bias(self) -> tuple[Vec3, Vec3]:
        """Current total (accel, gyro) biases: for tests and estimator diagnostics."""
        ab, gb = self._acc_bias, self._gyr_bias
        ao, go = self._acc_bias_on, self._gyr_bias_on
        return (
            (ao[0] + ab[0], ao[1] + ab[1], ao[2] + ab[2]),
            (go[0] + gb[0], go[1] + gb[1], go[2] + gb[2]),
        )

    # Baro --------------------------------------------------------------------------------
    def baro(self, s: PlantState, time_us: int) -> BaroSample:
        """ISA pressure at the true altitude + slow drift + white noise; the reported
        altitude is the ISA altitude of the measured pressure."""
        sp = self.params
        n1, n2 = self._n_baro.take(2)
        if self._baro_last_us is not None and time_us > self._baro_last_us:
            dt_us = time_us - self._baro_last_us
            gm = self._baro_gm
            if gm[0] != dt_us:  # the coefficients of the last interval (always 20 ms)
                phi, q = _gauss_markov_coeffs(
                    dt_us * 1e-6, sp.baro_drift_corr_time_s, sp.baro_drift_sigma_pa
                )
                gm = self._baro_gm = (dt_us, phi, q)
            self._baro_drift = gm[1] * self._baro_drift + gm[2] * n2
        self._baro_last_us = time_us
        alt = self.origin.alt_m - s.pos_ned_m[2]
        p = isa_pressure_pa(alt) + self._baro_drift + sp.baro_noise_pa * n1
        return BaroSample(time_us, p, isa_temperature_c(alt), isa_altitude_m(p))

    # Mag ---------------------------------------------------------------------------------
    def mag(self, s: PlantState, time_us: int) -> MagSample:
        """Earth field (constant near home) rotated into the body frame + white noise."""
        w, x, y, z = s.quat_wxyz
        mn, me, md = self._mag_ned
        n1, n2, n3 = self._n_mag.take(3)
        sig = self.params.mag_noise_gauss
        return MagSample(
            time_us,
            (
                (1.0 - 2.0 * (y * y + z * z)) * mn
                + 2.0 * (x * y + w * z) * me
                + 2.0 * (x * z - w * y) * md
                + sig * n1,
                2.0 * (x * y - w * z) * mn
                + (1.0 - 2.0 * (x * x + z * z)) * me
                + 2.0 * (y * z + w * x) * md
                + sig * n2,
                2.0 * (x * z + w * y) * mn
                + 2.0 * (y * z - w * x) * me
                + (1.0 - 2.0 * (x * x + y * y)) * md
                + sig * n3,
            ),
        )

    # GNSS --------------------------------------------------------------------------------
    def gnss(self, s: PlantState, time_us: int) -> GnssFix | None:
        """A fix when one is due, else None. Fixes are measured at ``gnss_rate_hz`` and
        delivered ``gnss_latency_s`` after their measurement time (their ``time_us``)."""
        if time_us < self._gnss_wake_us:  # nothing to measure or deliver yet (most ticks)
            return None
        if self._gnss_next_us is None:
            self._gnss_next_us = time_us
        if time_us >= self._gnss_next_us:
            self._gnss_pending.append(self._measure_fix(s, time_us))
            self._gnss_next_us += self._gnss_period_us
            if self._gnss_next_us <= time_us:  # time jumped: resume the cadence from now
                self._gnss_next_us = time_us + self._gnss_period_us
        fix: GnssFix | None = None
        pending = self._gnss_pending
        while pending and pending[0].time_us + self._gnss_latency_us <= time_us:
            fix = pending.popleft()  # if several are ready, the newest wins
        wake = self._gnss_next_us
        if pending and pending[0].time_us + self._gnss_latency_us < wake:
            wake = pending[0].time_us + self._gnss_latency_us
        self._gnss_wake_us = wake
        return fix

    def _measure_fix(self, s: PlantState, time_us: int) -> GnssFix:
        sp = self.params
        z = self._n_gnss.take(7)
        err = self._gnss_err
        phi, q = self._gnss_phi, self._gnss_q
        err[0] = phi * err[0] + q * sp.gnss_h_sigma_m * z[0]
        err[1] = phi * err[1] + q * sp.gnss_h_sigma_m * z[1]
        err[2] = phi * err[2] + q * sp.gnss_v_sigma_m * z[2]
        # satellites: a step of +-1 about every 10 s on average (|z| > 2.576: p = 1 %)
        if z[6] > 2.576:
            self._sats = min(self._sats + 1, sp.gnss_max_satellites)
        elif z[6] < -2.576:
            self._sats = max(self._sats - 1, sp.gnss_min_satellites)
        n, e, d = s.pos_ned_m
        lat, lon, alt = self.origin.to_geodetic(n + err[0], e + err[1], d + err[2])
        sv = sp.gnss_vel_sigma_m_s
        vn, ve, vd = s.vel_ned_m_s
        vel = (vn + sv * z[3], ve + sv * z[4], vd + sv * z[5])
        dop_scale = math.sqrt(13.0 / self._sats)
        hdop = sp.gnss_hdop_at_13_sats * dop_scale
        vdop = sp.gnss_vdop_at_13_sats * dop_scale
        cog = math.atan2(vel[1], vel[0]) % (2.0 * math.pi)
        return GnssFix(
            time_us=time_us,
            lat_deg=lat,
            lon_deg=lon,
            alt_amsl_m=alt,
            vel_ned_m_s=vel,
            fix_type=GPS_FIX_TYPE_3D_FIX,
            satellites=self._sats,
            eph_m=hdop * sp.gnss_uere_m,
            epv_m=vdop * sp.gnss_uere_m,
            hdop=hdop,
            vdop=vdop,
            cog_rad=cog,
        )
