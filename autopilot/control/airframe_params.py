"""The airframe the stack is *configured* with (PX4's CA_* control-allocation parameters), and
the mixer geometry built from it.

A real autopilot never sees its plant's constants: it flies with what its parameters say
(rotor positions, thrust and moment coefficients, the motor model, the hover thrust), and a
vehicle that differs from them flies like a mis-configured one. Defaults equal the default
airframe of the simulator (a 2.02 kg Typhoon-H480-class hexacopter, sim/default_vehicle.toml);
tests/unit/test_airframe_params.py derives them from it and compares.

Rotors use PX4's numbering from 0 (CA_ROTOR0 is the thesis's rotor 1), body FRD, the layout of
``autopilot.control.mixer``. Thrust model as PX4: CA_ROTORn_CT is the rotor's thrust in N at
full command u = 1 (T = CT u², u = Ω/Ωmax), so kT = CT / Ωmax². CA_ROTORn_KM is the moment
coefficient kQ/kT, positive for a rotor turning CCW seen from above (its reaction yaws the body
clockwise, +z in FRD), negative CW. PX4's THR_MDL_FAC (a quadratic/linear blend from command to
thrust) is not needed: the mixer inverts a DC-motor model at the measured battery voltage,
whose constants PX4 has no parameters for, hence the ``HX_`` (hexsitl) names.
"""

from __future__ import annotations

import math
from typing import Final

from autopilot.control.mixer import N_ROTORS, MixerGeometry
from autopilot.params.registry import ParamDef, ParamStore

GRAVITY_M_S2: Final = 9.80665

# --- the default airframe (sim/default_vehicle.toml; its sources in sim/vehicle_params.py) ---
_ARM_M: Final = 0.243
_KT_N_S2: Final = 8.54858e-6  # typhoon_h480.sdf motorConstant
_KQ_NM_S2: Final = 1.368e-7  # 0.016 kT
_WMAX_RAD_S: Final = 880.0
_MASS_KG: Final = 2.02
_S: Final = _ARM_M * math.sqrt(3.0) / 2.0
_DEFAULT_PX = (_S, 0.0, -_S, -_S, 0.0, _S)
_DEFAULT_PY = (_ARM_M / 2.0, _ARM_M, _ARM_M / 2.0, -_ARM_M / 2.0, -_ARM_M, -_ARM_M / 2.0)
_DEFAULT_SPIN = (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)
DEFAULT_CT_N: Final = _KT_N_S2 * _WMAX_RAD_S**2
"""kT Ωmax² = 8.54858e-6 · 880² = 6.620 N per rotor at full command (PX4's default 6.5 N)."""
DEFAULT_KM: Final = _KQ_NM_S2 / _KT_N_S2
"""kQ / kT = 1.368e-7 / 8.54858e-6 = 0.01600."""
DEFAULT_THR_HOVER = _MASS_KG * GRAVITY_M_S2 / (N_ROTORS * DEFAULT_CT_N)
"""m g / Σ CT = 2.02 · 9.80665 / (6 · 6.620) = 19.81 / 39.72 = 0.4987."""


def _rotor_params(i: int) -> tuple[ParamDef, ...]:
    return (
        ParamDef(
            f"CA_ROTOR{i}_PX",
            _DEFAULT_PX[i],
            -5.0,
            5.0,
            "m",
            f"Rotor {i} position, body x (forward) from the centre of gravity",
        ),
        ParamDef(
            f"CA_ROTOR{i}_PY",
            _DEFAULT_PY[i],
            -5.0,
            5.0,
            "m",
            f"Rotor {i} position, body y (right) from the centre of gravity",
        ),
        ParamDef(
            f"CA_ROTOR{i}_KM",
            _DEFAULT_SPIN[i] * DEFAULT_KM,
            -1.0,
            1.0,
            "m",
            f"Rotor {i} moment coefficient kQ/kT: > 0 turning CCW seen from above, < 0 CW",
        ),
        ParamDef(
            f"CA_ROTOR{i}_CT",
            DEFAULT_CT_N,
            0.01,
            100.0,
            "N",
            f"Rotor {i} thrust coefficient: thrust at full command (T = CT u^2)",
        ),
    )


