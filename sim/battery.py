"""LiPo battery: open-circuit voltage from the state of charge, sag from internal resistance.

V_terminal = V_oc(SoC) - R_int I, SoC = 1 - Q_used / capacity. The charge runs down by the
current the ESCs draw (``sim.plant`` integrates it). The curve shape is that of a typical
LiPo cell (steep below 10 %, flat plateau around 3.7–3.9 V, rising to 4.2 V when full),
stored normalised so any per-cell empty/full voltage can use it.
"""

from __future__ import annotations

from sim.vehicle_params import BatteryParams

# Per-cell open-circuit voltage of a LiPo at SoC 0, 0.1, ..., 1.0 for empty 3.3 V and full
# 4.2 V: 3.30 3.60 3.70 3.75 3.79 3.83 3.87 3.92 3.98 4.06 4.20, normalised by
# (v - 3.3) / 0.9 so that other empty/full voltages scale the same shape.
OCV_SHAPE: tuple[float, ...] = (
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


def state_of_charge(b: BatteryParams, charge_used_c: float) -> float:
    """Remaining fraction of the capacity, clamped to [0, 1]."""
    soc = 1.0 - charge_used_c / (b.capacity_ah * 3600.0)
    return 0.0 if soc < 0.0 else (1.0 if soc > 1.0 else soc)


def open_circuit_voltage_v(b: BatteryParams, charge_used_c: float) -> float:
    """Pack open-circuit voltage at the charge used (piecewise linear in SoC).

    An exhausted pack stays at the empty voltage (the flight stack's low-battery failsafe
    acts long before; the model does not simulate the collapse below empty)."""
    x = 10.0 - charge_used_c * 10.0 / (b.capacity_ah * 3600.0)  # 10 x state of charge
    if x <= 0.0:
        return b.cells * b.cell_empty_v
    i = int(x)
    if i >= 10:
        i, x = 9, 10.0
    lo = OCV_SHAPE[i]
    shape = lo + (OCV_SHAPE[i + 1] - lo) * (x - i)
    return b.cells * (b.cell_empty_v + (b.cell_full_v - b.cell_empty_v) * shape)


def terminal_voltage_v(b: BatteryParams, open_circuit_v: float, current_a: float) -> float:
    """V = V_oc - R_int I (never below zero)."""
    v = open_circuit_v - b.internal_resistance_ohm * current_a
    return v if v > 0.0 else 0.0
