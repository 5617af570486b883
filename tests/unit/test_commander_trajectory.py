"""Onboard trajectories: Commander.follow_trajectory flies p(t) with v/a feedforward."""

from __future__ import annotations

import math

import pytest

from autopilot.commander.px4_modes import FlightMode
from autopilot.params.registry import default_store
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from sim.world import load_scenario

NAN = math.nan
CMD_ARM = 400
CMD_TAKEOFF = 22
CMD_SET_MODE = 176
Vec3 = tuple[float, float, float]


class Circle:
    """x = r(1 - cos wt), y = r sin wt: the thesis helix's horizontal part (r 3 m, w 0.9)."""

    duration_s = 12.0
    r_m = 3.0
    w_rad_s = 0.9

    def sample(self, t_s: float) -> tuple[Vec3, Vec3, Vec3]:
        r, w = self.r_m, self.w_rad_s
        c, s = math.cos(w * t_s), math.sin(w * t_s)
        return (
            (r * (1 - c), r * s, 0.0),
            (r * w * s, r * w * c, 0.0),
            (r * w * w * c, -r * w * w * s, 0.0),
        )


@pytest.fixture(scope="module")
def hovering() -> Vehicle:
    params = default_store()
    params.set("SYS_EST_TRUTH", 1)
    v = Vehicle(VehicleConfig(scenario=load_scenario("sim/scenarios/open_field.toml")), params)
    v.run_for(1.0)
    v._command_self(CMD_ARM, (1.0, 0.0), v.estimate, v.now_us)
    # takeoff altitude is AMSL: home 488 m + 20 m
    v._command_self(CMD_TAKEOFF, (NAN,) * 6 + (508.0,), v.estimate, v.now_us)
    v.run_for(15.0)
    return v


def test_refused_on_the_ground() -> None:
    v = Vehicle(VehicleConfig(scenario=load_scenario("sim/scenarios/open_field.toml")))
    v.run_for(0.5)
    assert v.commander.follow_trajectory(Circle(), v.now_us, (0.0, 0.0, 0.0), 0.0) == (
        "Trajectory denied: vehicle not flying"
    )
    assert not v.commander.trajectory_active


def test_circle_is_tracked_then_held_and_cleared_by_a_mode_change(hovering: Vehicle) -> None:
    v = hovering
    origin = v.plant.pos_ned_m
    assert abs(origin[2] + 20.0) < 0.5
    start = v.now_us
    assert v.commander.follow_trajectory(Circle(), start, origin, 0.0) is None
    assert v.commander.mode is FlightMode.OFFBOARD and v.commander.trajectory_active
    ref = Circle()
    worst_m = 0.0
    while v.now_us - start < 12_000_000:
        v.tick()
        t = (v.now_us - start) * 1e-6
        if t > 3.0:  # after the thesis's 3 s transient
            p, _, _ = ref.sample(t)
            target = (origin[0] + p[0], origin[1] + p[1], origin[2] + p[2])
            worst_m = max(worst_m, math.dist(v.plant.pos_ned_m, target))
    # 1 % of the 3 m amplitude is 0.03 m; the truth-fed cascade with feedforward stays
    # within a few centimetres (measured 0.09 m max in 3-D including the climb transient)
    assert worst_m < 0.2
    # past its duration the last point is held: p(12 s) = (3(1 - cos 10.8), 3 sin 10.8, 0)
    v.run_for(4.0)
    p_end, _, _ = ref.sample(12.0)
    end = (origin[0] + p_end[0], origin[1] + p_end[1], origin[2])
    assert math.dist(v.plant.pos_ned_m, end) < 0.3
    # a mode change ends the trajectory (custom main mode 4 AUTO, sub 3 LOITER)
    v._command_self(CMD_SET_MODE, (1.0, 4.0, 3.0), v.estimate, v.now_us)
    v.run_for(0.1)
    assert v.commander.mode is FlightMode.LOITER
    assert not v.commander.trajectory_active