PARAMS: tuple[ParamDef, ...] = (
    ParamDef(
        "CA_ROTOR_COUNT",
        N_ROTORS,
        N_ROTORS,
        N_ROTORS,
        "",
        "Number of rotors (the hexsitl mixer allocates exactly six)",
        is_int=True,
    ),
    *(p for i in range(N_ROTORS) for p in _rotor_params(i)),
    ParamDef(
        "HX_MOT_WMAX",
        _WMAX_RAD_S,
        10.0,
        10_000.0,
        "rad/s",
        "Rotor speed at full command u = 1 (the thrust model's normalisation)",
    ),
    ParamDef(
        "HX_MOT_R",
        0.60,
        0.001,
        10.0,
        "Ohm",
        "Motor resistance (winding + ESC + wiring) of the mixer's voltage compensation",
    ),
    ParamDef(
        "HX_MOT_KV",
        0.0086,
        1e-5,
        1.0,
        "V s/rad",
        "Motor back-emf constant of the mixer's voltage compensation",
    ),
    ParamDef(
        "HX_MOT_KT",
        0.0086,
        1e-5,
        1.0,
        "N m/A",
        "Motor torque constant of the mixer's voltage compensation",
    ),
    ParamDef(
        "HX_BAT_V_NOM",
        16.8,
        1.0,
        100.0,
        "V",
        "Battery voltage the mixer assumes while the reading is missing (full 4S pack)",
    ),
    ParamDef(
        "HX_DRAG_LIN",
        1.0,
        0.0,
        20.0,
        "N s/m",
        "Linear air drag of the airframe; the velocity controller feeds it forward",
    ),
    ParamDef(
        "MPC_THR_HOVER",
        round(DEFAULT_THR_HOVER, 4),
        0.1,
        0.8,
        "norm",
        "Normalised collective thrust that holds the vehicle in hover",
    ),
)

NAMES = frozenset(p.name for p in PARAMS)
"""Every airframe parameter: a change to one rebuilds the mixer."""


def geometry_from_store(ps: ParamStore) -> MixerGeometry:
    """The mixer geometry the parameters describe (rotor i = CA_ROTOR{i}_*)."""
    g = ps.get
    n = range(N_ROTORS)
    return MixerGeometry(
        rotor_x_m=tuple(g(f"CA_ROTOR{i}_PX") for i in n),
        rotor_y_m=tuple(g(f"CA_ROTOR{i}_PY") for i in n),
        rotor_km=tuple(g(f"CA_ROTOR{i}_KM") for i in n),
        rotor_ct_n=tuple(g(f"CA_ROTOR{i}_CT") for i in n),
        max_rotor_rad_s=g("HX_MOT_WMAX"),
        motor_resistance_ohm=g("HX_MOT_R"),
        motor_kv_v_s=g("HX_MOT_KV"),
        motor_kt_nm_a=g("HX_MOT_KT"),
        nominal_voltage_v=g("HX_BAT_V_NOM"),
    )


def drag_per_mass_1_s(drag_n_s_m: float, hover_thrust: float, thrust_max_n: float) -> float:
    """Linear drag over mass (1/s), the mass taken from the hover thrust: m = T_h Σ CT / g.

    PX4 has no mass parameter; the hover thrust is how the stack knows the weight, so a
    heavier vehicle (a payload) gets a smaller drag deceleration once the estimate follows.
    Default: 1.0 · 9.80665 / (0.4987 · 39.72) = 0.495 /s = aT / m = 1.0 / 2.02."""
    if not hover_thrust > 0.0 or not thrust_max_n > 0.0:
        return 0.0
    return drag_n_s_m * GRAVITY_M_S2 / (hover_thrust * thrust_max_n)


def configured_drag_per_mass_1_s(ps: ParamStore) -> float:
    """:func:`drag_per_mass_1_s` of the parameters alone (HX_DRAG_LIN, MPC_THR_HOVER, CA_*)."""
    thrust_max_n = sum(ps.get(f"CA_ROTOR{i}_CT") for i in range(N_ROTORS))
    return drag_per_mass_1_s(ps.get("HX_DRAG_LIN"), ps.get("MPC_THR_HOVER"), thrust_max_n)
