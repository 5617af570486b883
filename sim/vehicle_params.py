"""Physical parameters of the simulated hexacopter (SI units), its defaults and a TOML loader.

The defaults describe a Typhoon H480 / F550-class hexacopter. Mass, inertia, arm length and
the propeller thrust coefficient come from PX4's Gazebo model ``typhoon_h480.sdf``
(PX4-SITL_gazebo-classic, ``models/typhoon_h480``). The DC-motor constants are not published
for that airframe; they are *derived* (the design note above ``VehicleParams``) so that the
thesis motor model (eq. 2.33–2.35) gives a thrust-to-weight ratio of 2 at full duty on a
full battery and a motor time constant of about 0.02 s.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Final

GRAVITY_M_S2: Final = 9.80665
"""Standard gravity (the plant, the sensors and the tests share this one value)."""


class VehicleParamsError(ValueError):
    """A vehicle parameter file or value that is refused; the message names the field."""


def _number(name: str, value: object, is_int: bool) -> float | int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise VehicleParamsError(f"{name}: expected a number, got {value!r}")
    if is_int:
        if not isinstance(value, int):
            raise VehicleParamsError(f"{name}: expected an integer, got {value!r}")
        return value
    return float(value)


def _check_positive(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise VehicleParamsError(f"{name}: expected a number, got {value!r}")
    if not (math.isfinite(value) and value > 0.0):
        raise VehicleParamsError(f"{name}: must be finite and > 0, got {value!r}")


def _check_non_negative(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise VehicleParamsError(f"{name}: expected a number, got {value!r}")
    if not (math.isfinite(value) and value >= 0.0):
        raise VehicleParamsError(f"{name}: must be finite and >= 0, got {value!r}")


def _check_int_positive(name: str, value: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise VehicleParamsError(f"{name}: must be an integer >= 1, got {value!r}")


@dataclass(frozen=True, slots=True)
class BatteryParams:
    """A LiPo pack: open-circuit voltage follows a state-of-charge curve between the
    per-cell empty and full voltages; the terminal voltage sags by R_int x current."""

    cells: int = 4
    """4S, 14.8 V nominal: the Typhoon H480 pack (Yuneec 5400 mAh 4S 14.8 V LiPo)."""
    capacity_ah: float = 5.4
    """Yuneec Typhoon H battery datasheet: 5400 mAh."""
    internal_resistance_ohm: float = 0.024
    """Whole pack, 6 mOhm per cell: typical of a healthy 5 Ah 4S LiPo (20–30 mOhm pack)."""
    cell_full_v: float = 4.2
    """LiPo charge-termination voltage (open circuit at 100 % charge)."""
    cell_empty_v: float = 3.3
    """Open-circuit voltage at 0 % usable charge (PX4 BAT_V_EMPTY = 3.5 V is the loaded
    empty voltage; the open-circuit value sits ~0.2 V lower)."""

    def __post_init__(self) -> None:
        _check_int_positive("battery.cells", self.cells)
        _check_positive("battery.capacity_ah", self.capacity_ah)
        _check_non_negative("battery.internal_resistance_ohm", self.internal_resistance_ohm)
        _check_positive("battery.cell_full_v", self.cell_full_v)
        _check_positive("battery.cell_empty_v", self.cell_empty_v)
        if not self.cell_empty_v < self.cell_full_v:
            raise VehicleParamsError("battery.cell_empty_v must be below battery.cell_full_v")

    @property
    def capacity_c(self) -> float:
        """Capacity in coulombs (1 Ah = 3600 C)."""
        return self.capacity_ah * 3600.0

    @property
    def full_v(self) -> float:
        """Open-circuit pack voltage at full charge."""
        return self.cells * self.cell_full_v


# Motor design (why the defaults below have the values they have), all at m = 2.02 kg,
# kT = 8.54858e-6 N/(rad/s)^2, kQ = 0.016 kT, full 4S battery (16.8 V open circuit):
#   hover speed   Oh = sqrt(m g / (6 kT)) = sqrt(19.81 / 5.129e-5) = 621.5 rad/s
#   T/W = 2       Om = sqrt(2) Oh = 878.9 rad/s at duty 1
#   hover torque  Qh = kQ Oh^2 = 1.368e-7 * 386 213 = 0.0528 N m   (Qm = 2 Qh at Om)
#   steady motor  duty * Vb = Kv O + R kQ O^2 / Kt      (eq. 2.33–2.35 with O' = 0)
# With Kt = Kv = K (SI units make them equal), K = 0.0086 V s/rad (~1110 rpm/V) and
# R = 0.60 Ohm (winding + ESC + wiring, lumped) give at duty 1, battery sag 6*12.3 A*0.024 Ohm:
#   0.0086*879 + 0.60*0.1057/0.0086 = 7.56 + 7.37 = 14.9 V ~= 16.8 - 1.8 V  -> T/W ~= 2.0
# and at hover Vin = 0.0086*621.5 + 0.60*0.0528/0.0086 = 5.34 + 3.68 = 9.0 V, i.e. duty
# 9.0/16.2 = 0.56. A DC motor whose speed is linear in voltage cannot hover at duty 0.5
# *and* reach T/W = 2 at duty 1 unless its losses dominate (duty_h = 0.707 when lossless,
# -> 0.5 only as the IR drop -> infinity); 0.56 costs a hover efficiency of 5.34/9.0 = 59 %.
# Rotor inertia from the linearised time constant at hover (see sim.rotors):
#   tau = J / (Kt Kv / R + 2 kQ Oh) = J / (1.233e-4 + 1.700e-4) -> J = 6.0e-6 kg m^2 gives
#   tau = 0.0198 s (PX4's Typhoon sdf: timeConstantUp 0.0125 s, timeConstantDown 0.025 s).


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Rigid body, rotors, DC motors and battery of the hexacopter (thesis notation)."""

    mass_kg: float = 2.02
    """typhoon_h480.sdf base_link <mass> 2.02 (brief's 2–2.7 kg class)."""
    arm_length_m: float = 0.243
    """typhoon_h480.sdf rotor poses, e.g. hypot(0.211396, 0.119762) = 0.2430 m."""
    jxx_kg_m2: float = 0.011
    """typhoon_h480.sdf base_link <ixx>."""
    jyy_kg_m2: float = 0.015
    """typhoon_h480.sdf base_link <iyy>."""
    jzz_kg_m2: float = 0.021
    """typhoon_h480.sdf base_link <izz>."""
    rotor_inertia_kg_m2: float = 6.0e-6
    """J_P = J_P,zz of propeller + motor bell; chosen for a 0.02 s motor time constant
    (design note above). A real 10-inch propeller is heavier, its motor stronger."""
    kt_n_s2: float = 8.54858e-6
    """Thrust coefficient kT, typhoon_h480.sdf <motorConstant> 8.54858e-06."""
    kq_nm_s2: float = 1.368e-7
    """Torque coefficient kQ = 0.016 kT (Iris sdf <momentConstant> 0.016; the Typhoon sdf's
    0.06 would need ~740 W to hover, 3-4x what the 80 Wh pack's ~25 min flight allows)."""
    drag_lin_n_s_m: float = 1.0
    """aT, linear air friction (eq. 2.29); PX4 SIH default SIH_KDV = 1.0 N/(m/s)."""
    drag_rot_nm_s: float = 0.025
    """aR, rotational air friction (eq. 2.30); PX4 SIH default SIH_KDW = 0.025 N m/(rad/s)."""
    motor_resistance_ohm: float = 0.60
    """R of eq. 2.33, lumped winding + ESC + wiring (design note above)."""
    motor_kv_v_s: float = 0.0086
    """Kv of eq. 2.33, back-emf V/(rad/s) (~1110 rpm/V)."""
    motor_kt_nm_a: float = 0.0086
    """Kt of eq. 2.34, N m/A; equal to Kv in SI units for an ideal motor."""
    max_rotor_rad_s: float = 880.0
    """Rotor speed at duty 1 on a full battery with all six motors at full duty (the
    mixer's normalisation; ~sqrt(2) x hover speed, T/W = 2). The plant does not clamp to
    it: the motor model itself sets the top speed."""
    battery: BatteryParams = BatteryParams()  # frozen, so one shared default is safe

    def __post_init__(self) -> None:
        for name in (
            "mass_kg",
            "arm_length_m",
            "jxx_kg_m2",
            "jyy_kg_m2",
            "jzz_kg_m2",
            "rotor_inertia_kg_m2",
            "kt_n_s2",
            "kq_nm_s2",
            "motor_resistance_ohm",
            "motor_kv_v_s",
            "motor_kt_nm_a",
            "max_rotor_rad_s",
        ):
            _check_positive(name, getattr(self, name))
        _check_non_negative("drag_lin_n_s_m", self.drag_lin_n_s_m)
        _check_non_negative("drag_rot_nm_s", self.drag_rot_nm_s)
        if not isinstance(self.battery, BatteryParams):
            raise VehicleParamsError("battery must be a BatteryParams")


