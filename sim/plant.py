"""The hexacopter plant: rigid body + six DC motors + battery + ground, one step at a time.

``step`` is pure: state, motor duties, parameters, dt in; new state out. Per step:

1. duties clipped to [0, 1]; a failed motor (bit i-1 of ``failed_motor_mask`` is rotor i)
   gets duty 0 and spins down under back-emf braking and air torque;
2. battery terminal voltage solved with the motor currents at the start of the step (the
   ESC draws I_bat = sum d_i I_i, so V = V_oc - R_int I_bat is linear in V) and held over
   the step (it changes by well under 1 % in 4 ms);
3. each rotor advanced by the exact solution of its motor equation (``sim.rotors``),
   giving the speeds at t, t + dt/2 and t + dt;
4. the rigid body advanced by one RK4 step using those rotor inputs (``sim.rigid_body``);
5. ground contact (``sim.ground``) and the charge drawn (Simpson's rule over the step).

Cost (CPython 3.11, plain floats, no numpy): ~24 us per airborne step interpreted, ~13 us
resting on the ground; the math is written out inline for that. The build compiles this
one source with mypyc (setup.py), which makes it a few times faster with the same bits.

Records here are ``@dataclass(init=False)`` with ``Final`` fields and a written-out
``__init__``: mypyc compiles that constructor natively (a dataclass-generated one is an
interpreted call per object, ~0.7 us); mypy keeps the fields read-only, so hashing them
by value (``unsafe_hash``) stays as safe as it was when they were frozen.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final

from autopilot.lib.rotation import euler_from_quat, quat_from_euler
from sim.battery import open_circuit_voltage_v
from sim.ground import resting_quat, thrust_lifts_off, touchdown_rates_rad_s
from sim.rigid_body import BodyConstants, body_constants, rk4_step
from sim.rotors import motor_ode_coefficients
from sim.vehicle_params import GRAVITY_M_S2, VehicleParams

__all__ = [
    "PlantState",
    "Stepper",
    "euler_from_quat",
    "initial_state",
    "step",
    "step_python",
    "stepper",
]

Vec3 = tuple[float, float, float]
Rotors6 = tuple[float, float, float, float, float, float]


@dataclass(init=False, slots=True, unsafe_hash=True)
class PlantState:
    """The true state of the vehicle after a step (what sensors measure, with noise)."""

    pos_ned_m: Final[Vec3]
    vel_ned_m_s: Final[Vec3]
    """Earth-frame velocity."""
    quat_wxyz: Final[tuple[float, float, float, float]]
    """Attitude, body -> earth."""
    rates_body_rad_s: Final[Vec3]
    rotor_rad_s: Final[Rotors6]
    """Rotor speeds, rotor 1..6 (always >= 0; spin directions are in sim.rotors)."""
    charge_used_c: Final[float]
    """Coulombs drawn from the battery."""
    on_ground: Final[bool]
    accel_body_m_s2: Final[Vec3]
    """Specific force in the body frame at this state (an accelerometer's reading; at rest
    on level ground (0, 0, -g))."""
    battery_voltage_v: Final[float]
    """Terminal voltage during the step that produced this state."""
    battery_current_a: Final[float]
    """Battery current at the start of that step (V = V_oc - R_int I holds exactly)."""

    def __init__(
        self,
        pos_ned_m: Vec3,
        vel_ned_m_s: Vec3,
        quat_wxyz: tuple[float, float, float, float],
        rates_body_rad_s: Vec3,
        rotor_rad_s: Rotors6,
        charge_used_c: float,
        on_ground: bool,
        accel_body_m_s2: Vec3,
        battery_voltage_v: float,
        battery_current_a: float,
    ) -> None:
        self.pos_ned_m = pos_ned_m
        self.vel_ned_m_s = vel_ned_m_s
        self.quat_wxyz = quat_wxyz
        self.rates_body_rad_s = rates_body_rad_s
        self.rotor_rad_s = rotor_rad_s
        self.charge_used_c = charge_used_c
        self.on_ground = on_ground
        self.accel_body_m_s2 = accel_body_m_s2
        self.battery_voltage_v = battery_voltage_v
        self.battery_current_a = battery_current_a


class _Constants:
    """Everything ``step`` needs from a VehicleParams, precomputed once per object."""

    __slots__ = ("body", "motor", "rotor", "vehicle")

    def __init__(self, p: VehicleParams) -> None:
        self.vehicle = p
        self.body: BodyConstants = body_constants(p)
        apv, b, c = motor_ode_coefficients(p)
        rm = p.motor_resistance_ohm
        rb = p.battery.internal_resistance_ohm
        self.motor = (apv, b, b * b, 4.0 * c, 0.5 / c, 1.0 / c, p.motor_kv_v_s, 1.0 / rm, rb / rm)
        kt, arm = p.kt_n_s2, p.arm_length_m
        self.rotor = (
            kt,
            kt * arm,
            kt * arm * math.sqrt(3.0) / 2.0,
            p.kq_nm_s2,
            p.mass_kg * GRAVITY_M_S2,
            1.0 / p.mass_kg,
            p.drag_lin_n_s_m / p.mass_kg,
        )


_CACHE: dict[int, _Constants] = {}


def _constants(p: VehicleParams) -> _Constants:
    k = _CACHE.get(id(p))
    if k is None or k.vehicle is not p:
        if len(_CACHE) > 64:
            _CACHE.clear()
        k = _Constants(p)
        _CACHE[id(p)] = k
    return k


def initial_state(p: VehicleParams, yaw_rad: float = 0.0, ground_d_m: float = 0.0) -> PlantState:
    """Resting level on the ground at (0, 0, ground_d), rotors stopped, battery full."""
    return PlantState(
        pos_ned_m=(0.0, 0.0, ground_d_m),
        vel_ned_m_s=(0.0, 0.0, 0.0),
        quat_wxyz=quat_from_euler(0.0, 0.0, yaw_rad),
        rates_body_rad_s=(0.0, 0.0, 0.0),
        rotor_rad_s=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        charge_used_c=0.0,
        on_ground=True,
        accel_body_m_s2=(0.0, 0.0, -GRAVITY_M_S2),
        battery_voltage_v=open_circuit_voltage_v(p.battery, 0.0),
        battery_current_a=0.0,
    )


_ZERO3 = (0.0, 0.0, 0.0)

Stepper = Callable[[PlantState, Sequence[float], float, Vec3, int, float], PlantState]
"""``f(state, duty, dt_s, wind_ned_m_s, failed_motor_mask, ground_d_m)``: :func:`step`
with the vehicle parameters bound (see :func:`stepper`)."""


def step(
    s: PlantState,
    duty: Sequence[float],
    p: VehicleParams,
    dt_s: float,
    wind_ned_m_s: Vec3 = (0.0, 0.0, 0.0),
    failed_motor_mask: int = 0,
    ground_d_m: float = 0.0,
) -> PlantState:
    """Advance the plant by ``dt_s`` with six ESC duty cycles (rotor 1..6).

    Duties are clipped to [0, 1] (NaN -> 0); bit i-1 of ``failed_motor_mask`` fails rotor i
    (duty forced to 0)."""
    return step_python(s, duty, p, dt_s, wind_ned_m_s, failed_motor_mask, ground_d_m)


def stepper(p: VehicleParams) -> Stepper:
    """:func:`step` for one parameter set (the vehicle's tick calls it 250 times per
    simulated second)."""

    def py_step(
        s: PlantState,
        duty: Sequence[float],
        dt_s: float,
        wind_ned_m_s: Vec3 = (0.0, 0.0, 0.0),
        failed_motor_mask: int = 0,
        ground_d_m: float = 0.0,
    ) -> PlantState:
        return step_python(s, duty, p, dt_s, wind_ned_m_s, failed_motor_mask, ground_d_m)

    return py_step


def step_python(
    s: PlantState,
    duty: Sequence[float],
    p: VehicleParams,
    dt_s: float,
    wind_ned_m_s: Vec3 = (0.0, 0.0, 0.0),
    failed_motor_mask: int = 0,
    ground_d_m: float = 0.0,
) -> PlantState:
    """The reference implementation of :func:`step` in plain Python floats.

    The six rotors are written out one by one below (the same lines for each; a loop costs
    ~2 us more per step); see sim.rotors for the geometry."""
    if not dt_s > 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    k = _CACHE.get(id(p))
    if k is None or k.vehicle is not p:
        k = _constants(p)
    apv, b, b2, c4, inv2c, inv_c, kv, inv_rm, rb_rm = k.motor
    kt, ktl, ktl3, kq, weight, inv_m, cv = k.rotor
    h = dt_s
    hh = 0.5 * h
    sqrt = math.sqrt
    exp = math.exp

    # 1. duties
    d1, d2, d3, d4, d5, d6 = duty
    d1 = 0.0 if not d1 > 0.0 else (1.0 if d1 > 1.0 else d1)
    d2 = 0.0 if not d2 > 0.0 else (1.0 if d2 > 1.0 else d2)
    d3 = 0.0 if not d3 > 0.0 else (1.0 if d3 > 1.0 else d3)
    d4 = 0.0 if not d4 > 0.0 else (1.0 if d4 > 1.0 else d4)
    d5 = 0.0 if not d5 > 0.0 else (1.0 if d5 > 1.0 else d5)
    d6 = 0.0 if not d6 > 0.0 else (1.0 if d6 > 1.0 else d6)
    if failed_motor_mask:
        if failed_motor_mask & 1:
            d1 = 0.0
        if failed_motor_mask & 2:
            d2 = 0.0
        if failed_motor_mask & 4:
            d3 = 0.0
        if failed_motor_mask & 8:
            d4 = 0.0
        if failed_motor_mask & 16:
            d5 = 0.0
        if failed_motor_mask & 32:
            d6 = 0.0

    # 2. battery: V = V_oc - R_b sum d_i (d_i V - Kv O_i) / R_m, solved for V
    o1, o2, o3, o4, o5, o6 = s.rotor_rad_s
    sum_d2 = d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4 + d5 * d5 + d6 * d6
    sum_do = d1 * o1 + d2 * o2 + d3 * o3 + d4 * o4 + d5 * o5 + d6 * o6
    v_oc = open_circuit_voltage_v(p.battery, s.charge_used_c)
    vb = (v_oc + rb_rm * kv * sum_do) / (1.0 + rb_rm * sum_d2)
    if vb < 0.0:
        vb = 0.0
    i_bat = (vb * sum_d2 - kv * sum_do) * inv_rm

    # 3. rotors, exact solution of O' = a - b O - c O^2 with a = apv d V (see sim.rotors):
    #    roots wp >= 0 > wm, span = wp - wm = sq / c, x = O - wp decays as
    #    x(t) = span x0 E / (x0 (1 - E) + span), E = exp(-sq t). h_i at t + h/2, e_i at t + h.
    c4v = c4 * apv * vb
    sq = sqrt(b2 + c4v * d1)
    wp = (sq - b) * inv2c
    span = sq * inv_c
    x0 = o1 - wp
    ex = exp(-sq * hh)
    xe = x0 * ex
    h1 = wp + span * xe / (x0 - xe + span)
    xe *= ex
    e1 = wp + span * xe / (x0 - xe + span)
    sq = sqrt(b2 + c4v * d2)
    wp = (sq - b) * inv2c
    span = sq * inv_c
    x0 = o2 - wp
    ex = exp(-sq * hh)
    xe = x0 * ex
    h2 = wp + span * xe / (x0 - xe + span)
    xe *= ex
    e2 = wp + span * xe / (x0 - xe + span)
    sq = sqrt(b2 + c4v * d3)
    wp = (sq - b) * inv2c
    span = sq * inv_c
    x0 = o3 - wp
    ex = exp(-sq * hh)
    xe = x0 * ex
    h3 = wp + span * xe / (x0 - xe + span)
    xe *= ex
    e3 = wp + span * xe / (x0 - xe + span)
    sq = sqrt(b2 + c4v * d4)
    wp = (sq - b) * inv2c
    span = sq * inv_c
    x0 = o4 - wp
    ex = exp(-sq * hh)
    xe = x0 * ex
    h4 = wp + span * xe / (x0 - xe + span)
    xe *= ex
    e4 = wp + span * xe / (x0 - xe + span)
    sq = sqrt(b2 + c4v * d5)
    wp = (sq - b) * inv2c
    span = sq * inv_c
    x0 = o5 - wp
    ex = exp(-sq * hh)
    xe = x0 * ex
    h5 = wp + span * xe / (x0 - xe + span)
    xe *= ex
    e5 = wp + span * xe / (x0 - xe + span)
    sq = sqrt(b2 + c4v * d6)
    wp = (sq - b) * inv2c
    span = sq * inv_c
    x0 = o6 - wp
    ex = exp(-sq * hh)
    xe = x0 * ex
    h6 = wp + span * xe / (x0 - xe + span)
    xe *= ex
    e6 = wp + span * xe / (x0 - xe + span)

    # rotor inputs (F_w, M_p, M_q, M_r, W_G) at t, t + h/2, t + h
    s1, s2, s3, s4, s5, s6 = o1 * o1, o2 * o2, o3 * o3, o4 * o4, o5 * o5, o6 * o6
    u0 = (
        kt * (s1 + s2 + s3 + s4 + s5 + s6),
        ktl * (s5 - s2 + 0.5 * (s4 + s6 - s1 - s3)),
        ktl3 * (s1 - s3 - s4 + s6),
        kq * (s2 + s4 + s6 - s1 - s3 - s5),
        o2 + o4 + o6 - o1 - o3 - o5,
    )
    s1, s2, s3, s4, s5, s6 = h1 * h1, h2 * h2, h3 * h3, h4 * h4, h5 * h5, h6 * h6
    uh = (
        kt * (s1 + s2 + s3 + s4 + s5 + s6),
        ktl * (s5 - s2 + 0.5 * (s4 + s6 - s1 - s3)),
        ktl3 * (s1 - s3 - s4 + s6),
        kq * (s2 + s4 + s6 - s1 - s3 - s5),
        h2 + h4 + h6 - h1 - h3 - h5,
    )
    s1, s2, s3, s4, s5, s6 = e1 * e1, e2 * e2, e3 * e3, e4 * e4, e5 * e5, e6 * e6
    u1 = (
        kt * (s1 + s2 + s3 + s4 + s5 + s6),
        ktl * (s5 - s2 + 0.5 * (s4 + s6 - s1 - s3)),
        ktl3 * (s1 - s3 - s4 + s6),
        kq * (s2 + s4 + s6 - s1 - s3 - s5),
        e2 + e4 + e6 - e1 - e3 - e5,
    )

    # 4./5. rigid body and ground
    on_ground = s.on_ground
    if on_ground and not thrust_lifts_off(weight, u1[0]):
        pos, vel, quat = s.pos_ned_m, s.vel_ned_m_s, s.quat_wxyz
        rates = _ZERO3  # resting: the touchdown step's levelling rates do not persist
    else:
        # lifting off from rest starts from rest: the touchdown step's levelling rates are
        # what the gyro felt, not a spin the body keeps
        n, e, dd, vn, ve, vd, qw, qx, qy, qz, pr, qr, rr = rk4_step(
            s.pos_ned_m,
            s.vel_ned_m_s,
            s.quat_wxyz,
            _ZERO3 if on_ground else s.rates_body_rad_s,
            u0,
            uh,
            u1,
            k.body,
            wind_ned_m_s,
            h,
        )
        qn = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        quat = (qw * qn, qx * qn, qy * qn, qz * qn)
        if dd >= ground_d_m:
            # touchdown, or a lift-off that did not clear the ground: rest level (sim.ground)
            on_ground = True
            vel = rates = (0.0, 0.0, 0.0)
            if s.on_ground:
                pos, quat = s.pos_ned_m, s.quat_wxyz
            else:
                q_air = quat
                pos, quat = (n, e, ground_d_m), resting_quat(quat)
                rates = touchdown_rates_rad_s(q_air, quat, h)
        else:
            on_ground = False
            pos = (n, e, dd)
            vel = (vn, ve, vd)
            rates = (pr, qr, rr)

    # specific force in the body frame at the new state: contact holds the body against
    # gravity on the ground; in the air thrust + drag (gravity is not sensed)
    qw, qx, qy, qz = quat
    if on_ground:
        g = GRAVITY_M_S2
        accel = (
            -g * 2.0 * (qx * qz - qw * qy),
            -g * 2.0 * (qy * qz + qw * qx),
            -g * (1.0 - 2.0 * (qx * qx + qy * qy)),
        )
    else:
        # drag / m in earth axes rotated into the body frame: R^T f
        fx = cv * (wind_ned_m_s[0] - vel[0])
        fy = cv * (wind_ned_m_s[1] - vel[1])
        fz = cv * (wind_ned_m_s[2] - vel[2])
        accel = (
            (1.0 - 2.0 * (qy * qy + qz * qz)) * fx
            + 2.0 * (qx * qy + qw * qz) * fy
            + 2.0 * (qx * qz - qw * qy) * fz,
            2.0 * (qx * qy - qw * qz) * fx
            + (1.0 - 2.0 * (qx * qx + qz * qz)) * fy
            + 2.0 * (qy * qz + qw * qx) * fz,
            2.0 * (qx * qz + qw * qy) * fx
            + 2.0 * (qy * qz - qw * qx) * fy
            + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz
            - u1[0] * inv_m,
        )

    # charge drawn: Simpson's rule on I_bat(t) = (V sum d^2 - Kv sum d_i O_i(t)) / R_m
    sum_do_h = d1 * h1 + d2 * h2 + d3 * h3 + d4 * h4 + d5 * h5 + d6 * h6
    sum_do_e = d1 * e1 + d2 * e2 + d3 * e3 + d4 * e4 + d5 * e5 + d6 * e6
    mean_do = (sum_do + 4.0 * sum_do_h + sum_do_e) / 6.0
    charge = s.charge_used_c + (vb * sum_d2 - kv * mean_do) * inv_rm * h

    return PlantState(
        pos, vel, quat, rates, (e1, e2, e3, e4, e5, e6), charge, on_ground, accel, vb, i_bat
    )
