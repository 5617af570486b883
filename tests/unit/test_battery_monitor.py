"""The power module: truth plus white noise, rounded to one ADC count; same seed, same
readings."""

from __future__ import annotations

import statistics
from dataclasses import replace

import numpy as np
import pytest

from sim.battery_monitor import BatteryMonitor, BatteryMonitorParams, quantise
from sim.plant import PlantState, initial_state
from sim.vehicle_params import DEFAULT_VEHICLE

BP = BatteryMonitorParams()


def loaded(voltage_v: float = 15.9, current_a: float = 18.0) -> PlantState:
    return replace(
        initial_state(DEFAULT_VEHICLE), battery_voltage_v=voltage_v, battery_current_a=current_a
    )


def readings(n: int, seed: int = 3, params: BatteryMonitorParams = BP) -> tuple[list, list]:
    mon = BatteryMonitor(params, np.random.default_rng(seed))
    s = loaded()
    samples = [mon.sample(s, 100_000 * k) for k in range(n)]
    return [m.voltage_v for m in samples], [m.current_a for m in samples]


def test_the_adc_counts_are_those_of_px4s_analog_power_module() -> None:
    # 3.3 V / 4096 counts = 0.80566 mV; x 10.177 (BAT1_V_DIV) = 8.1992 mV; x 15.391 A/V
    # = 12.400 mA
    assert BP.voltage_lsb_v == pytest.approx(0.0081992, abs=1e-7)
    assert BP.current_lsb_a == pytest.approx(0.012400, abs=1e-6)


def test_noise_is_unbiased_with_the_configured_sigma() -> None:
    volts, amps = readings(4000)
    # 4000 samples: the mean's sigma is 0.02 / sqrt(4000) = 0.3 mV (0.15 A -> 2.4 mA);
    # rounding to a count adds lsb^2 / 12 to the variance (8.2 mV: +0.00028 of 0.02^2 rel)
    assert statistics.fmean(volts) == pytest.approx(15.9, abs=0.0015)
    assert statistics.fmean(amps) == pytest.approx(18.0, abs=0.012)
    assert statistics.stdev(volts) == pytest.approx(0.02, rel=0.06)
    assert statistics.stdev(amps) == pytest.approx(0.15, rel=0.06)


def test_readings_are_whole_adc_counts() -> None:
    volts, amps = readings(200)
    for v in volts:
        assert v / BP.voltage_lsb_v == pytest.approx(round(v / BP.voltage_lsb_v), abs=1e-6)
    for a in amps:
        assert a / BP.current_lsb_a == pytest.approx(round(a / BP.current_lsb_a), abs=1e-6)
    assert len(set(volts)) > 5  # the noise spans several counts


def test_without_noise_the_reading_is_truth_rounded_to_the_count() -> None:
    quiet = replace(BP, voltage_noise_v=0.0, current_noise_a=0.0)
    mon = BatteryMonitor(quiet, np.random.default_rng(0))
    m = mon.sample(loaded(15.9, 18.0), 42)
    # 15.9 / 0.0081992 = 1939.2 -> 1939 counts = 15.8983 V; 18.0 / 0.0124 = 1451.6 -> 1452
    assert m.time_us == 42
    assert m.voltage_v == pytest.approx(1939 * BP.voltage_lsb_v, abs=1e-9)
    assert m.current_a == pytest.approx(1452 * BP.current_lsb_a, abs=1e-9)
    assert quantise(0.37, 0.1) == pytest.approx(0.4) and quantise(0.37, 0.0) == 0.37


def test_an_idle_pack_never_reads_a_negative_current() -> None:
    mon = BatteryMonitor(BP, np.random.default_rng(5))
    idle = loaded(16.8, 0.0)
    amps = [mon.sample(idle, k).current_a for k in range(500)]
    assert min(amps) == 0.0 and max(amps) > 0.0


def test_same_seed_same_readings_other_seed_other_readings() -> None:
    assert readings(50, seed=9) == readings(50, seed=9)
    assert readings(50, seed=9) != readings(50, seed=10)


def test_bad_params_are_refused() -> None:
    with pytest.raises(ValueError, match="voltage_noise_v"):
        BatteryMonitorParams(voltage_noise_v=-1.0)
