"""Injected failures applied to what the sensors deliver and to the plant (the sim side).

The failure kinds are MAVLink's FAILURE_TYPE, applied the way PX4's simulators apply them:
OFF means the sensor delivers nothing new (a consumer sees the sample go stale by its
``time_us``; the GNSS receiver instead reports "no fix", as a receiver whose antenna is
gone does), STUCK repeats the last good values with fresh timestamps, GARBAGE gives
random nonsense, WRONG adds a fixed offset. Functions here are pure (the previous sample
and the random generator come in as arguments); :class:`FailingSensors` is the thin
stateful wrapper swapped in for the vehicle's sensor suite once a sensor failure is
injected (sim/fault_injector.py keeps the failures in force), so a healthy run pays
nothing for this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.fault import (  # MAVLink's FAILURE_TYPE (sim users import it from here too)
    FAILURE_TYPE_GARBAGE,
    FAILURE_TYPE_OFF,
    FAILURE_TYPE_OK,
    FAILURE_TYPE_STUCK,
    FAILURE_TYPE_WRONG,
)
from autopilot.msg.sensors import GPS_FIX_TYPE_NO_FIX, BaroSample, GnssFix, ImuSample, MagSample
from sim.gnss_receiver import GnssReceiver
from sim.plant import PlantState
from sim.sensors import SensorSuite, isa_altitude_m

Vec3 = tuple[float, float, float]

GPS_WRONG_OFFSET_NED_M: Vec3 = (50.0, 50.0, 0.0)
"""Where a WRONG receiver puts the vehicle: 71 m off (far beyond any EKF gate)."""
BARO_WRONG_OFFSET_PA = -120.0
"""A WRONG barometer reads 120 Pa low: ~10 m too high near sea level."""
BATTERY_WRONG_LOSS_FRACTION = 0.5
"""A WRONG battery (damaged cell) loses half of its remaining charge at once."""

_GARBAGE_ACCEL_M_S2 = 160.0  # +-16 g, a typical accelerometer full scale
_GARBAGE_GYRO_RAD_S = 34.9  # +-2000 deg/s full scale
_GARBAGE_MAG_GAUSS = 4.0
_GARBAGE_PRESSURE_PA = (30_000.0, 110_000.0)
_NO_FIX_DOP = 99.99


# --- GNSS ----------------------------------------------------------------------------------
def gnss_off(fix: GnssFix) -> GnssFix:
    """No satellites: the receiver keeps reporting at its rate, with fix type 0."""
    return replace(
        fix,
        fix_type=GPS_FIX_TYPE_NO_FIX,
        satellites=0,
        vel_ned_m_s=(0.0, 0.0, 0.0),
        eph_m=_NO_FIX_DOP,
        epv_m=_NO_FIX_DOP,
        hdop=_NO_FIX_DOP,
        vdop=_NO_FIX_DOP,
        cog_rad=0.0,
    )


def gnss_stuck(fix: GnssFix, last_good: GnssFix) -> GnssFix:
    """The last good solution again, stamped now (a frozen receiver output)."""
    return replace(last_good, time_us=fix.time_us)


def gnss_wrong(fix: GnssFix, origin: GeoOrigin, offset_ned_m: Vec3) -> GnssFix:
    """The fix moved by ``offset_ned_m`` (a spoofed or mis-locked receiver, still "3D")."""
    n, e, d = origin.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m)
    lat, lon, alt = origin.to_geodetic(
        n + offset_ned_m[0], e + offset_ned_m[1], d + offset_ned_m[2]
    )
    return replace(fix, lat_deg=lat, lon_deg=lon, alt_amsl_m=alt)


# --- IMU, baro, mag ------------------------------------------------------------------------
def _uniform3(rng: np.random.Generator, scale: float) -> Vec3:
    a, b, c = rng.uniform(-scale, scale, 3)
    return (float(a), float(b), float(c))


def imu_failed(
    sample: ImuSample,
    last_good: ImuSample,
    gyro_type: int,
    accel_type: int,
    rng: np.random.Generator,
) -> ImuSample:
    """The IMU sample with the gyro and accelerometer failures applied independently.

    OFF (either part) returns the last delivered sample unchanged: one chip, no new data."""
    if gyro_type == FAILURE_TYPE_OFF or accel_type == FAILURE_TYPE_OFF:
        return last_good
    gyro = sample.gyro_rad_s
    if gyro_type == FAILURE_TYPE_STUCK:
        gyro = last_good.gyro_rad_s
    elif gyro_type == FAILURE_TYPE_GARBAGE:
        gyro = _uniform3(rng, _GARBAGE_GYRO_RAD_S)
    accel = sample.accel_body_m_s2
    if accel_type == FAILURE_TYPE_STUCK:
        accel = last_good.accel_body_m_s2
    elif accel_type == FAILURE_TYPE_GARBAGE:
        accel = _uniform3(rng, _GARBAGE_ACCEL_M_S2)
    return ImuSample(sample.time_us, accel, gyro)


def baro_failed(
    sample: BaroSample, last_good: BaroSample, failure_type: int, rng: np.random.Generator
) -> BaroSample:
    if failure_type == FAILURE_TYPE_OFF:
        return last_good
    if failure_type == FAILURE_TYPE_STUCK:
        return replace(last_good, time_us=sample.time_us)
    if failure_type == FAILURE_TYPE_GARBAGE:
        p = float(rng.uniform(*_GARBAGE_PRESSURE_PA))
    elif failure_type == FAILURE_TYPE_WRONG:
        p = sample.pressure_pa + BARO_WRONG_OFFSET_PA
    else:
        return sample
    return replace(sample, pressure_pa=p, alt_amsl_m=isa_altitude_m(p))


def mag_failed(
    sample: MagSample, last_good: MagSample, failure_type: int, rng: np.random.Generator
) -> MagSample:
    if failure_type == FAILURE_TYPE_OFF:
        return last_good
    if failure_type == FAILURE_TYPE_STUCK:
        return MagSample(sample.time_us, last_good.field_body_gauss)
    if failure_type == FAILURE_TYPE_GARBAGE:
        return MagSample(sample.time_us, _uniform3(rng, _GARBAGE_MAG_GAUSS))
    return sample


# --- plant ---------------------------------------------------------------------------------
def motor_mask(failed: int, instance: int, off: bool, n_motors: int = 6) -> int:
    """New plant ``failed_motor_mask`` after failing (``off``) or restoring one motor.

    ``instance`` is PX4's: 1..n is that motor, 0 is all of them."""
    bits = ((1 << n_motors) - 1) if instance == 0 else 1 << (instance - 1)
    return (failed | bits) if off else (failed & ~bits)


