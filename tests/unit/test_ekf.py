"""Navigation EKF: alignment, GNSS convergence, tracking a 5 m/s leg, glitch rejection,
dead reckoning through an outage, heading from the magnetometer, determinism.

The data are the real sensor models (sim/sensors.py SensorSuite) reading a truth trajectory
built here without the autopilot: a hover at 20 m, then a smooth (cubic smoothstep)
acceleration north to 5 m/s over 2 s and a straight leg. The attitude is the one a
multicopter needs for that acceleration (thrust axis along the specific force), the body
rates are the finite-difference rates of that attitude, and the accelerometer reads the
specific force R^T (a - g)."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from autopilot.estimation.ekf import PARAMS, Ekf, EkfParams
from autopilot.estimation.ekf_imu import ImuAccumulator
from autopilot.lib.geodesy import PX4_SITL_HOME, wrap_pi
from autopilot.lib.rotation import quat_from_euler, rotate_earth_to_body, yaw_from_quat
from autopilot.msg.estimate import Estimate
from autopilot.msg.sensors import GnssFix, ImuSample
from autopilot.params.registry import ParamStore
from sim.plant import PlantState
from sim.sensors import SensorParams, SensorSuite

G = 9.80665
Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
ORIGIN = PX4_SITL_HOME
DT_US = 4000  # 250 Hz, as the runner


# --- truth trajectory ---------------------------------------------------------------------
def leg_truth(t_s: float, speed_m_s: float = 5.0, t0_s: float = 5.0, ramp_s: float = 2.0,
              alt_m: float = 20.0, yaw_rad: float = 0.0
              ) -> tuple[Vec3, Vec3, Quat, Vec3]:  # fmt: skip
    """(pos, vel, quat, specific force in body) at t: hover until t0, smoothstep to speed."""
    u = min(max((t_s - t0_s) / ramp_s, 0.0), 1.0)
    s = 3.0 * u * u - 2.0 * u**3
    ds = (6.0 * u - 6.0 * u * u) / ramp_s if 0.0 < u < 1.0 else 0.0
    pn = speed_m_s * (ramp_s * (u**3 - u**4 / 2.0) + max(t_s - t0_s - ramp_s, 0.0))
    f = (speed_m_s * ds, 0.0, -G)  # specific force a - g in NED
    c, sn = math.cos(yaw_rad), math.sin(yaw_rad)
    fx, fy = c * f[0] + sn * f[1], -sn * f[0] + c * f[1]
    fm = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
    q = quat_from_euler(math.asin(fy / fm), math.atan2(-fx, -f[2]), yaw_rad)
    return (pn, 0.0, -alt_m), (speed_m_s * s, 0.0, 0.0), q, rotate_earth_to_body(q, f)


def truth_states(seconds: float, **kw: float) -> list[PlantState]:
    out: list[PlantState] = []
    prev = None
    dt = DT_US * 1e-6
    for k in range(round(seconds * 1e6 / DT_US)):
        p, v, q, f_body = leg_truth(k * dt, **kw)
        w = (0.0, 0.0, 0.0)
        if prev is not None:  # body rate over the last interval: 2 vec(prev* q) / dt
            aw, ax, ay, az = prev[0], -prev[1], -prev[2], -prev[3]
            bw, bx, by, bz = q
            w = (
                2.0 * (aw * bx + ax * bw + ay * bz - az * by) / dt,
                2.0 * (aw * by - ax * bz + ay * bw + az * bx) / dt,
                2.0 * (aw * bz + ax * by - ay * bx + az * bw) / dt,
            )
        prev = q
        out.append(PlantState(p, v, q, w, (0.0,) * 6, 0.0, False, f_body, 16.0, 0.0))
    return out


@dataclass
class Row:
    t_s: float
    est: Estimate
    truth: PlantState


def fly(seconds: float, seed: int = 1, glitch: tuple[float, float, float] | None = None,
        outage: tuple[float, float] | None = None, init_yaw: float | None = None,
        init_pos: tuple[float, float, float] = (0.0, 0.0, -20.0), every: int = 25,
        **kw: float) -> tuple[Ekf, list[Row]]:  # fmt: skip
    """Fly the EKF on the sensor suite's readings of the truth: IMU every tick, baro and mag
    at 50 Hz, GNSS as the suite delivers it (10 Hz, 100 ms late). ``glitch`` = (start, end,
    metres north added to the fixes); ``outage`` = (start, end) without fixes."""
    suite = SensorSuite(SensorParams(), ORIGIN, np.random.default_rng(seed))
    ekf = Ekf(EkfParams.defaults(), ORIGIN, init_pos_ned_m=init_pos, init_yaw_rad=init_yaw)
    rows: list[Row] = []
    for k, s in enumerate(truth_states(seconds, **kw)):
        t_us = k * DT_US
        t_s = t_us * 1e-6
        ekf.imu(suite.imu(s, t_us))
        if k % 5 == 0:
            ekf.baro(suite.baro(s, t_us))
            ekf.mag(suite.mag(s, t_us))
        fix = suite.gnss(s, t_us)
        if fix is not None and not (outage and outage[0] <= t_s < outage[1]):
            if glitch and glitch[0] <= t_s < glitch[1]:
                fix = shifted(fix, glitch[2])
            ekf.gnss(fix)
        if k % every == 0:
            rows.append(Row(t_s, ekf.estimate(), s))
    return ekf, rows


def shifted(fix: GnssFix, north_m: float) -> GnssFix:
    n, e, d = ORIGIN.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m)
    lat, lon, _ = ORIGIN.to_geodetic(n + north_m, e, d)
    return replace(fix, lat_deg=lat, lon_deg=lon)


def h_err(r: Row) -> float:
    e, s = r.est.pos_ned_m, r.truth.pos_ned_m
    return math.hypot(e[0] - s[0], e[1] - s[1])


def between(rows: list[Row], a: float, b: float) -> list[Row]:
    return [r for r in rows if a <= r.t_s < b]


# --- parameters -----------------------------------------------------------------------------
def test_params_use_px4_names_and_registry_defaults_match_the_dataclass() -> None:
    store = ParamStore(PARAMS)  # also checks names <= 16 chars, no duplicates
    for name in ("EKF2_GPS_P_NOISE", "EKF2_GPS_V_NOISE", "EKF2_BARO_NOISE", "EKF2_MAG_NOISE",
                 "EKF2_GYR_NOISE", "EKF2_ACC_NOISE", "EKF2_GPS_P_GATE", "EKF2_GPS_V_GATE",
                 "EKF2_BARO_GATE", "EKF2_HDG_GATE", "EKF2_GPS_DELAY"):  # fmt: skip
        assert name in store
    assert EkfParams.from_params(store.get) == EkfParams()
    # unit conversions: 110 ms -> 0.11 s, 3 deg -> 0.05236 rad, 5e6 us -> 5 s
    store.set("EKF2_GPS_DELAY", 200.0)
    assert EkfParams.from_params(store.get).gps_delay_s == pytest.approx(0.2)
    assert EkfParams().mag_declination_rad == pytest.approx(0.05236, abs=1e-5)
    assert EkfParams().no_aid_timeout_s == 5.0


# --- IMU accumulator ------------------------------------------------------------------------
def test_accumulator_sums_rate_times_interval_and_drops_bad_samples() -> None:
    acc = ImuAccumulator()
    acc.add(ImuSample(0, (0.0, 0.0, -G), (0.1, 0.0, 0.0)))  # first: sets the clock only
    acc.add(ImuSample(4000, (1.0, 0.0, -G), (0.1, 0.0, 0.0)))
    acc.add(ImuSample(8000, (1.0, 0.0, -G), (0.1, 0.0, 0.0)))
    # 2 x 4 ms: delta angle 0.1 x 0.008 = 0.0008 rad, delta v 1.0 x 0.008 = 0.008 m/s
    assert (acc.dax, acc.dvx, acc.dt_s, acc.n) == pytest.approx((0.0008, 0.008, 0.008, 2))
    assert not acc.add(ImuSample(12000, (math.nan, 0.0, -G), (0.0, 0.0, 0.0)))
    assert not acc.add(ImuSample(8000, (0.0, 0.0, -G), (0.0, 0.0, 0.0)))  # not newer
    assert acc.dt_s == pytest.approx(0.008)


def test_bad_samples_never_raise() -> None:
    ekf = Ekf(EkfParams(), ORIGIN)
    ekf.imu(ImuSample(0, (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0)))
    ekf.gnss(GnssFix(0, math.nan, 8.5, 488.0, (0.0, 0.0, 0.0), 3, 10, 1.0, 1.5, 0.8, 1.2, 0.0))
    e = ekf.estimate()
    assert not e.attitude_valid and not e.local_position_valid


# --- alignment and convergence --------------------------------------------------------------
def test_levels_from_accel_and_aligns_heading_from_mag_at_rest() -> None:
    _, rows = fly(3.0, yaw_rad=1.2)  # hovering, heading 1.2 rad
    last = rows[-1]
    e = last.est
    assert e.attitude_valid
    # at rest tilt and horizontal accel bias are indistinguishable: the level is as good as
    # the bias, 0.054 m/s^2 (1 sigma, sim/sensors.py) / g = 5.5 mrad -> < 1 deg at 3 sigma
    assert abs(e.roll_rad) < math.radians(1.0)
    assert abs(e.pitch_rad) < math.radians(1.0)
    assert abs(wrap_pi(e.yaw_rad - 1.2)) < math.radians(2.0)


def test_converges_from_a_wrong_initial_position_within_two_seconds() -> None:
    # believed 58 m off horizontally and 20 m low: the first usable fix resets both
    _, rows = fly(6.0, init_pos=(50.0, -30.0, 0.0))
    assert h_err(rows[0]) > 50.0
    for r in between(rows, 2.0, 6.0):
        assert h_err(r) < 1.5
        assert abs(r.est.pos_ned_m[2] - r.truth.pos_ned_m[2]) < 1.5
        assert r.est.local_position_valid


def test_heading_converges_from_the_magnetometer() -> None:
    # started 1 rad (57 deg) off: the heading fusion pulls it in, not an alignment reset
    _, rows = fly(8.0, init_yaw=1.0, every=5)
    # first fusion at alignment (0.1 s): gain P/(P + R) = 0.25/(0.25 + 0.09) = 0.74, so
    # 1 rad -> 0.26 rad left; a reset would leave ~0
    first = between(rows, 0.1, 0.2)[0]
    assert 0.2 < wrap_pi(first.est.yaw_rad) < 0.35
    for r in between(rows, 3.0, 8.0):
        err = wrap_pi(r.est.yaw_rad - yaw_from_quat(r.truth.quat_wxyz))
        assert abs(err) < math.radians(3.0)


# --- tracking -------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_tracks_a_5_m_s_straight_leg_within_a_metre(seed: int) -> None:
    _, rows = fly(45.0, seed=seed)
    leg = between(rows, 7.0, 45.0)  # at 5 m/s after the 2 s ramp
    errs = [h_err(r) for r in leg]
    rms = math.sqrt(sum(x * x for x in errs) / len(errs))
    assert rms < 1.0
    assert max(errs) < 1.5  # the receiver's own error (0.7 m RMS, 30 s correlated) dominates
    for r in leg:
        assert abs(r.est.vel_ned_m_s[0] - 5.0) < 0.15
        assert r.est.local_position_valid and r.est.global_position_valid
        # eph now carries the receiver's correlated error (its own eph, ~0.9-1.0 m here),
        # which fusing fixes as if white cannot remove: it used to read < 1.0 m from the
        # covariance alone while the error reached 1.5 m; now it bounds the error honestly
        assert 0.5 < r.est.eph_m < 1.5
        assert h_err(r) < 2.0 * r.est.eph_m


def test_estimate_stays_close_to_the_receiver_it_follows() -> None:
    """What the filter adds on top of the receiver's own (correlated) error is small: the
    estimate minus the truth stays within 0.35 m RMS of the last fix minus the truth."""
    suite = SensorSuite(SensorParams(), ORIGIN, np.random.default_rng(4))
    ekf = Ekf(EkfParams(), ORIGIN, init_pos_ned_m=(0.0, 0.0, -20.0))
    states = truth_states(40.0)
    gnss_err = (0.0, 0.0)
    added: list[float] = []
    for k, s in enumerate(states):
        t_us = k * DT_US
        ekf.imu(suite.imu(s, t_us))
        if k % 5 == 0:
            ekf.baro(suite.baro(s, t_us))
            ekf.mag(suite.mag(s, t_us))
        fix = suite.gnss(s, t_us)
        if fix is not None:
            ekf.gnss(fix)
            n, e, _ = ORIGIN.to_ned(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m)
            then = states[fix.time_us // DT_US].pos_ned_m
            gnss_err = (n - then[0], e - then[1])
        if k % 25 == 0 and t_us > 3_000_000:
            p = ekf.estimate().pos_ned_m
            added.append(math.hypot(p[0] - s.pos_ned_m[0] - gnss_err[0],
                                    p[1] - s.pos_ned_m[1] - gnss_err[1]))  # fmt: skip
    assert math.sqrt(sum(x * x for x in added) / len(added)) < 0.35


# --- GNSS faults ----------------------------------------------------------------------------
def test_a_20_m_gnss_glitch_is_rejected() -> None:
    ekf, rows = fly(30.0, glitch=(20.0, 25.0, 20.0))
    before = max(h_err(r) for r in between(rows, 18.0, 20.0))
    during = between(rows, 20.0, 25.0)
    # the figure: the estimate moves < 2 m (here: its error stays < 2 m)
    assert max(h_err(r) for r in during) < 2.0
    assert max(h_err(r) for r in during) < before + 0.5
    assert ekf.status().gnss_pos_rejections >= 45  # 10 Hz x 5 s, all refused
    assert ekf.status().gnss_resets == 0
    assert not during[-1].est.gps_healthy
    assert during[-1].est.local_position_valid  # velocity aids
    assert all(h_err(r) < 1.5 for r in between(rows, 26.0, 30.0))


def test_a_persistent_offset_is_accepted_after_the_reset_timeout() -> None:
    # PX4 behaviour: position refused for 7 s while the receiver claims a good fix -> reset
    ekf, rows = fly(30.0, glitch=(15.0, 30.0, 20.0))
    assert all(h_err(r) < 2.0 for r in between(rows, 15.0, 21.9))
    assert all(abs(h_err(r) - 20.0) < 2.0 for r in between(rows, 22.5, 30.0))
    assert ekf.status().gnss_resets == 1


def test_covariance_grows_and_validity_drops_during_an_outage() -> None:
    _, rows = fly(45.0, outage=(20.0, 40.0))
    out = between(rows, 20.2, 40.0)
    ephs = [r.est.eph_m for r in out]
    assert all(b >= a for a, b in itertools.pairwise(ephs))  # monotonic growth
    assert ephs[-1] > 5.0 > ephs[0]
    # valid while dead reckoning is young, invalid after EKF2_NOAID_TOUT (5 s) at the latest
    assert out[0].est.local_position_valid
    assert not any(r.est.local_position_valid for r in between(rows, 25.2, 40.0))
    assert not out[-1].est.gps_healthy
    # the covariance covers the dead-reckoning drift (the error added since the outage began;
    # the receiver's correlated error before it is not in P, as in any GNSS-aided EKF)
    e0 = h_err(out[0])
    assert all(h_err(r) - e0 < 3.0 * r.est.eph_m for r in out)
    after = between(rows, 41.0, 45.0)
    assert all(r.est.local_position_valid and h_err(r) < 1.5 for r in after)


# --- health, determinism --------------------------------------------------------------------
def test_sensor_health_follows_arrivals() -> None:
    _, rows = fly(3.0)
    e = rows[-1].est
    assert e.gyro_healthy and e.accel_healthy and e.baro_healthy and e.mag_healthy
    assert e.gps_healthy


def test_same_seed_same_estimates() -> None:
    _, a = fly(12.0, seed=7)
    _, b = fly(12.0, seed=7)
    _, c = fly(12.0, seed=8)
    assert [r.est for r in a] == [r.est for r in b]
    assert [r.est for r in a] != [r.est for r in c]


def test_covariance_stays_symmetric_positive_definite() -> None:
    ekf, _ = fly(20.0, glitch=(10.0, 12.0, 20.0))
    p = ekf.covariance
    assert np.allclose(p, p.T, atol=1e-12)
    assert np.linalg.eigvalsh(0.5 * (p + p.T)).min() > 0.0
