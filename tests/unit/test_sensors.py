"""Sensors: what they read at known states, their noise statistics, GNSS rate and latency,
and determinism for a seed."""

from __future__ import annotations

import itertools
import math
import statistics
from dataclasses import replace

import numpy as np
import pytest

from autopilot.lib.geodesy import PX4_SITL_HOME, GeoOrigin
from autopilot.lib.rotation import quat_from_euler
from autopilot.msg.sensors import GPS_FIX_TYPE_3D_FIX, GnssFix
from sim.plant import PlantState, initial_state
from sim.sensors import (
    SensorParams,
    SensorSuite,
    isa_altitude_m,
    isa_pressure_pa,
    isa_temperature_c,
)
from sim.vehicle_params import DEFAULT_VEHICLE, GRAVITY_M_S2

SP = SensorParams()
ORIGIN = PX4_SITL_HOME  # 47.397742 N, 8.545594 E, 488 m


def suite(seed: int = 1, params: SensorParams = SP, origin: GeoOrigin = ORIGIN) -> SensorSuite:
    return SensorSuite(params, origin, np.random.default_rng(seed))


def at(
    n: float = 0.0,
    e: float = 0.0,
    d: float = 0.0,
    vel: tuple[float, float, float] = (0.0, 0.0, 0.0),
    yaw: float = 0.0,
) -> PlantState:
    return replace(
        initial_state(DEFAULT_VEHICLE),
        pos_ned_m=(n, e, d),
        vel_ned_m_s=vel,
        quat_wxyz=quat_from_euler(0.0, 0.0, yaw),
    )


def test_imu_at_rest_reads_minus_g_plus_noise() -> None:
    s = initial_state(DEFAULT_VEHICLE)
    ss = suite()
    samples = [ss.imu(s, 4000 * i) for i in range(2500)]  # 10 s at 250 Hz
    acc_bias, gyro_bias = ss.imu_bias
    sigma_a = 0.004 * math.sqrt(250.0)  # density * sqrt(rate) = 0.0632 m/s²
    sigma_g = 0.0003394 * math.sqrt(250.0)  # 0.00537 rad/s
    for axis, expected in enumerate((0.0, 0.0, -GRAVITY_M_S2)):
        a = [x.accel_body_m_s2[axis] for x in samples]
        g = [x.gyro_rad_s[axis] for x in samples]
        # mean = truth + bias (the bias wanders by < 0.1 % of its sigma in 10 s)
        assert statistics.fmean(a) == pytest.approx(expected + acc_bias[axis], abs=5 * sigma_a / 50)
        assert statistics.fmean(g) == pytest.approx(gyro_bias[axis], abs=5 * sigma_g / 50)
        assert statistics.stdev(a) == pytest.approx(sigma_a, rel=0.1)
        assert statistics.stdev(g) == pytest.approx(sigma_g, rel=0.1)
        # calibrated-IMU biases: a few sigma of 0.05 + 0.02 m/s² and 0.002 + 0.0005 rad/s
        assert abs(acc_bias[axis]) < 0.3
        assert abs(gyro_bias[axis]) < 0.012


def test_imu_reads_body_rates() -> None:
    s = replace(initial_state(DEFAULT_VEHICLE), rates_body_rad_s=(0.5, -0.25, 1.0))
    ss = suite(params=replace(SP, gyro_noise_density_rad_s_rt_hz=0.0))
    _, gb = ss.imu_bias
    g = ss.imu(s, 0).gyro_rad_s
    assert g == pytest.approx((0.5 + gb[0], -0.25 + gb[1], 1.0 + gb[2]), abs=1e-12)


def test_isa_by_hand() -> None:
    assert isa_pressure_pa(0.0) == pytest.approx(101325.0)
    # 101325 * (1 - 0.0065 * 1000 / 288.15)^5.2559 = 101325 * 0.977442^5.2559 = 89 875 Pa
    assert isa_pressure_pa(1000.0) == pytest.approx(89875.0, abs=5.0)
    assert isa_temperature_c(1000.0) == pytest.approx(15.0 - 6.5)
    assert isa_altitude_m(isa_pressure_pa(488.0)) == pytest.approx(488.0, abs=1e-6)


def test_baro_altitude_is_consistent_with_the_vehicle_altitude() -> None:
    ss = suite()
    for d in (0.0, -10.0, -50.0):
        samples = [ss.baro(at(d=d), 20_000 * i) for i in range(200)]  # 4 s at 50 Hz
        alt = statistics.fmean(x.alt_amsl_m for x in samples)
        # 488 m home - d, within the slow drift (3 Pa ~ 0.25 m sigma; 4 sigma bound)
        assert alt == pytest.approx(488.0 - d, abs=1.0)
        # pressure noise 1.2 Pa at ~11.9 Pa/m near 500 m: ~0.1 m altitude noise
        assert statistics.stdev(x.alt_amsl_m for x in samples) < 0.2
        assert samples[0].temperature_c == pytest.approx(15.0 - 0.0065 * (488.0 - d))


def test_baro_altitude_difference_tracks_a_climb() -> None:
    ss = suite(params=replace(SP, baro_noise_pa=0.0))
    a = ss.baro(at(d=0.0), 0).alt_amsl_m
    b = ss.baro(at(d=-30.0), 10_000).alt_amsl_m  # drift moves < 1 mm in 10 ms
    assert b - a == pytest.approx(30.0, abs=0.01)