def battery_drop(state: PlantState, capacity_c: float, loss_fraction: float) -> PlantState:
    """The plant with ``loss_fraction`` of its remaining charge gone (a failed cell).

    E.g. 5 Ah = 18000 C, 3000 C used, loss 0.5 -> 3000 + 0.5 x 15000 = 10500 C used."""
    remaining = max(capacity_c - state.charge_used_c, 0.0)
    return replace(state, charge_used_c=state.charge_used_c + loss_fraction * remaining)


# --- the wrapper the vehicle swaps in ------------------------------------------------------
@dataclass(slots=True)
class SensorFailureState:
    """FAILURE_TYPE per sensor (0 = healthy); set by the injection, read every sample."""

    gyro: int = FAILURE_TYPE_OK
    accel: int = FAILURE_TYPE_OK
    mag: int = FAILURE_TYPE_OK
    baro: int = FAILURE_TYPE_OK
    gps: int = FAILURE_TYPE_OK

    @property
    def any(self) -> bool:
        return bool(self.gyro or self.accel or self.mag or self.baro or self.gps)


class FailingSensors:
    """A :class:`SensorSuite`'s samples passed through the failures in ``state``.

    Wraps the healthy suite (which keeps drawing its noise exactly as before, so clearing
    a failure resumes the same random streams); a ``SampleSource`` like the suite, and
    every other attribute is the wrapped suite's."""

    def __init__(
        self,
        inner: SensorSuite,
        state: SensorFailureState,
        rng: np.random.Generator,
        last: tuple[ImuSample | None, BaroSample | None, MagSample | None, GnssFix | None] = (
            None,
            None,
            None,
            None,
        ),
    ) -> None:
        """``last``: the samples delivered before the wrap (what OFF / STUCK hold on to)."""
        self.inner = inner
        self.state = state
        self._rng = rng
        self._imu, self._baro, self._mag, self._fix = last

    def __getattr__(self, name: str) -> object:
        return getattr(self.__dict__["inner"], name)

    def imu(self, s: PlantState, time_us: int) -> ImuSample:
        sample = self.inner.imu(s, time_us)
        st = self.state
        last = self._imu
        if last is not None and (st.gyro or st.accel):
            sample = imu_failed(sample, last, st.gyro, st.accel, self._rng)
        self._imu = sample
        return sample

    # each keeps the last sample it delivered: OFF repeats it, STUCK re-stamps its values
    def baro(self, s: PlantState, time_us: int) -> BaroSample:
        sample = self.inner.baro(s, time_us)
        last = self._baro
        if last is not None and self.state.baro:
            sample = baro_failed(sample, last, self.state.baro, self._rng)
        self._baro = sample
        return sample

    def mag(self, s: PlantState, time_us: int) -> MagSample:
        sample = self.inner.mag(s, time_us)
        last = self._mag
        if last is not None and self.state.mag:
            sample = mag_failed(sample, last, self.state.mag, self._rng)
        self._mag = sample
        return sample

    def gnss(self, s: PlantState, time_us: int) -> GnssFix | None:
        fix = self.inner.gnss(s, time_us)
        if fix is not None:
            fix, self._fix = gnss_failed(fix, self._fix, self.state.gps, self.inner.origin)
        return fix