DEFAULT_VEHICLE = VehicleParams()


def hover_rotor_speed_rad_s(p: VehicleParams) -> float:
    """Rotor speed at which six rotors carry the weight: sqrt(m g / (6 kT))."""
    return math.sqrt(p.mass_kg * GRAVITY_M_S2 / (6.0 * p.kt_n_s2))


def load_vehicle_params(path: Path) -> VehicleParams:
    """Read a TOML file whose top-level keys override :data:`DEFAULT_VEHICLE` fields and
    whose ``[battery]`` table overrides battery fields. Unknown keys and bad values raise
    :class:`VehicleParamsError` naming the field (a bad config stops start-up clearly)."""
    try:
        with Path(path).open("rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        raise VehicleParamsError(f"vehicle params file {path}: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise VehicleParamsError(f"vehicle params file {path}: {e}") from None
    except UnicodeDecodeError as e:
        raise VehicleParamsError(
            f"vehicle params file {path}: not UTF-8 text ({e.reason})"
        ) from None
    try:
        return params_from_mapping(data)
    except VehicleParamsError as e:  # a field's error names the file too
        raise VehicleParamsError(f"vehicle params file {path}: {e}") from None


def params_from_mapping(
    data: dict[str, Any], base: VehicleParams = DEFAULT_VEHICLE
) -> VehicleParams:
    """Apply a mapping of overrides (as read from TOML) to ``base``; see
    :func:`load_vehicle_params`."""
    vehicle_fields = {f.name: f for f in fields(VehicleParams)}
    battery_fields = {f.name: f for f in fields(BatteryParams)}
    overrides: dict[str, Any] = {}
    battery_overrides: dict[str, Any] = {}
    for key, value in data.items():
        if key == "battery":
            if not isinstance(value, dict):
                raise VehicleParamsError("battery must be a table")
            for bkey, bvalue in value.items():
                if bkey not in battery_fields:
                    raise VehicleParamsError(f"unknown vehicle parameter battery.{bkey}")
                is_int = bkey == "cells"
                battery_overrides[bkey] = _number(f"battery.{bkey}", bvalue, is_int)
        elif key in vehicle_fields:
            overrides[key] = _number(key, value, False)
        else:
            raise VehicleParamsError(f"unknown vehicle parameter {key}")
    battery = replace(base.battery, **battery_overrides)
    return replace(base, battery=battery, **overrides)
