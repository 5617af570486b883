"""Fleets in one world (autopilot/sitl/fleet.py): PX4's numbering, one fire and one wind."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from autopilot.lib.geodesy import GeoOrigin
from autopilot.params.registry import default_store
from autopilot.sitl.fleet import (
    SPAWN_SPACING_M,
    Fleet,
    fleet_configs,
    fleet_options,
    spawn_ned_m,
)
from autopilot.sitl.runner import RunOptions
from autopilot.sitl.shared_world import SharedWorld
from autopilot.sitl.vehicle import Vehicle
from autopilot.sitl.vehicle_config import VehicleConfig
from sim.world import Wind, load_scenario, resolve_scenario


def _fire_config(seed: int = 3) -> VehicleConfig:
    scenario = load_scenario(resolve_scenario("fire_survey"))
    return VehicleConfig(seed=seed, scenario=scenario, home=scenario.home)


def _gusty_config(seed: int = 3) -> VehicleConfig:
    """The open field with moderate turbulence and gusts: a wind that changes every tick."""
    base = VehicleConfig(seed=seed)
    wind = Wind(speed_m_s=5.0, from_deg=200.0, turbulence="moderate", gust_m_s=4.0,
                gust_interval_s=5.0)  # fmt: skip
    return replace(base, scenario=replace(base.scenario, wind=wind))


def _fleet(cfg: VehicleConfig, n: int) -> Fleet:
    return Fleet.build(cfg, [default_store() for _ in range(n)])


def test_fleet_follows_px4_multi_vehicle_numbering() -> None:
    # PX4 SITL instance i: MAV_SYS_ID i+1, API 14580+i -> 14540+i, GCS 18570+i -> 14550
    configs = fleet_configs(VehicleConfig(), 3)
    assert [c.sysid for c in configs] == [1, 2, 3]
    assert [c.fleet_index for c in configs] == [0, 1, 2]
    opts = fleet_options(RunOptions(log_dir=Path("logs")), 0, 3)
    assert [(o.api_local_port, o.api_remote_port) for o in opts] == [
        (14580, 14540), (14581, 14541), (14582, 14542)
    ]  # fmt: skip
    assert [(o.gcs_local_port, o.gcs_remote_port) for o in opts] == [
        (18570, 14550), (18571, 14550), (18572, 14550)
    ]  # fmt: skip
    assert [o.log_dir for o in opts] == [Path("logs/vehicle1"), Path("logs/vehicle2"),
                                         Path("logs/vehicle3")]  # fmt: skip


def test_instances_above_9_send_their_api_link_to_14549_as_px4() -> None:
    # px4-rc.mavlink: [ $px4_instance -gt 9 ] && udp_offboard_port_remote=14549, so the
    # 11th vehicle does not send its API link to the ground station's 14550
    opts = fleet_options(RunOptions(), 0, 12)
    assert [o.api_remote_port for o in opts[8:]] == [14548, 14549, 14549, 14549]
    assert [o.api_local_port for o in opts[8:]] == [14588, 14589, 14590, 14591]
    assert all(o.gcs_remote_port == 14550 for o in opts)


def test_fleet_from_a_later_instance_keeps_the_numbering_and_any_port_stays_any() -> None:
    configs = fleet_configs(VehicleConfig(instance=4), 2)
    assert [c.sysid for c in configs] == [5, 6]
    base = RunOptions(**RunOptions.ports_for_instance(4), log_dir=None)  # type: ignore[arg-type]
    opts = fleet_options(replace(base, api_local_port=0), 4, 2)
    assert [o.api_remote_port for o in opts] == [14544, 14545]
    assert [o.api_local_port for o in opts] == [0, 0]  # 0: the OS picks a free port
    assert [o.gcs_local_port for o in opts] == [18574, 18575]
    assert all(o.log_dir is None for o in opts)


def test_fleet_size_is_checked() -> None:
    with pytest.raises(ValueError, match=r"1\.\.50"):
        fleet_configs(VehicleConfig(), 0)
    store = default_store()
    with pytest.raises(ValueError, match="its own ParamStore"):
        Fleet.build(VehicleConfig(), [store, store])  # one MAV_SYS_ID cannot be two sysids


def test_vehicles_spawn_3_m_apart_on_a_line_north() -> None:
    fleet = _fleet(VehicleConfig(), 3)
    for k, v in enumerate(fleet.vehicles):
        n, e, d = v.plant.pos_ned_m
        assert (n, e, d) == (SPAWN_SPACING_M * k, 0.0, 0.0) == (*spawn_ned_m(k), 0.0)
    # the EKF starts where its vehicle stands: 3 m north is 3 m north in its estimate
    est = [v.estimate.pos_ned_m for v in fleet.vehicles]
    assert est[1][0] - est[0][0] == pytest.approx(3.0, abs=0.2)
    # every vehicle shares one geodetic origin (the world's), so lat/lon agree with NED
    assert all(v.config.home == fleet.vehicles[0].config.home for v in fleet.vehicles)


def test_a_spawn_point_inside_an_obstacle_is_refused() -> None:
    from sim.world import Obstacle

    base = VehicleConfig()
    shed = Obstacle("shed", "building", ((5.0, -1.0), (5.0, 1.0), (7.0, 1.0), (7.0, -1.0)), 3.0)
    cfg = replace(base, scenario=replace(base.scenario, obstacles=(shed,)))
    _fleet(cfg, 2)  # vehicles at n = 0 and 3 m: clear of the shed (n 5..7)
    with pytest.raises(
        ValueError, match=r"vehicle 3's spawn point \(6, 0\) m is inside obstacle 'shed'"
    ):
        _fleet(cfg, 3)


def test_every_camera_reads_the_one_fire() -> None:
    fleet = _fleet(_fire_config(), 2)
    a, b = (v.payload_sim for v in fleet.vehicles)
    assert a.fire is not None and a.fire is b.fire is fleet.world.fire  # built once
    # both cameras at the same true pose over the burning ignition area at t = 300 s, nadir:
    # the fire cells each frame reports as fires are the same cells of the same fire
    now_us = 300_000_000
    pose = ((200.0, -300.0, -40.0), 0.0, 0.0)
    fa = a.capture(now_us, *pose)
    fb = b.capture(now_us, *pose)
    assert fa is not None and fb is not None
    cells_a = {(t.true_n_m, t.true_e_m) for t in a.truth if not t.false_alarm}
    cells_b = {(t.true_n_m, t.true_e_m) for t in b.truth if not t.false_alarm}
    assert len(cells_a) >= 3  # the fire is ~0.8 ha at 5 min (docs/fire_model.md): many cells
    assert cells_a == cells_b
    # ... and at a later time both see the fire grown, the same way
    burning = a.fire.burning_cells_in(100.0, 300.0, -400.0, -200.0, 600.0)
    assert burning.shape[0] > len(cells_a)
    assert (b.fire.burning_cells_in(100.0, 300.0, -400.0, -200.0, 600.0) == burning).all()


def test_the_wind_is_sampled_once_per_tick_and_felt_by_every_vehicle() -> None:
    fleet = _fleet(_gusty_config(), 3)
    world = fleet.world
    assert world.wind_varies

    class Counting:
        def __init__(self, inner: object) -> None:
            self.inner = inner
            self.calls = 0

        def sample(self, *args: object) -> tuple[float, float, float]:
            self.calls += 1
            return self.inner.sample(*args)  # type: ignore[attr-defined]

    counter = Counting(world.wind)
    world.wind = counter  # type: ignore[assignment]
    seen = set()
    for _ in range(250):  # 1 s at 250 Hz
        fleet.tick()
        winds = {v.wind_ned_m_s for v in fleet.vehicles}
        assert winds == {world.wind_ned_m_s}
        seen.add(world.wind_ned_m_s)
    assert counter.calls == 250  # once per tick, not once per vehicle (750)
    assert len(seen) > 200  # turbulence: a new wind (nearly) every tick


def test_a_fleet_of_one_flies_as_a_lone_vehicle_bit_for_bit() -> None:
    cfg = _gusty_config(seed=7)
    lone = Vehicle(cfg, default_store())
    fleet = _fleet(cfg, 1)
    for _ in range(500):
        lone.tick()
        fleet.tick()
    assert fleet.vehicles[0].plant == lone.plant
    assert fleet.vehicles[0].imu == lone.imu
    assert fleet.vehicles[0].wind_ned_m_s == lone.wind_ned_m_s


def test_same_seed_same_flight_per_vehicle_and_vehicles_draw_their_own_noise() -> None:
    cfg = _gusty_config(seed=11)
    one, two = _fleet(cfg, 2), _fleet(cfg, 2)
    one.run_for(2.0)
    two.run_for(2.0)
    for a, b in zip(one.vehicles, two.vehicles, strict=True):
        assert a.plant == b.plant
        assert a.imu == b.imu
        assert a.gnss == b.gnss
    # vehicle 1 has its own streams: its IMU noise is not vehicle 0's
    assert one.vehicles[0].imu.accel_body_m_s2 != one.vehicles[1].imu.accel_body_m_s2


def test_shared_world_uses_the_lead_vehicle_streams() -> None:
    cfg = _gusty_config(seed=5)
    w = SharedWorld.from_config(cfg)
    lone = Vehicle(cfg, default_store())
    # same gust schedule as the lone vehicle's own wind (drawn from the same stream)
    assert w.wind_params == lone.wind_model.params


def test_other_homes_work_too() -> None:
    home = GeoOrigin(45.06, 7.66, 240.0)  # Turin
    fleet = _fleet(replace(VehicleConfig(), home=home), 2)
    fleet.run_for(0.2)
    fix = fleet.vehicles[1].gnss
    assert fix is not None
    # 3 m north of home: 3 / 6_371_000 rad = 2.7e-5 deg (GNSS noise ~1 m: within 2e-5 deg)
    assert fix.lat_deg - home.lat_deg == pytest.approx(2.7e-5, abs=2.5e-5)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--vehicles", "0"], "--vehicles: 0 out of range 1..50"),
        (["--vehicles", "51"], "--vehicles: 51 out of range 1..50"),
        (["--vehicles", "3", "--instance", "199"], "--vehicles: instances 199..+3 pass 200"),
    ],
)
def test_a_bad_fleet_size_stops_start_up_with_one_line(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from autopilot.sitl.cli import main

    assert main(["run", *argv]) == 2
    assert capsys.readouterr().err.strip() == f"hexsitl: error: {message}"