def test_mag_rotates_the_earth_field_into_the_body() -> None:
    ss = suite(params=replace(SP, mag_noise_gauss=0.0))
    # NED field: H = 0.482 cos 63.7° = 0.21354, N = H cos 3° = 0.21325, E = H sin 3° = 0.011176,
    # D = 0.482 sin 63.7° = 0.43211 gauss
    north, east, down = 0.21325, 0.011176, 0.43211
    f = ss.mag(at(yaw=0.0), 0).field_body_gauss
    assert f == pytest.approx((north, east, down), abs=1e-4)
    # heading east (yaw +90°): body x points east, body y points south
    f = ss.mag(at(yaw=math.pi / 2), 0).field_body_gauss
    assert f == pytest.approx((east, -north, down), abs=1e-4)


def _collect_fixes(ss: SensorSuite, seconds: float, state: PlantState) -> list[tuple[int, GnssFix]]:
    out = []
    for i in range(round(seconds * 250)):
        t = 4000 * i
        fix = ss.gnss(state, t)
        if fix is not None:
            out.append((t, fix))
    return out


def test_gnss_rate_latency_and_fix_fields() -> None:
    fixes = _collect_fixes(suite(), 10.0, at())
    # measured every 100 ms from t = 0, each delivered 100 ms later: 0.1 s .. 9.9 s -> 99
    assert len(fixes) == 99
    for t, fix in fixes:
        assert t - fix.time_us == 100_000
        assert fix.fix_type == GPS_FIX_TYPE_3D_FIX
        assert 10 <= fix.satellites <= 16
        assert 0.8 <= fix.eph_m <= 1.5
        assert 0.9 <= fix.epv_m <= 2.0
        assert 0.0 <= fix.cog_rad < 2 * math.pi
    periods = {b[1].time_us - a[1].time_us for a, b in itertools.pairwise(fixes)}
    assert periods == {100_000}


def test_gnss_reports_where_the_vehicle_was_at_measurement_time() -> None:
    ss = suite(params=replace(SP, gnss_h_sigma_m=0.0, gnss_v_sigma_m=0.0, gnss_vel_sigma_m_s=0.0))
    assert ss.gnss(at(n=0.0), 0) is None  # measured now, delivered 100 ms later
    for t in range(4000, 100_000, 4000):
        assert ss.gnss(at(n=t * 1e-5), t) is None
    fix = ss.gnss(at(n=1.0), 100_000)
    assert fix is not None
    assert fix.time_us == 0
    assert ORIGIN.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m) == pytest.approx(
        (0.0, 0.0, 0.0), abs=1e-6
    )


def test_gnss_is_deterministic_for_a_seed() -> None:
    s = at(n=3.0, e=-2.0, d=-20.0, vel=(1.0, 0.5, 0.0))
    a = _collect_fixes(suite(seed=7), 3.0, s)
    b = _collect_fixes(suite(seed=7), 3.0, s)
    c = _collect_fixes(suite(seed=8), 3.0, s)
    assert a == b
    assert a != c


def test_gnss_error_statistics() -> None:
    # short correlation time so that 2000 fixes are ~independent samples of the error
    sp = replace(SP, gnss_pos_corr_time_s=0.05)
    truth = at(n=10.0, e=20.0, d=-30.0, vel=(2.0, 0.0, 0.0))
    ss = suite(seed=3, params=sp)
    errs = []
    for i in range(2000):
        fix = ss._measure_fix(truth, 100_000 * i)
        errs.append((ORIGIN.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m), fix.vel_ned_m_s))
    for axis, (true, sigma) in enumerate(((10.0, 0.5), (20.0, 0.5), (-30.0, 0.8))):
        pos = [p[axis] for p, _ in errs]
        assert statistics.fmean(pos) == pytest.approx(true, abs=4 * sigma / math.sqrt(2000))
        assert statistics.stdev(pos) == pytest.approx(sigma, rel=0.1)
    vn = [v[0] for _, v in errs]
    assert statistics.fmean(vn) == pytest.approx(2.0, abs=0.01)
    assert statistics.stdev(vn) == pytest.approx(0.05, rel=0.1)


def test_gnss_error_with_default_correlation_is_bounded_and_slow() -> None:
    ss = suite(seed=5)
    truth = at()
    fixes = [ss._measure_fix(truth, 100_000 * i) for i in range(600)]  # 60 s of fixes
    north = [ORIGIN.to_ned(f.lat_deg, f.lon_deg, f.alt_amsl_m)[0] for f in fixes]
    assert max(abs(x) for x in north) < 4 * 0.5  # 4 sigma
    # correlated: consecutive errors differ by far less than sigma
    # (sigma sqrt(2 (1 - exp(-0.1 / 30))) = 0.5 * 0.0816 = 0.041 m)
    steps = [abs(b - a) for a, b in itertools.pairwise(north)]
    assert statistics.fmean(steps) < 0.06


def test_gnss_cadence_survives_a_time_jump() -> None:
    ss = suite()
    s = at()
    ss.gnss(s, 0)
    assert ss.gnss(s, 100_000) is not None  # the fix measured at 0
    assert ss.gnss(s, 5_000_000) is not None  # a jump: the fix measured at 100 ms
    assert ss.gnss(s, 5_100_000) is not None  # measured at 5.0 s
    assert ss.gnss(s, 5_150_000) is None
