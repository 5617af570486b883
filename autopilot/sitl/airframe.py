"""The stack's airframe parameters that describe a given plant exactly (a well-configured
vehicle): for tools that tune or analyse a VehicleParams, and for tests.

This module reads ``sim`` (the plant's constants), so it lives on the composition side; the
flight stack itself only ever sees the resulting parameter values.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from autopilot.control.airframe_params import geometry_from_store
from autopilot.control.gains import control_store
from autopilot.control.mixer import MixerGeometry
from autopilot.params.registry import ParamStore
from sim.rotors import ROTOR_COUNT, ROTOR_SPIN, ROTOR_X_PER_ARM, ROTOR_Y_PER_ARM
from sim.vehicle_params import (
    GRAVITY_M_S2,
    VehicleParams,
    VehicleParamsError,
    params_from_mapping,
)


def true_hover_thrust(vp: VehicleParams) -> float:
    """Normalised hover thrust of plant ``vp`` under a stack whose HX_MOT_* motor model and
    CA_ROTORn_KM·CT (the motor's load, kQ Ωmax²) match the plant, whatever CT it believes.

    The mixer turns thrust t into u = Ω²/Ωmax² = t on every rotor (t ΣCT newtons over
    6 CT/Ωmax² per rotor) and its motor model delivers that Ω, so the plant makes
    6 kT Ωmax² t newtons: hovering needs t = m g / (6 kT Ωmax²)."""
    return vp.mass_kg * GRAVITY_M_S2 / (ROTOR_COUNT * vp.kt_n_s2 * vp.max_rotor_rad_s**2)


def airframe_params_from_vehicle(vp: VehicleParams) -> dict[str, float]:
    """CA_* / HX_* / MPC_THR_HOVER values that match the plant ``vp`` exactly."""
    ct = vp.kt_n_s2 * vp.max_rotor_rad_s**2
    km = vp.kq_nm_s2 / vp.kt_n_s2
    out: dict[str, float] = {"CA_ROTOR_COUNT": float(ROTOR_COUNT)}
    for i in range(ROTOR_COUNT):
        out[f"CA_ROTOR{i}_PX"] = ROTOR_X_PER_ARM[i] * vp.arm_length_m
        out[f"CA_ROTOR{i}_PY"] = ROTOR_Y_PER_ARM[i] * vp.arm_length_m
        out[f"CA_ROTOR{i}_KM"] = ROTOR_SPIN[i] * km
        out[f"CA_ROTOR{i}_CT"] = ct
    out["HX_MOT_WMAX"] = vp.max_rotor_rad_s
    out["HX_MOT_R"] = vp.motor_resistance_ohm
    out["HX_MOT_KV"] = vp.motor_kv_v_s
    out["HX_MOT_KT"] = vp.motor_kt_nm_a
    out["HX_BAT_V_NOM"] = vp.battery.full_v
    out["HX_DRAG_LIN"] = vp.drag_lin_n_s_m
    out["MPC_THR_HOVER"] = true_hover_thrust(vp)
    return out


def configure_airframe(store: ParamStore, vp: VehicleParams) -> ParamStore:
    """Set ``store``'s airframe parameters to match ``vp``; returns ``store``."""
    for name, value in airframe_params_from_vehicle(vp).items():
        store.set(name, value)
    return store


def configured_geometry(vp: VehicleParams) -> MixerGeometry:
    """The mixer geometry of a stack configured to match plant ``vp`` exactly."""
    return geometry_from_store(configure_airframe(control_store(), vp))


def load_vehicle_file(path: Path) -> tuple[VehicleParams, list[tuple[str, float]]]:
    """A ``--vehicle`` TOML file: the plant (the keys of sim/default_vehicle.toml) and an
    optional ``[params]`` table of stack parameters (``NAME = value``) that configure the
    autopilot for it. Without one the stack keeps its parameters, so a plant that differs
    from them flies as a mis-configured real vehicle. Bad input raises
    :class:`VehicleParamsError` naming the field (parameter names are checked on apply)."""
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
    table = data.pop("params", {})
    if not isinstance(table, dict):
        raise VehicleParamsError("params must be a table")
    pairs: list[tuple[str, float]] = []
    for name, value in table.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise VehicleParamsError(f"params.{name}: expected a number, got {value!r}")
        pairs.append((name, float(value)))
    return params_from_mapping(data), pairs
