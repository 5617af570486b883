"""The FaultSink the flight stack's failure injector talks to: the simulator's injector, wired
into one vehicle's simulated parts.

The stack (autopilot/commander/failure_injection.py) decides the COMMAND_ACK and calls
``inject``; :class:`sim.fault_injector.FaultInjector` says whether the failure can be
produced and keeps it in force; this adapter, the only place that sees both, puts the
effect into the vehicle: the failing sensor and receiver wrappers, the plant's failed
motor mask, the battery's lost charge.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from autopilot.msg.fault import FAILURE_UNIT_SYSTEM_BATTERY, FAILURE_UNIT_SYSTEM_MOTOR
from sim.fault_injector import FaultInjector

if TYPE_CHECKING:
    from autopilot.sitl.vehicle import Vehicle

_RNG_TAG = 420  # MAV_CMD_INJECT_FAILURE: the failing sensors' stream is [seed, 420]


class VehicleFaults:
    """A :class:`~autopilot.msg.fault.FaultSink` acting on ``vehicle``'s simulated parts."""

    __slots__ = ("_vehicle", "active", "sim")

    def __init__(self, vehicle: Vehicle, seed: int) -> None:
        self._vehicle = vehicle
        self.sim = FaultInjector(np.random.default_rng([seed, _RNG_TAG]))
        self.active = False
        """A failure has been injected in this flight: the vehicle's tick gate (a plain
        attribute, read every tick)."""

    @property
    def motors_failed(self) -> int:
        """Motors with no power (bit i = motor i+1), as the plant step takes them."""
        return self.sim.motors_failed

    def inject(self, unit: int, failure_type: int, instance: int) -> bool:
        """The simulator's answer; when it can produce the failure, its effect at once."""
        sim = self.sim
        if not sim.inject(unit, failure_type, instance):
            return False
        self.active = self.active or sim.active
        v = self._vehicle
        if unit == FAILURE_UNIT_SYSTEM_MOTOR:
            v.failed_motor_mask = sim.motors_failed
        elif unit == FAILURE_UNIT_SYSTEM_BATTERY:
            v.plant = sim.drain_battery(v.plant, v.config.vehicle.battery.capacity_ah * 3600.0)
        elif sim.sensors_touched:
            v.sensors, v.gnss_receiver = sim.wrap_sensors(
                v.sensors, v.gnss_receiver, v.config.home, (v.imu, v.baro, v.mag, v.gnss)
            )
        return True
