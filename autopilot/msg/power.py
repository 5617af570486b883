"""Power messages: the battery monitor and the ESCs' telemetry (PX4's battery_status input
from a power module, and esc_status).

The simulator's models (``sim.battery_monitor``, ``sim.esc_telemetry``) publish these; the
battery estimator and the motor-failure detector consume them. They carry measurements
(noisy, quantised) only, never the true state.
"""

from __future__ import annotations

from dataclasses import dataclass

Esc6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True, slots=True)
class BatteryMonitorSample:
    """One power-module reading (an analog module's ADC pair or an INA226)."""

    time_us: int
    voltage_v: float
    """Pack terminal voltage (under load: it sags by R_int x current)."""
    current_a: float
    """Current drawn from the pack (positive discharging)."""


@dataclass(frozen=True, slots=True)
class EscStatus:
    """One telemetry frame from the six ESCs (rotor 1..6), as bidirectional DShot / BLHeli
    telemetry delivers it."""

    time_us: int
    rpm: Esc6
    """Mechanical rotor speed, rev/min (>= 0; 0 when the ESC sees no commutation)."""
    current_a: Esc6
    """Current each ESC draws from the pack."""
