"""SYS_EST_TRUTH as an override in the composition root: the EKF never sees truth and keeps
running; the stack flies on truth exactly while the override is swapped in."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from autopilot.estimation.ekf import Ekf, EkfParams
from autopilot.estimation.estimator import NavEstimator
from autopilot.lib.geodesy import PX4_SITL_HOME
from autopilot.lib.rotation import quat_from_euler
from autopilot.msg.sensors import GnssFix, ImuSample
from autopilot.params.registry import default_store
from autopilot.sitl.truth_override import TruthOverride
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.plant import PlantState, initial_state
from sim.sensors import SensorParams, SensorSuite
from sim.vehicle_params import DEFAULT_VEHICLE

HOME = PX4_SITL_HOME


def _nav() -> NavEstimator:
    return NavEstimator(Ekf(EkfParams.from_params(default_store().get), HOME, (0.0, 0.0, 0.0)))


def _fix(t_us: int, fix_type: int = 3) -> GnssFix:
    return GnssFix(t_us, HOME.lat_deg, HOME.lon_deg, HOME.alt_m, (0.0, 0.0, 0.0), fix_type,
                   12, 1.0, 1.5, 0.8, 1.2, 0.0)  # fmt: skip


class Plant:
    """A mutable holder for the simulated state the override reads."""

    def __init__(self) -> None:
        s = initial_state(DEFAULT_VEHICLE)
        self.state: PlantState = replace(
            s,
            pos_ned_m=(3.0, -4.0, -10.0),
            vel_ned_m_s=(1.0, 0.5, -0.2),
            quat_wxyz=quat_from_euler(0.05, -0.1, 1.2),
        )

    def __call__(self) -> PlantState:
        return self.state


def _imus(n: int) -> list[ImuSample]:
    suite = SensorSuite(SensorParams(), HOME, np.random.default_rng(7))
    s = initial_state(DEFAULT_VEHICLE)
    return [suite.imu(s, 4000 * (i + 1)) for i in range(n)]


def test_the_estimate_is_truth_and_the_rates_are_the_imus() -> None:
    plant = Plant()
    ov = TruthOverride(_nav(), plant)
    imu = _imus(1)[0]
    ov.on_gnss(_fix(0))
    ov.advance(imu.time_us, imu)
    est = ov.current()
    s = plant.state
    assert (est.pos_ned_m, est.vel_ned_m_s, est.quat_wxyz) == (
        s.pos_ned_m,
        s.vel_ned_m_s,
        s.quat_wxyz,
    )
    assert est.rates_body_rad_s == imu.gyro_rad_s
    assert est.accel_body_m_s2 == imu.accel_body_m_s2
    # validity from the receiver: a 3D fix 4 ms old; eph 0.3 x the fix's 1.0 m
    assert est.local_position_valid and est.global_position_valid
    assert est.eph_m == pytest.approx(0.3) and est.epv_m == pytest.approx(0.45)
    inner = ov.inner()
    assert inner.quat_wxyz == s.quat_wxyz and inner.rates_body_rad_s == imu.gyro_rad_s
    assert ov.latest() is est
    assert ov.status() is None and ov.variances() is None


def test_the_ekf_underneath_gets_exactly_the_sensor_stream() -> None:
    # the same samples through the override and straight into a NavEstimator: same EKF
    plant = Plant()
    ov = TruthOverride(_nav(), plant)
    direct = _nav()
    for i, imu in enumerate(_imus(200)):  # 0.8 s at 250 Hz, a fix every 100 ms
        plant.state = replace(plant.state, pos_ned_m=(0.01 * i, 0.0, -10.0))  # truth moves
        ov.advance(imu.time_us, imu)
        direct.advance(imu.time_us, imu)
        if i % 25 == 0:
            ov.on_gnss(_fix(imu.time_us))
            direct.on_gnss(_fix(imu.time_us))
    assert ov.nav.current() == direct.current()
    assert ov.nav.variances() == direct.variances()
    assert ov.nav.inner().quat_wxyz == direct.inner().quat_wxyz
    assert ov.current().pos_ned_m == (1.99, 0.0, -10.0)  # truth: 0.01 x 199


def test_activate_serves_truth_at_once_with_the_last_fix() -> None:
    plant = Plant()
    ov = TruthOverride(_nav(), plant)
    imu = _imus(1)[0]
    ov.activate(300_000, imu, _fix(250_000))
    est = ov.current()
    assert est.time_us == 300_000 and est.pos_ned_m == plant.state.pos_ned_m
    assert est.local_position_valid  # the 50 ms old fix
    ov.activate(300_000, imu, None)  # no fix yet: truth, but no valid position
    assert ov.latest().pos_ned_m == plant.state.pos_ned_m
    with pytest.raises(RuntimeError):
        TruthOverride(_nav(), plant).inner()


def test_the_vehicle_swaps_the_override_in_and_out() -> None:
    v = Vehicle(VehicleConfig(links=1))
    v.run_for(1.0)
    assert v.estimator is v.nav
    v.params.set("SYS_EST_TRUTH", 1)
    assert v.estimator is v.truth_override
    assert v.estimate.pos_ned_m == v.plant.pos_ned_m  # at once, before the next tick
    v.run_for(0.2)
    assert v.estimator.current().quat_wxyz == v.plant.quat_wxyz
    v.params.set("SYS_EST_TRUTH", 0)
    assert v.estimator is v.nav
    # latest() is the EKF's, built now, not the one from before the truth period
    assert v.estimate.time_us == v.nav.ekf.estimate().time_us
    assert v.estimate.pos_ned_m != v.plant.pos_ned_m


def test_a_vehicle_started_with_sys_est_truth_1_flies_on_truth_from_the_start() -> None:
    params = default_store()
    params.set("SYS_EST_TRUTH", 1)
    v = Vehicle(VehicleConfig(links=1), params)
    assert v.estimator is v.truth_override
    assert v.estimate.pos_ned_m == v.plant.pos_ned_m
    v.run_for(0.5)
    assert v.estimator.current().vel_ned_m_s == v.plant.vel_ned_m_s
