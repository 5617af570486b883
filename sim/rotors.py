"""Rotors: hexacopter geometry, thrust and reaction torque, and the DC motor of each rotor.

Geometry (thesis eq. 2.19–2.21, Figure 2.3), body frame x forward, y right, z down, arm l:

    rotor   x_i         y_i     spin sign s_i (sign of its reaction torque about +z_B)
      1   +l sqrt3/2   +l/2      -1
      2    0           +l        +1
      3   -l sqrt3/2   +l/2      -1
      4   -l sqrt3/2   -l/2      +1
      5    0           -l        -1
      6   +l sqrt3/2   -l/2      +1

Seen from above the rotors are numbered clockwise starting front-right; rotor 2 is on the
right (+y). Thrust T_i = kT O_i^2 acts along -z_B at (x_i, y_i), so its torque is
r x F = (-y_i T_i, x_i T_i, 0). The reaction torque on the airframe is s_i kQ O_i^2 about
+z_B, so a rotor with s_i = -1 turns clockwise seen from above (its angular velocity is
-s_i O_i along +z_B). The gyroscopic input is W_G = sum s_i O_i (eq. 2.28); the thesis
sign conventions for W_G and M_r are consistent with that spin direction.

Motor (eq. 2.33–2.35, inductance and friction neglected, eq. 2.34's typo corrected):
    I = (V_in - Kv O) / R,      J_P O' = Kt I - kQ O^2,      V_in = duty * V_battery.
With V_in held over a step this is a Riccati equation O' = a - b O - c O^2 whose exact
solution :func:`propagate_rotor` uses, so the stiff motor needs no small steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

from sim.vehicle_params import VehicleParams

ROTOR_COUNT: Final = 6
_S3: Final = math.sqrt(3.0) / 2.0
ROTOR_X_PER_ARM: tuple[float, ...] = (_S3, 0.0, -_S3, -_S3, 0.0, _S3)
"""x_i / l for rotors 1..6 (index 0 is rotor 1)."""
ROTOR_Y_PER_ARM: tuple[float, ...] = (0.5, 1.0, 0.5, -0.5, -1.0, -0.5)
"""y_i / l for rotors 1..6."""
ROTOR_SPIN: tuple[float, ...] = (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)
"""s_i: sign of rotor i's reaction torque about +z_B and of its term in W_G."""


def rotor_forces(
    p: VehicleParams, rotor_rad_s: Sequence[float]
) -> tuple[float, float, float, float, float]:
    """(F_w, M_p, M_q, M_r, W_G) of eq. 2.24–2.25, 2.28 for six rotor speeds.

    F_w is the total thrust (N, along -z_B), M_* the body torques (N m), W_G (rad/s)."""
    kt, kq, arm = p.kt_n_s2, p.kq_nm_s2, p.arm_length_m
    fw = mp = mq = mr = wg = 0.0
    for i in range(ROTOR_COUNT):
        o = rotor_rad_s[i]
        t = kt * o * o
        fw += t
        mp -= ROTOR_Y_PER_ARM[i] * arm * t
        mq += ROTOR_X_PER_ARM[i] * arm * t
        mr += ROTOR_SPIN[i] * kq * o * o
        wg += ROTOR_SPIN[i] * o
    return fw, mp, mq, mr, wg


def motor_current_a(p: VehicleParams, v_in_v: float, rotor_rad_s: float) -> float:
    """Armature current of eq. 2.33."""
    return (v_in_v - p.motor_kv_v_s * rotor_rad_s) / p.motor_resistance_ohm


def motor_accel_rad_s2(p: VehicleParams, v_in_v: float, rotor_rad_s: float) -> float:
    """O' of eq. 2.34 (corrected): (Kt I - kQ O^2) / J_P."""
    i = motor_current_a(p, v_in_v, rotor_rad_s)
    return (p.motor_kt_nm_a * i - p.kq_nm_s2 * rotor_rad_s * rotor_rad_s) / p.rotor_inertia_kg_m2


def steady_rotor_speed_rad_s(p: VehicleParams, v_in_v: float) -> float:
    """The speed where O' = 0 for a constant input voltage (>= 0)."""
    a, b, c = motor_ode_coefficients(p)
    v = max(v_in_v, 0.0)
    return (math.sqrt(b * b + 4.0 * c * a * v) - b) / (2.0 * c)


def steady_input_voltage_v(p: VehicleParams, rotor_rad_s: float) -> float:
    """V_in that holds a rotor at ``rotor_rad_s``: Kv O + R kQ O^2 / Kt."""
    o = rotor_rad_s
    return p.motor_kv_v_s * o + p.motor_resistance_ohm * p.kq_nm_s2 * o * o / p.motor_kt_nm_a


def motor_time_constant_s(p: VehicleParams, rotor_rad_s: float) -> float:
    """Time constant of the motor linearised about a steady speed O0.

    d(O')/dO = -(Kt Kv / (R J_P) + 2 kQ O0 / J_P), so tau = J_P / (Kt Kv / R + 2 kQ O0)."""
    return p.rotor_inertia_kg_m2 / (
        p.motor_kt_nm_a * p.motor_kv_v_s / p.motor_resistance_ohm + 2.0 * p.kq_nm_s2 * rotor_rad_s
    )


def motor_ode_coefficients(p: VehicleParams) -> tuple[float, float, float]:
    """(a_per_v, b, c) with O' = a_per_v V_in - b O - c O^2."""
    j = p.rotor_inertia_kg_m2
    r = p.motor_resistance_ohm
    return (
        p.motor_kt_nm_a / (r * j),
        p.motor_kt_nm_a * p.motor_kv_v_s / (r * j),
        p.kq_nm_s2 / j,
    )


def propagate_rotor(
    rotor_rad_s: float, v_in_v: float, dt_s: float, a_per_v: float, b: float, c: float
) -> float:
    """Exact rotor speed after ``dt_s`` at constant V_in (the Riccati solution).

    O' = -c (O - O+)(O - O-) with roots O+ >= 0 > O-. u = (O - O+)/(O - O-) obeys
    u' = -s u, s = sqrt(b^2 + 4 a c) = c (O+ - O-), so u(t) = u0 exp(-s t) and
    O = (O+ - u O-) / (1 - u). The speed never crosses zero (a rotor is not reversed)."""
    a = a_per_v * v_in_v if v_in_v > 0.0 else 0.0
    s = math.sqrt(b * b + 4.0 * a * c)
    inv2c = 0.5 / c
    w_plus = (s - b) * inv2c
    w_minus = (-b - s) * inv2c
    o0 = rotor_rad_s if rotor_rad_s > 0.0 else 0.0
    u = (o0 - w_plus) / (o0 - w_minus) * math.exp(-s * dt_s)
    return (w_plus - u * w_minus) / (1.0 - u)
