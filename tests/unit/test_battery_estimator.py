"""The battery estimator (PX4's battery library): load-compensated voltage on a LiPo curve,
fused with coulomb counting, filtered; hand-computed cases and a simulated discharge."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.estimation.battery import BatteryEstimator, charge_from_cell_voltage
from autopilot.msg.power import BatteryMonitorSample
from autopilot.params.registry import default_store
from sim.battery import open_circuit_voltage_v, state_of_charge, terminal_voltage_v
from sim.battery_monitor import BatteryMonitor, BatteryMonitorParams
from sim.plant import initial_state
from sim.vehicle_params import DEFAULT_VEHICLE

BAT = DEFAULT_VEHICLE.battery  # 4S, 5.4 Ah, 24 mOhm, 3.3 / 4.2 V per cell


def estimator(**params: float) -> BatteryEstimator:
    store = default_store()
    for k, v in params.items():
        store.set(k, v)
    return BatteryEstimator(store)


def test_defaults_match_the_default_airframes_pack() -> None:
    p = default_store()
    assert p.get_int("BAT1_N_CELLS") == BAT.cells
    assert p.get("BAT1_CAPACITY") == pytest.approx(BAT.capacity_ah * 1000.0)
    assert p.get("BAT1_R_INTERNAL") * BAT.cells == pytest.approx(BAT.internal_resistance_ohm)
    assert p.get("BAT1_V_EMPTY") == BAT.cell_empty_v
    assert p.get("BAT1_V_CHARGED") == BAT.cell_full_v


def test_the_voltage_curve_points() -> None:
    # 3.30 3.60 ... 3.83 (0.5) ... 4.20 V per cell; halfway between 3.87 and 3.92 is 0.65
    assert charge_from_cell_voltage(3.3, 3.3, 4.2) == 0.0
    assert charge_from_cell_voltage(3.6, 3.3, 4.2) == pytest.approx(0.1)
    assert charge_from_cell_voltage(3.83, 3.3, 4.2) == pytest.approx(0.5)
    assert charge_from_cell_voltage(3.895, 3.3, 4.2) == pytest.approx(0.65)
    assert charge_from_cell_voltage(4.2, 3.3, 4.2) == 1.0
    assert charge_from_cell_voltage(2.0, 3.3, 4.2) == 0.0
    assert charge_from_cell_voltage(4.5, 3.3, 4.2) == 1.0
    assert math.isnan(charge_from_cell_voltage(3.8, 4.2, 4.2))


def test_a_hand_computed_pair_of_samples() -> None:
    e = estimator()
    # t = 0: 15.2 V at 20 A -> cell 15.2 / 4 + 0.006 x 20 = 3.8 + 0.12 = 3.92 V = the 0.7
    # point of the curve; the first sample sets the filters and the estimate: 0.7
    e.update(BatteryMonitorSample(0, 15.2, 20.0))
    assert e.remaining_frac == pytest.approx(0.7)
    assert e.voltage_filtered_v == 15.2 and e.discharged_mah == 0.0
    # t = 0.1 s: 14.8 V at 20 A -> cell 3.7 + 0.12 = 3.82 V; filter a = 0.1 / (0.1 + 1) =
    # 0.0909091: 3.92 - 0.0909091 x 0.1 = 3.9109091 V, 0.818182 of the way 3.87 -> 3.92:
    # soc_v = 0.6818182. Drawn: 20 A x 0.1 s / 3.6 = 0.5555556 mAh.
    # Fused: w = 3 /s x 0.1 s x (1 - 0.6818182) = 0.0954545;
    # 0.7 + 0.0954545 x (0.6818182 - 0.7) - 0.5555556 / 5400 = 0.7 - 0.0017355 - 0.0001029
    # = 0.6981616 (below the count's 1 - 0.5555556 / 5400 = 0.999897: no clamp)
    e.update(BatteryMonitorSample(100_000, 14.8, 20.0))
    assert e.remaining_voltage_frac == pytest.approx(0.6818182, abs=1e-7)
    assert e.discharged_mah == pytest.approx(0.5555556, abs=1e-7)
    assert e.remaining_frac == pytest.approx(0.6981616, abs=1e-7)
    # voltage 15.2 - 0.0909091 x 0.4 = 15.163636; current 20 throughout
    assert e.voltage_filtered_v == pytest.approx(15.163636, abs=1e-6)
    assert e.current_filtered_a == pytest.approx(20.0)


def test_coulomb_counting_bounds_the_estimate() -> None:
    # a full pack under 10 A reads 16.8 - 0.024 x 10 = 16.56 V: compensated 4.2 V per cell,
    # soc_v = 1 and weight 0; 360 s at 10 A = 3600 As / 3.6 = 1000 mAh -> 1 - 1000 / 5400
    e = estimator()
    for k in range(3601):
        e.update(BatteryMonitorSample(100_000 * k, 16.56, 10.0))
    assert e.discharged_mah == pytest.approx(1000.0, rel=1e-9)
    assert e.remaining_frac == pytest.approx(1.0 - 1000.0 / 5400.0, rel=1e-9)
    assert e.remaining_voltage_frac == pytest.approx(1.0)


def test_without_the_capacity_the_estimate_is_the_voltage_alone() -> None:
    e = estimator(BAT1_CAPACITY=-1)
    for k in range(100):
        e.update(BatteryMonitorSample(100_000 * k, 15.2, 20.0))  # 3.92 V per cell: 0.7
    assert e.remaining_frac == pytest.approx(0.7)
    assert e.discharged_mah == pytest.approx(20.0 * 9.9 / 3.6)  # still counted, for reports


def test_the_estimate_falls_with_discharge_and_follows_the_true_charge() -> None:
    # the simulator's pack drained at 18 A for 16 minutes (87 % of 5.4 Ah), read through
    # the power module at 10 Hz with its noise and ADC counts
    mon = BatteryMonitor(BatteryMonitorParams(), np.random.default_rng(2))
    e = estimator()
    state = initial_state(DEFAULT_VEHICLE)
    used_c = 0.0
    prev = math.inf
    worst = 0.0
    for k in range(16 * 60 * 10):
        v = terminal_voltage_v(BAT, open_circuit_voltage_v(BAT, used_c), 18.0)
        state = replace(state, battery_voltage_v=v, battery_current_a=18.0, charge_used_c=used_c)
        e.update(mon.sample(state, 100_000 * k))
        assert e.remaining_frac <= prev + 1e-3  # never climbs (beyond sensor noise)
        prev = e.remaining_frac
        worst = max(worst, abs(e.remaining_frac - state_of_charge(BAT, used_c)))
        used_c += 18.0 * 0.1
    truth = state_of_charge(BAT, used_c)
    assert truth == pytest.approx(1.0 - 18.0 * 960.0 / 19440.0)  # 0.111
    assert e.remaining_frac == pytest.approx(truth, abs=0.01)
    assert worst < 0.02


def test_a_lost_cell_is_learnt_from_the_voltage() -> None:
    # the count says 0.9 left, but the pack rests at 3.75 V per cell (the 0.3 point):
    # the estimate is pulled down to the voltage (at 3 x 0.7 = 2.1 /s once filtered)
    e = estimator()
    e.update(BatteryMonitorSample(0, 4 * 3.98, 0.0))  # 0.8
    for k in range(1, 101):
        e.update(BatteryMonitorSample(100_000 * k, 4 * 3.75, 0.0))
    assert e.remaining_frac == pytest.approx(0.3, abs=0.01)


def test_samples_out_of_order_are_refused() -> None:
    e = estimator()
    e.update(BatteryMonitorSample(1000, 16.0, 1.0))
    with pytest.raises(ValueError, match="time order"):
        e.update(BatteryMonitorSample(0, 16.0, 1.0))


def test_parameter_changes_apply_at_the_next_sample() -> None:
    store = default_store()
    e = BatteryEstimator(store)
    e.update(BatteryMonitorSample(0, 16.56, 10.0))  # full: 1.0
    store.set("BAT1_V_CHARGED", 4.3)  # now 4.2 V per cell is below full
    e.update(BatteryMonitorSample(100_000, 16.56, 10.0))
    # (4.2 - 3.3) / (4.3 - 3.3) = 0.9 of the span: between 0.76 / 0.9 (0.9) and 1.0,
    # 0.9 + 0.1 x (0.9 - 0.8444) / (1 - 0.8444) = 0.9357
    assert e.remaining_voltage_frac == pytest.approx(0.935714, abs=1e-5)
    store.set("BAT1_CAPACITY", -1)
    e.update(BatteryMonitorSample(200_000, 16.56, 10.0))
    assert e.remaining_frac == e.remaining_voltage_frac  # voltage alone
