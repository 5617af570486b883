"""Battery state of charge from the power module, as PX4's battery library (src/lib/battery).

Per :class:`~autopilot.msg.power.BatteryMonitorSample` (``update``):

1. coulomb counting: discharged += I dt (mAh; the raw current, PX4 ``sumDischarged``);
2. load compensation: the cell's open-circuit voltage is V / n + R_cell I (per sample, so
   that voltage and current are simultaneous), low-pass filtered (tau 1 s, as PX4);
3. the voltage-based charge: that voltage placed on a LiPo discharge curve between
   BAT1_V_EMPTY and BAT1_V_CHARGED. PX4 interpolates linearly between its 3.6 / 4.05 V; a
   LiPo's plateau makes that line up to ~10 % wrong mid-charge and puts the failsafe levels
   at the wrong charge, so a typical LiPo curve is used here, its ends (open circuit,
   compensated) set to the default airframe's pack, 3.3 and 4.2 V per cell;
4. with BAT1_CAPACITY known, the fused estimate (PX4 ``estimateStateOfCharge``): pulled
   towards the voltage-based value at the rate 3 (1 - soc_v) per second (PX4: weight
   0.03 (1 - soc_v) per sample at 100 Hz; heavier as the pack empties, to catch a bad cell
   or a wrong capacity before a deep discharge), moved down by the coulombs drawn, and
   never above 1 - discharged / capacity. Without the capacity: the voltage-based value.

The pack defaults are the default airframe's (``sim/default_vehicle.toml``: 4S 5400 mAh,
24 mOhm = 6 mOhm per cell); PX4's own defaults are a 3S pack of unknown capacity.
"""

from __future__ import annotations

import math
from typing import Final

from autopilot.msg.power import BatteryMonitorSample
from autopilot.params.registry import ParamDef, ParamStore

PARAMS: tuple[ParamDef, ...] = (
    ParamDef("BAT1_N_CELLS", 4, 1, 14, "", "Battery cells in series (4S: the default pack)", True),
    ParamDef(
        "BAT1_CAPACITY",
        5400,
        -1,
        100_000,
        "mAh",
        "Battery capacity for coulomb counting (-1: unknown, voltage-based estimate only)",
    ),
    ParamDef("BAT1_V_EMPTY", 3.3, 2.5, 4.5, "V", "Cell open-circuit voltage at 0 % usable charge"),
    ParamDef("BAT1_V_CHARGED", 4.2, 3.0, 5.0, "V", "Cell open-circuit voltage when full"),
    ParamDef(
        "BAT1_R_INTERNAL",
        0.006,
        0.0,
        0.2,
        "Ohm",
        "Internal resistance per cell, for the load compensation of the voltage",
    ),
)

LIPO_CURVE: tuple[float, ...] = (
    0.0,
    0.3 / 0.9,
    0.4 / 0.9,
    0.45 / 0.9,
    0.49 / 0.9,
    0.53 / 0.9,
    0.57 / 0.9,
    0.62 / 0.9,
    0.68 / 0.9,
    0.76 / 0.9,
    1.0,
)
"""A typical LiPo cell's open-circuit voltage at charge 0, 0.1, ..., 1.0, normalised between
empty and full: 3.30 3.60 3.70 3.75 3.79 3.83 3.87 3.92 3.98 4.06 4.20 V for 3.3 / 4.2 V."""

VOLTAGE_TAU_S: Final = 1.0
"""PX4 ``_voltage_filter_v`` time constant."""
CURRENT_TAU_S: Final = 0.5
"""PX4 ``_current_filter_a`` time constant."""
FUSE_RATE_PER_S: Final = 3.0
"""PX4's voltage weight 0.03 per sample at its 100 Hz battery rate, as a rate."""
MAH_PER_AS: Final = 1.0 / 3.6


