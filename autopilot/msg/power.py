"""Power messages: the battery monitor and the ESCs' telemetry (PX4's battery_status input
from a power module, and esc_status).

The simulator's models (``sim.battery_monitor``, ``sim.esc_telemetry``) publish these; the
battery estimator and the motor-failure detector consume them. They carry measurements
(noisy, quantised) only, never the true state.

Records here are ``@dataclass(init=False)`` with ``Final`` fields and a written-out
``__init__``: mypyc compiles that constructor natively (a dataclass-generated one is an
interpreted call per object, ~0.7 us); mypy keeps the fields read-only, so hashing them
by value (``unsafe_hash``) stays as safe as it was when they were frozen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

Esc6 = tuple[float, float, float, float, float, float]


@dataclass(init=False, slots=True, unsafe_hash=True)
class BatteryMonitorSample:
    """One power-module reading (an analog module's ADC pair or an INA226)."""

    time_us: Final[int]
    voltage_v: Final[float]
    """Pack terminal voltage (under load: it sags by R_int x current)."""
    current_a: Final[float]
    """Current drawn from the pack (positive discharging)."""

    def __init__(self, time_us: int, voltage_v: float, current_a: float) -> None:
        self.time_us = time_us
        self.voltage_v = voltage_v
        self.current_a = current_a


@dataclass(init=False, slots=True, unsafe_hash=True)
class EscStatus:
    """One telemetry frame from the six ESCs (rotor 1..6), as bidirectional DShot / BLHeli
    telemetry delivers it."""

    time_us: Final[int]
    rpm: Final[Esc6]
    """Mechanical rotor speed, rev/min (>= 0; 0 when the ESC sees no commutation)."""
    current_a: Final[Esc6]
    """Current each ESC draws from the pack."""

    def __init__(self, time_us: int, rpm: Esc6, current_a: Esc6) -> None:
        self.time_us = time_us
        self.rpm = rpm
        self.current_a = current_a
