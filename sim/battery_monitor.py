"""The power module: the pack's terminal voltage and current as the flight controller's
ADC (or an INA226 on I2C) reads them.

Defaults are those of PX4's analog power module on a Pixhawk: a 12-bit ADC on 3.3 V behind a
voltage divider of 10.177 (BAT1_V_DIV) and a current sense of 15.391 A/V (BAT1_A_PER_V), so
one count is 3.3 / 4096 x 10.177 = 8.2 mV and 3.3 / 4096 x 15.391 = 12.4 mA. The noise is
the ESCs' switching ripple and ADC noise left after the module's RC filter (a few counts
of voltage, ~0.15 A of current). Each reading is truth + white noise, rounded to the count.

Randomness comes from the Generator passed in (normals drawn 256 at a time); same seed and
same calls -> same samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from autopilot.msg.power import BatteryMonitorSample
from sim.plant import PlantState

_ADC_VOLT_PER_COUNT: Final = 3.3 / 4096.0


@dataclass(frozen=True, slots=True)
class BatteryMonitorParams:
    """Error model of the power module (SI units)."""

    voltage_noise_v: float = 0.02
    """White noise sigma of one voltage reading (~2.5 counts)."""
    current_noise_a: float = 0.15
    """White noise sigma of one current reading (switching ripple, ~12 counts)."""
    voltage_lsb_v: float = _ADC_VOLT_PER_COUNT * 10.177
    """One ADC count of voltage (8.2 mV), the quantisation step."""
    current_lsb_a: float = _ADC_VOLT_PER_COUNT * 15.391
    """One ADC count of current (12.4 mA)."""

    def __post_init__(self) -> None:
        for name in ("voltage_noise_v", "current_noise_a", "voltage_lsb_v", "current_lsb_a"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"BatteryMonitorParams.{name} must be >= 0, got {v!r}")


def quantise(value: float, lsb: float) -> float:
    """``value`` rounded to the nearest multiple of ``lsb`` (lsb 0: unchanged)."""
    return round(value / lsb) * lsb if lsb > 0.0 else value


class BatteryMonitor:
    """Reads the pack's true terminal voltage and current; nothing reads a clock."""

    __slots__ = ("_buf", "_i", "_rng", "params")

    def __init__(self, params: BatteryMonitorParams, rng: np.random.Generator) -> None:
        self.params = params
        self._rng = rng
        self._buf: list[float] = []
        self._i = 0

    def sample(self, s: PlantState, time_us: int) -> BatteryMonitorSample:
        """One reading of the state ``s`` at ``time_us`` (both never below 0: an ADC
        reads no negative input)."""
        i = self._i
        if i + 2 > len(self._buf):
            self._buf = self._rng.standard_normal(256).tolist()
            i = 0
        self._i = i + 2
        p = self.params
        v = quantise(s.battery_voltage_v + p.voltage_noise_v * self._buf[i], p.voltage_lsb_v)
        a = quantise(s.battery_current_a + p.current_noise_a * self._buf[i + 1], p.current_lsb_a)
        return BatteryMonitorSample(time_us, v if v > 0.0 else 0.0, a if a > 0.0 else 0.0)