def charge_from_cell_voltage(cell_v: float, v_empty: float, v_charged: float) -> float:
    """Charge fraction of an open-circuit cell voltage on :data:`LIPO_CURVE` (clamped)."""
    span = v_charged - v_empty
    if not span > 0.0:
        return math.nan
    y = (cell_v - v_empty) / span
    if y <= 0.0:
        return 0.0
    if y >= 1.0:
        return 1.0
    c = LIPO_CURVE
    i = 1
    while c[i] < y:
        i += 1
    lo = c[i - 1]
    return 0.1 * (i - 1 + (y - lo) / (c[i] - lo))


class BatteryEstimator:
    """State of charge, filtered voltage and current, and charge drawn, of battery 1."""

    __slots__ = (
        "_last_us",
        "_ocv_cell_v",
        "_p",
        "_params",
        "current_filtered_a",
        "discharged_mah",
        "remaining_frac",
        "remaining_voltage_frac",
        "voltage_filtered_v",
    )

    def __init__(self, params: ParamStore) -> None:
        self._params = params
        self._p = self._read_params()
        params.on_change(self._on_param_change)
        self._last_us = -1
        self._ocv_cell_v = math.nan
        self.voltage_filtered_v = math.nan
        """Pack voltage, low-passed (tau 1 s): what reports and the mixer read."""
        self.current_filtered_a = math.nan
        """Pack current, low-passed (tau 0.5 s)."""
        self.discharged_mah = 0.0
        """Charge drawn since start (coulomb counting)."""
        self.remaining_voltage_frac = math.nan
        """The voltage-based charge alone (0..1)."""
        self.remaining_frac = math.nan
        """The estimate (0..1); NaN until the first sample."""

    @property
    def initialized(self) -> bool:
        return self._last_us >= 0

    def _read_params(self) -> tuple[int, float, float, float, float]:
        """(cells, capacity mAh, R per cell, V empty, V charged), read once per change."""
        g = self._params.get
        return (
            max(round(g("BAT1_N_CELLS")), 1),
            g("BAT1_CAPACITY"),
            g("BAT1_R_INTERNAL"),
            g("BAT1_V_EMPTY"),
            g("BAT1_V_CHARGED"),
        )

    def _on_param_change(self, name: str, value: float) -> None:
        if name.startswith("BAT1_"):
            self._p = self._read_params()

    def update(self, m: BatteryMonitorSample) -> None:
        """Fold in one power-module reading (samples in time order)."""
        n, capacity_mah, r_cell, v_empty, v_charged = self._p
        amps = m.current_a if m.current_a > 0.0 else 0.0
        ocv_cell = m.voltage_v / n + r_cell * amps
        if self._last_us < 0:  # PX4 resets the filters on the first sample
            dt = 0.0
            self.voltage_filtered_v = m.voltage_v
            self.current_filtered_a = amps
            self._ocv_cell_v = ocv_cell
        else:
            dt = (m.time_us - self._last_us) * 1e-6
            if dt < 0.0:
                raise ValueError("battery samples must come in time order")
            av = dt / (dt + VOLTAGE_TAU_S)
            self.voltage_filtered_v += av * (m.voltage_v - self.voltage_filtered_v)
            self._ocv_cell_v += av * (ocv_cell - self._ocv_cell_v)
            self.current_filtered_a += dt / (dt + CURRENT_TAU_S) * (amps - self.current_filtered_a)
        self._last_us = m.time_us
        drawn_mah = amps * dt * MAH_PER_AS
        self.discharged_mah += drawn_mah
        soc_v = charge_from_cell_voltage(self._ocv_cell_v, v_empty, v_charged)
        self.remaining_voltage_frac = soc_v
        soc = self.remaining_frac
        if not capacity_mah > 0.0 or math.isnan(soc_v):
            self.remaining_frac = soc_v
            return
        if math.isnan(soc):
            soc = soc_v
        w = FUSE_RATE_PER_S * dt * (1.0 - soc_v)
        soc += (w if w < 1.0 else 1.0) * (soc_v - soc) - drawn_mah / capacity_mah
        counted = 1.0 - self.discharged_mah / capacity_mah
        if soc > counted:
            soc = counted
        self.remaining_frac = soc if soc > 0.0 else 0.0
