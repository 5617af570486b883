"""Vehicle parameters: sourced defaults in the Typhoon H480 class, derived figures, and a
TOML loader that refuses unknown keys and bad values by name."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

import sim
from sim.battery import open_circuit_voltage_v, state_of_charge
from sim.rotors import motor_time_constant_s, steady_input_voltage_v, steady_rotor_speed_rad_s
from sim.vehicle_params import (
    DEFAULT_VEHICLE,
    GRAVITY_M_S2,
    BatteryParams,
    VehicleParams,
    VehicleParamsError,
    hover_rotor_speed_rad_s,
    load_vehicle_params,
)

P = DEFAULT_VEHICLE


def test_defaults_are_a_typhoon_h480_class_hexacopter() -> None:
    assert 2.0 <= P.mass_kg <= 2.7
    assert P.arm_length_m == pytest.approx(0.25, abs=0.01)
    assert P.kt_n_s2 == pytest.approx(8.5e-6, rel=0.01)
    assert 0.016 <= P.kq_nm_s2 / P.kt_n_s2 <= 0.06
    assert P.battery.cells == 4  # 4S, 14.8 V nominal
    assert P.motor_kt_nm_a == P.motor_kv_v_s  # SI units: torque and back-emf constants agree


def test_hover_rotor_speed_by_hand() -> None:
    # sqrt(m g / (6 kT)) = sqrt(2.02 * 9.80665 / (6 * 8.54858e-6))
    #                    = sqrt(19.80943 / 5.129148e-5) = sqrt(386 213.6) = 621.46 rad/s
    assert hover_rotor_speed_rad_s(P) == pytest.approx(621.46, abs=0.01)


def test_default_motor_design_figures() -> None:
    w_h = hover_rotor_speed_rad_s(P)
    # V_in at hover = Kv O + R kQ O² / Kt = 0.0086 * 621.46 + 0.6 * 1.368e-7 * 386 214 / 0.0086
    #              = 5.3446 + 3.6862 = 9.0308 V -> duty 9.03 / 16.3 ≈ 0.554 on a full pack
    assert steady_input_voltage_v(P, w_h) == pytest.approx(9.0308, abs=1e-3)
    # time constant at hover: 6e-6 / (0.0086² / 0.6 + 2 * 1.368e-7 * 621.46) = 0.02046 s
    assert motor_time_constant_s(P, w_h) == pytest.approx(0.02046, abs=1e-4)
    # steady speed and voltage are inverse functions
    assert steady_rotor_speed_rad_s(P, 9.0308) == pytest.approx(w_h, abs=0.01)


def test_battery_curve_by_hand() -> None:
    b = P.battery
    assert open_circuit_voltage_v(b, 0.0) == pytest.approx(16.8)  # 4 * 4.2
    half = 0.5 * 5.4 * 3600.0  # 9720 C
    assert state_of_charge(b, half) == pytest.approx(0.5)
    assert open_circuit_voltage_v(b, half) == pytest.approx(4 * 3.83)  # 15.32 V
    assert open_circuit_voltage_v(b, 2 * half) == pytest.approx(4 * 3.3)  # empty: 13.2 V
    assert open_circuit_voltage_v(b, 3 * half) == pytest.approx(4 * 3.3)  # stays at empty
    # 25 % used: between the 0.7 (3.92) and 0.8 (3.98) points, halfway: 3.95 V per cell
    assert open_circuit_voltage_v(b, 0.25 * 2 * half) == pytest.approx(4 * 3.95)
    # monotonic in the charge used
    volts = [open_circuit_voltage_v(b, q) for q in range(0, 19441, 100)]
    assert all(a >= c for a, c in itertools.pairwise(volts))


def test_load_overrides_and_keeps_the_rest(tmp_path: Path) -> None:
    f = tmp_path / "v.toml"
    f.write_text("mass_kg = 2.5\nkt_n_s2 = 9e-6\n[battery]\ncells = 6\ncapacity_ah = 10\n")
    p = load_vehicle_params(f)
    assert p.mass_kg == 2.5
    assert p.kt_n_s2 == 9e-6
    assert p.battery.cells == 6
    assert p.battery.capacity_ah == 10.0
    assert p.arm_length_m == P.arm_length_m
    assert p.battery.cell_full_v == P.battery.cell_full_v
    assert hover_rotor_speed_rad_s(p) == pytest.approx(math.sqrt(2.5 * GRAVITY_M_S2 / 54e-6))


def test_shipped_default_file_equals_the_defaults() -> None:
    path = Path(sim.__file__).parent / "default_vehicle.toml"
    assert load_vehicle_params(path) == DEFAULT_VEHICLE


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("mass = 2.0\n", "mass"),
        ("[battery]\nvolts = 3\n", "battery.volts"),
        ("mass_kg = -1.0\n", "mass_kg"),
        ("mass_kg = 'heavy'\n", "mass_kg"),
        ("mass_kg = true\n", "mass_kg"),
        ("kt_n_s2 = nan\n", "kt_n_s2"),
        ("drag_lin_n_s_m = -0.1\n", "drag_lin_n_s_m"),
        ("[battery]\ncells = 4.5\n", "battery.cells"),
        ("[battery]\ncell_empty_v = 4.5\n", "battery.cell_empty_v"),
        ("battery = 3\n", "battery"),
    ],
)
def test_bad_files_name_the_field(tmp_path: Path, text: str, field: str) -> None:
    f = tmp_path / "v.toml"
    f.write_text(text)
    with pytest.raises(VehicleParamsError, match=field.replace(".", r"\.")):
        load_vehicle_params(f)


def test_unreadable_or_malformed_file(tmp_path: Path) -> None:
    with pytest.raises(VehicleParamsError, match="missing"):
        load_vehicle_params(tmp_path / "missing.toml")
    f = tmp_path / "bad.toml"
    f.write_text("mass_kg = = 2\n")
    with pytest.raises(VehicleParamsError, match=r"bad\.toml"):
        load_vehicle_params(f)


def test_error_is_a_value_error() -> None:
    assert issubclass(VehicleParamsError, ValueError)
    with pytest.raises(ValueError, match="jxx_kg_m2"):
        VehicleParams(jxx_kg_m2=0.0)
    with pytest.raises(ValueError, match="capacity_ah"):
        BatteryParams(capacity_ah=0.0)
