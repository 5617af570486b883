"""What fixes a run (``VehicleConfig``) and the rates the composition root steps at.

Kept apart from the vehicle's assembly so that a run can be described (CLI, benches,
tests, harnesses) without building one, and so the rates are read in one place.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np

from autopilot.lib.geodesy import PX4_SITL_HOME, GeoOrigin
from sim.battery_monitor import BatteryMonitorParams
from sim.esc_telemetry import EscTelemetryParams
from sim.gnss_receiver import GnssReceiverParams
from sim.sensors import SensorParams
from sim.vehicle_params import DEFAULT_VEHICLE, VehicleParams
from sim.world import Scenario, default_scenario

if TYPE_CHECKING:
    from sim.fire import FireModel

FAST_RATE_HZ: Final = 250
OUTER_RATE_HZ: Final = 50
SLOW_SENSOR_RATE_HZ: Final = 50
EKF_AUX_RATE_HZ: Final = 10
"""Baro and mag samples go to the EKF at 5 Hz each, interleaved on a 10 Hz divider (each
fusion costs ~40-60 us of numpy; the 50 Hz samples still feed HIGHRES_IMU and
SCALED_PRESSURE). Height and heading change slowly; GNSS corrects both as well."""
WIND_EST_RATE_HZ: Final = 10
ESC_TELEMETRY_RATE_HZ: Final = 25
"""ESC telemetry frames, each checked by the motor-failure detector (always on): ~10 us per
frame for both in the tick, so 50 Hz cost ~8 % of lockstep speed and 25 Hz ~1 %; detection
takes 140 ms instead of 120 ms (FD_ACT_MOT_TOUT 80 ms + spin-down + a frame). Checked
on the slow-sensor ticks."""
# The power module is read, and the battery estimate updated, on the aux divider (10 Hz:
# the failsafe judges the level at 5 Hz, the estimate's filters have 0.5-1 s time constants).
GNSS_RECEIVER = GnssReceiverParams()
"""The vehicle's receiver: 10 Hz with 100 ms latency; each fix costs ~100 us in the
receiver and ~140 us in the EKF (5 Hz would halve both, as PX4's Gazebo GPS plugin)."""
FIRE_LOG_PERIOD_S: Final = 10.0
"""fire.npz keeps the fire's state every this many seconds (the report's perimeters)."""
# written as literals so that the compiled tick inlines them (an expression would be a
# dictionary lookup per use: this module is not compiled); a test holds them to the rate
FAST_DT_US: Final = 4_000
"""US_PER_S // FAST_RATE_HZ."""
FAST_DT_S: Final = 0.004
"""FAST_DT_US / US_PER_S (the same double)."""


def fire_model(scenario: Scenario, seed: np.random.SeedSequence) -> FireModel | None:
    """The scenario's fire (arrival times computed once, ~0.3 s per km^2), or None."""
    if scenario.fire is None:
        return None
    from sim.fire import FireModel  # here: it pulls in scipy.sparse (~0.3 s of start-up)

    return FireModel(scenario.fire, scenario, np.random.default_rng(seed))


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """Everything that fixes a run: identity, home, airframe, seed, preloaded plans."""

    instance: int = 0
    home: GeoOrigin = PX4_SITL_HOME
    vehicle: VehicleParams = DEFAULT_VEHICLE
    sensors: SensorParams = field(default_factory=SensorParams)
    seed: int = 0
    links: int = 2
    auto_start: bool = False  # arm and start the stored mission once arming checks pass
    scenario: Scenario = field(default_factory=default_scenario)
    """The world (obstacles, GPS-degraded areas, wind, seed). Its map is laid about
    ``home``: a scenario whose home differs is moved there (see :meth:`run_scenario`)."""
    gnss: GnssReceiverParams = GNSS_RECEIVER
    scenario_path: Path | None = None
    """The file ``scenario`` was read from (None: the shipped default or built in code);
    written to the log's run.json so that the flight report draws the same map."""
    battery_monitor: BatteryMonitorParams = field(default_factory=BatteryMonitorParams)
    esc_telemetry: EscTelemetryParams = field(default_factory=EscTelemetryParams)
    spawn_ned_m: tuple[float, float] = (0.0, 0.0)
    """Where the plant starts, metres north and east of ``home`` (the world's origin): a
    fleet's vehicles stand apart in one world (autopilot/sitl/fleet.py). Home as the stack
    knows it is where it arms, as in PX4."""
    fleet_index: int = 0
    """Which vehicle of a fleet: vehicle k > 0 draws its own streams (sensor noise...) from
    SeedSequence([seed, scenario seed, k]); vehicle 0 flies exactly as a lone vehicle."""

    @property
    def run_scenario(self) -> Scenario:
        """The scenario with ``home`` as its origin (obstacles keep their NED offsets)."""
        sc = self.scenario
        return sc if sc.home == self.home else replace(sc, home=self.home)

    @property
    def seed_sequence(self) -> np.random.SeedSequence:
        """Every generator of the run spawns from SeedSequence([seed, scenario seed]):
        the same pair gives the same flight, changing either changes every process."""
        if self.fleet_index > 0:
            return np.random.SeedSequence([self.seed, self.scenario.seed, self.fleet_index])
        return np.random.SeedSequence([self.seed, self.scenario.seed])

    @property
    def sysid(self) -> int:
        return 1 + self.instance
