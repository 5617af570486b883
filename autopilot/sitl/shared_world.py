"""The parts of the world a fleet shares: one fire and one wind field, built once.

A lone vehicle builds its own fire model and wind in ``Vehicle.__init__``. A fleet
(autopilot/sitl/fleet.py) builds them here, once, from the first vehicle's seed streams,
and hands the same objects to every vehicle: every camera reads the same fire cells, and
the wind is sampled once per fast tick (:meth:`SharedWorld.step_wind`) and written to each
vehicle before it steps. So a fleet of one flies exactly as a lone vehicle (same streams,
same call order).

The wind's turbulence is one Dryden field sampled at the lead vehicle (its altitude and
airspeed set the time scales): vehicles a few hundred metres apart feel the same gust,
which ignores the field's spatial decorrelation (its length scales are 50-500 m at survey
heights), a simplification kept for one draw per tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.sitl.vehicle_config import VehicleConfig, fire_model
from sim.thermal_camera import FireField
from sim.wind import WindModel, WindParams, scenario_wind_params

Vec3 = tuple[float, float, float]
WIND_STREAM = 2
FIRE_STREAM = 3
"""Indices of the wind's and the fire's streams among the 7 a Vehicle spawns (vehicle.py)."""


@dataclass(slots=True)
class SharedWorld:
    """The fleet's one fire (time-indexed: every reader sees the same cells at a time) and
    one wind model (stateful: stepped once per tick by the fleet, never by a vehicle)."""

    fire: FireField | None
    wind_params: WindParams
    wind: WindModel
    wind_ned_m_s: Vec3
    """The wind of the current tick (truth), what every vehicle's plant feels."""

    @property
    def wind_varies(self) -> bool:
        """False for a steady wind: :meth:`step_wind` would return the mean every tick."""
        wp = self.wind_params
        return wp.turbulence_w20_m_s > 0.0 or bool(wp.gusts)

    @classmethod
    def from_config(cls, config: VehicleConfig) -> SharedWorld:
        """The world of ``config``'s scenario from its seed streams (the lead vehicle's)."""
        children = config.seed_sequence.spawn(7)
        scenario = config.run_scenario
        sw = scenario.wind
        wind_rng = np.random.default_rng(children[WIND_STREAM])
        wp = scenario_wind_params(
            sw.speed_m_s, sw.from_deg, sw.w20_m_s, sw.gust_m_s, sw.gust_interval_s, wind_rng
        )
        fire = fire_model(scenario, children[FIRE_STREAM])
        return cls(fire, wp, WindModel(wp, wind_rng), wp.mean_ned_m_s)

    def step_wind(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3, t_us: int, dt_s: float) -> Vec3:
        """Advance the wind to ``t_us`` at the lead vehicle's true position and velocity."""
        w = self.wind.sample(pos_ned_m, vel_ned_m_s, t_us, dt_s)
        self.wind_ned_m_s = w
        return w