def gnss_failed(
    fix: GnssFix, last_good: GnssFix | None, failure_type: int, origin: GeoOrigin
) -> tuple[GnssFix, GnssFix | None]:
    """(fix to deliver, last good fix to remember) for one receiver output."""
    if failure_type == FAILURE_TYPE_OK:
        return fix, fix
    if failure_type == FAILURE_TYPE_OFF:
        return gnss_off(fix), last_good
    if failure_type == FAILURE_TYPE_STUCK:
        return (fix if last_good is None else gnss_stuck(fix, last_good)), last_good
    if failure_type == FAILURE_TYPE_WRONG:
        return gnss_wrong(fix, origin, GPS_WRONG_OFFSET_NED_M), last_good
    return fix, last_good


class FailingGnss:
    """A :class:`GnssReceiver`'s fixes passed through ``state.gps`` (same pattern as
    :class:`FailingSensors`: the wrapped receiver keeps its cadence and random streams;
    a ``GnssSource`` like the receiver, every other attribute is the receiver's). It wraps
    rather than subclasses: the receiver is compiled, and interpreted classes cannot
    extend compiled ones."""

    def __init__(
        self,
        inner: GnssReceiver,
        state: SensorFailureState,
        origin: GeoOrigin,
        last: GnssFix | None = None,
    ) -> None:
        self.inner = inner
        self.state = state
        self._origin = origin
        self._fix = last

    def __getattr__(self, name: str) -> object:
        return getattr(self.__dict__["inner"], name)

    def gnss(self, s: PlantState, time_us: int) -> GnssFix | None:
        fix = self.inner.gnss(s, time_us)
        if fix is not None:
            fix, self._fix = gnss_failed(fix, self._fix, self.state.gps, self._origin)
        return fix

    def update(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3, time_us: int) -> GnssFix | None:
        fix = self.inner.update(pos_ned_m, vel_ned_m_s, time_us)
        if fix is not None:
            fix, self._fix = gnss_failed(fix, self._fix, self.state.gps, self._origin)
        return fix


def tilt_rad(quat_wxyz: tuple[float, float, float, float]) -> float:
    """Angle between body z and earth z: cos(tilt) = 1 - 2 (qx^2 + qy^2)."""
    _, x, y, _ = quat_wxyz
    c = 1.0 - 2.0 * (x * x + y * y)
    return math.acos(max(-1.0, min(1.0, c)))
