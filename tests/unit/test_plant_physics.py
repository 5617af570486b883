"""The plant obeys the thesis model: hover, free fall, rotor torque signs, drag, motor time
constant, battery sag, ground contact, attitude normalisation, gravity sign."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.lib.rotation import quat_from_euler
from sim.battery import open_circuit_voltage_v
from sim.plant import PlantState, euler_from_quat, initial_state, step
from sim.rigid_body import BodyState, body_constants, body_derivative, rk4_step
from sim.rotors import (
    ROTOR_SPIN,
    ROTOR_X_PER_ARM,
    ROTOR_Y_PER_ARM,
    motor_ode_coefficients,
    motor_time_constant_s,
    propagate_rotor,
    rotor_forces,
    steady_input_voltage_v,
    steady_rotor_speed_rad_s,
)
from sim.vehicle_params import DEFAULT_VEHICLE as P
from sim.vehicle_params import GRAVITY_M_S2 as G
from sim.vehicle_params import VehicleParams, hover_rotor_speed_rad_s

DT = 0.004
OMEGA_H = hover_rotor_speed_rad_s(P)  # sqrt(2.02 * 9.80665 / (6 * 8.54858e-6)) = 621.46 rad/s
NO_BATTERY_SAG = replace(P, battery=replace(P.battery, internal_resistance_ohm=0.0))


def airborne(
    *,
    d_m: float = -100.0,
    vel: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rates: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rotor: float = 0.0,
) -> PlantState:
    """A state in the air (the plant's initial_state is on the ground)."""
    return PlantState(
        pos_ned_m=(0.0, 0.0, d_m),
        vel_ned_m_s=vel,
        quat_wxyz=quat_from_euler(*rpy),
        rates_body_rad_s=rates,
        rotor_rad_s=(rotor,) * 6,
        charge_used_c=0.0,
        on_ground=False,
        accel_body_m_s2=(0.0, 0.0, 0.0),
        battery_voltage_v=16.8,
        battery_current_a=0.0,
    )


def holding_duty(s: PlantState, vp: VehicleParams = P, omega: float = OMEGA_H) -> float:
    """Duty that holds all six rotors at ``omega`` with the battery sagging under that load:
    d V(d) = V_in(omega), V(d) = (V_oc + (Rb/Rm) Kv 6 d omega) / (1 + (Rb/Rm) 6 d^2)."""
    v_in = steady_input_voltage_v(vp, omega)
    v_oc = open_circuit_voltage_v(vp.battery, s.charge_used_c)
    rb_rm = vp.battery.internal_resistance_ohm / vp.motor_resistance_ohm
    d = v_in / v_oc
    for _ in range(50):
        vb = (v_oc + rb_rm * vp.motor_kv_v_s * 6 * d * omega) / (1 + rb_rm * 6 * d * d)
        d = v_in / vb
    return d


def run(
    s: PlantState,
    duty: list[float],
    seconds: float,
    *,
    dt: float = DT,
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    failed_motor_mask: int = 0,
    ground_d_m: float = 0.0,
) -> PlantState:
    for _ in range(round(seconds / dt)):
        s = step(s, duty, P, dt, wind_ned_m_s, failed_motor_mask, ground_d_m)
    return s


# --- hover and free fall -----------------------------------------------------------------


def test_hover_rotor_speed_gives_zero_vertical_acceleration() -> None:
    # F_w = 6 kT Ω_h² = m g, so w' = g - F_w/m = 0 (eq. 2.37c at level attitude)
    u = rotor_forces(P, (OMEGA_H,) * 6)
    assert u[0] == pytest.approx(P.mass_kg * G, rel=1e-12)  # 19.8094 N
    x: BodyState = (0, 0, -100, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0)
    dx = body_derivative(x, u, body_constants(P), (0.0, 0.0, 0.0))
    assert dx[3:6] == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert dx[10:13] == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)  # symmetric: no torque


def test_plant_holds_hover_with_the_holding_duty() -> None:
    s = airborne(rotor=OMEGA_H)
    d = holding_duty(s)
    assert 0.5 < d < 0.6  # default vehicle hovers at ~0.554 duty on a full battery
    s = run(s, [d] * 6, 1.0)
    assert abs(s.vel_ned_m_s[2]) < 0.01  # the battery drains 0.1 % in 1 s: negligible
    assert s.pos_ned_m[2] == pytest.approx(-100.0, abs=0.01)
    assert s.accel_body_m_s2 == pytest.approx((0.0, 0.0, -G), abs=0.01)


def test_free_fall_without_drag() -> None:
    p = replace(P, drag_lin_n_s_m=0.0)
    s = airborne(d_m=-100.0)
    for _ in range(500):  # 2 s
        s = step(s, [0.0] * 6, p, DT)
    # d = -100 + g t² / 2 = -100 + 9.80665 * 4 / 2 = -80.3867 m; RK4 is exact for constant g
    assert s.pos_ned_m[2] == pytest.approx(-100.0 + 0.5 * G * 4.0, abs=1e-9)
    assert s.vel_ned_m_s[2] == pytest.approx(2.0 * G, abs=1e-9)  # 19.6133 m/s
    assert s.accel_body_m_s2 == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)  # weightless
    assert not s.on_ground


def test_falling_with_linear_drag_approaches_terminal_velocity() -> None:
    # vd(t) = (m g / aT)(1 - exp(-aT t / m)) = 19.8094 * (1 - e^-0.990099) = 12.449 m/s
    s = run(airborne(d_m=-500.0), [0.0] * 6, 2.0)
    tau = P.mass_kg / P.drag_lin_n_s_m
    assert s.vel_ned_m_s[2] == pytest.approx(
        P.mass_kg * G / P.drag_lin_n_s_m * (1 - math.exp(-2.0 / tau)), rel=1e-8
    )
    # the accelerometer feels the drag: specific force = -aT v / m along body z (up)
    assert s.accel_body_m_s2[2] == pytest.approx(-s.vel_ned_m_s[2] / tau, rel=1e-9)


# --- rotor torques -------------------------------------------------------------------------


def test_rotor_forces_by_hand_for_rotor_1() -> None:
    fw, mp, mq, mr, wg = rotor_forces(P, (600.0, 0, 0, 0, 0, 0))
    t = 8.54858e-6 * 600.0**2  # 3.07749 N
    assert fw == pytest.approx(t)
    assert mp == pytest.approx(-0.243 / 2 * t)  # -y1 T1 = -0.1215 * 3.07749 = -0.37392 N m
    assert mq == pytest.approx(0.243 * math.sqrt(3) / 2 * t)  # x1 T1 = 0.64764 N m
    assert mr == pytest.approx(-1.368e-7 * 600.0**2)  # -kQ Ω1² = -0.049248 N m
    assert wg == pytest.approx(-600.0)


# rotor, sign of roll torque (-y_i), sign of pitch torque (x_i)  (THESIS_MODEL.md table)
TORQUE_SIGNS = [(1, -1, 1), (2, -1, 0), (3, -1, -1), (4, 1, -1), (5, 1, 0), (6, 1, 1)]


@pytest.mark.parametrize(("rotor", "roll_sign", "pitch_sign"), TORQUE_SIGNS)
def test_each_rotor_rolls_and_pitches_per_the_geometry_table(
    rotor: int, roll_sign: int, pitch_sign: int
) -> None:
    i = rotor - 1
    assert math.copysign(1, -ROTOR_Y_PER_ARM[i]) == roll_sign
    _, mp, mq, _, _ = rotor_forces(P, tuple(500.0 if j == i else 0.0 for j in range(6)))
    assert math.copysign(1, mp) == roll_sign
    assert (round(mq, 12) > 0) - (round(mq, 12) < 0) == pitch_sign
    # end to end through the plant: hover, then rotor i a little faster for 0.1 s
    s = airborne(rotor=OMEGA_H)
    duty = [holding_duty(s)] * 6
    duty[i] += 0.05
    s = run(s, duty, 0.1)
    p_rate, q_rate, _ = s.rates_body_rad_s
    assert math.copysign(1, p_rate) == roll_sign
    assert abs(p_rate) > 0.05
    if pitch_sign:
        assert math.copysign(1, q_rate) == pitch_sign
        assert abs(q_rate) > 0.05
    else:
        assert abs(q_rate) < 0.05 * abs(p_rate)  # only gyroscopic/cross coupling


def test_yaw_acceleration_from_kq_imbalance() -> None:
    # rotors 2, 4, 6 (spin +1) at 650 rad/s, 1, 3, 5 at 600 rad/s:
    # M_r = kQ * 3 * (650² - 600²) = 1.368e-7 * 3 * 62 500 = 0.025650 N m
    # r' = M_r / Jzz = 0.025650 / 0.021 = 1.22143 rad/s²  (positive: nose turns east)
    u = rotor_forces(P, (600.0, 650.0, 600.0, 650.0, 600.0, 650.0))
    assert u[3] == pytest.approx(0.025650, rel=1e-4)
    assert u[1] == pytest.approx(0.0, abs=1e-12)
    assert u[2] == pytest.approx(0.0, abs=1e-12)
    x: BodyState = (0, 0, -100, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0)
    dx = body_derivative(x, u, body_constants(P), (0.0, 0.0, 0.0))
    assert dx[12] == pytest.approx(1.22143, rel=1e-4)
    # plant: spin +1 rotors faster -> positive yaw rate and growing heading
    s = airborne(rotor=OMEGA_H)
    d = holding_duty(s)
    s = run(s, [d - 0.03, d + 0.03] * 3, 0.5)
    assert s.rates_body_rad_s[2] > 0.05
    assert euler_from_quat(s.quat_wxyz)[2] > 0.0


def test_gyroscopic_term_signs() -> None:
    # p' = (J_P/Jxx) q W_G, q' = -(J_P/Jyy) p W_G with W_G = 100 rad/s (spin +1 faster):
    # 6e-6 / 0.011 * 1 * 100 = 0.054545 rad/s², -6e-6 / 0.015 * 1 * 100 = -0.04 rad/s²
    # (aR damping and Euler coupling removed by taking the other rates zero / aR = 0)
    k = body_constants(replace(P, drag_rot_nm_s=0.0))
    base: BodyState = (0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0)
    u = (0.0, 0.0, 0.0, 0.0, 100.0)
    dx = body_derivative((*base[:10], 0.0, 1.0, 0.0), u, k, (0.0, 0.0, 0.0))
    assert dx[10] == pytest.approx(0.054545, rel=1e-4)
    dx = body_derivative((*base[:10], 1.0, 0.0, 0.0), u, k, (0.0, 0.0, 0.0))
    assert dx[11] == pytest.approx(-0.04, rel=1e-9)


def test_pitched_hover_accelerates_north() -> None:
    # nose down 10° (θ = -10°) with hover thrust m g along -z_B:
    # a_N = -(F_w/m) sθ = 9.80665 * sin 10° = 1.70291 m/s², a_D = g (1 - cos 10°) = 0.14899
    # (the body-frame form is u' = -g sθ + ...: THESIS_MODEL.md notes the printed sign)
    u = rotor_forces(P, (OMEGA_H,) * 6)
    q = quat_from_euler(0.0, math.radians(-10.0), 0.0)
    x: BodyState = (0, 0, -100, 0, 0, 0, *q, 0, 0, 0)
    dx = body_derivative(x, u, body_constants(P), (0.0, 0.0, 0.0))
    assert dx[3] == pytest.approx(1.70291, rel=1e-4)
    assert dx[4] == pytest.approx(0.0, abs=1e-12)
    assert dx[5] == pytest.approx(0.14899, rel=1e-3)
    s = airborne(rotor=OMEGA_H, rpy=(0.0, math.radians(-10.0), 0.0))
    s = run(s, [holding_duty(s)] * 6, 0.2)
    # v_N ≈ 1.703 * 0.2 = 0.3406 less ~5 % drag loss over 0.2 s (aT t / 2m = 0.0495)
    assert 0.31 < s.vel_ned_m_s[0] < 0.345
    assert abs(s.vel_ned_m_s[1]) < 1e-9


def test_drag_acts_on_air_relative_velocity() -> None:
    # at rest in a 5 m/s northerly flow: a_N = (aT / m) * 5 = 5 / 2.02 = 2.47525 m/s²
    u = rotor_forces(P, (OMEGA_H,) * 6)
    x: BodyState = (0, 0, -100, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0)
    dx = body_derivative(x, u, body_constants(P), (5.0, 0.0, 0.0))
    assert dx[3] == pytest.approx(2.47525, rel=1e-5)
    s = airborne(rotor=OMEGA_H)
    s = run(s, [holding_duty(s)] * 6, 20.0, wind_ned_m_s=(5.0, 0.0, 0.0))
    assert s.vel_ned_m_s[0] == pytest.approx(5.0, abs=1e-3)  # drifts with the wind (tau 2 s)


# --- energy --------------------------------------------------------------------------------


def test_horizontal_kinetic_energy_decays_with_drag() -> None:
    # rotors stopped: earth-frame drag -aT v is linear and isotropic and gravity is vertical,
    # so horizontal velocity decays as exp(-aT t / m) and its kinetic energy as
    # exp(-2 aT t / m): after 2 s exp(-2 * 1.0 * 2 / 2.02) = exp(-1.980198) = 0.138041
    s0 = airborne(d_m=-500.0, vel=(10.0, 5.0, 0.0))
    s = run(s0, [0.0] * 6, 2.0)
    ke = 0.5 * P.mass_kg * (s.vel_ned_m_s[0] ** 2 + s.vel_ned_m_s[1] ** 2)
    ke0 = 0.5 * P.mass_kg * (10.0**2 + 5.0**2)  # 126.25 J
    assert ke / ke0 == pytest.approx(0.138041, rel=1e-5)


def _energy(s: PlantState) -> float:
    """Kinetic (translation + rotation) + potential energy, rotors stopped."""
    v = s.vel_ned_m_s
    w = s.rates_body_rad_s
    return (
        0.5 * P.mass_kg * (v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
        + 0.5 * (P.jxx_kg_m2 * w[0] ** 2 + P.jyy_kg_m2 * w[1] ** 2 + P.jzz_kg_m2 * w[2] ** 2)
        - P.mass_kg * G * s.pos_ned_m[2]
    )


finite = st.floats(-10.0, 10.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(vel=st.tuples(finite, finite, finite), rates=st.tuples(finite, finite, finite))
def test_energy_never_grows_without_thrust(
    vel: tuple[float, float, float], rates: tuple[float, float, float]
) -> None:
    # dE/dt = -aT |v|² - aR |ω|² <= 0 (Euler's cross terms do no work)
    s = airborne(d_m=-1000.0, vel=vel, rates=rates)
    e = _energy(s)
    for _ in range(50):
        s = step(s, [0.0] * 6, P, DT)
        e_new = _energy(s)
        assert e_new <= e + 1e-9 * max(1.0, abs(e))
        e = e_new


# --- motors and battery --------------------------------------------------------------------


def _rise_time_to_63_percent(
    vp: VehicleParams, duty0: float, duty1: float, dt: float
) -> tuple[float, float]:
    """Time for rotor 1 to cover 63.2 % of a duty step (interpolated), and the final speed."""
    s = initial_state(vp)
    for _ in range(round(0.5 / dt)):  # settle at duty0
        s = step(s, [duty0] * 6, vp, dt)
    w0 = s.rotor_rad_s[0]
    w_final = steady_rotor_speed_rad_s(vp, duty1 * 16.8)
    target = w0 + 0.632 * (w_final - w0)
    t = 0.0
    prev = w0
    while True:
        s = step(s, [duty1] * 6, vp, dt)
        t += dt
        w = s.rotor_rad_s[0]
        if w >= target:
            return t - dt * (w - target) / (w - prev), w_final
        prev = w


def test_motor_small_step_time_constant_matches_linearisation() -> None:
    # Linearised about the final speed O_f: J O' = Kt (V - Kv O)/R - kQ O² gives
    # d(O')/dO = -(Kt Kv / (R J) + 2 kQ O_f / J), so tau = J / (Kt Kv / R + 2 kQ O_f):
    # at hover 6e-6 / (0.0086² / 0.6 + 2 * 1.368e-7 * 621.5) = 6e-6 / (1.2327e-4 + 1.7004e-4)
    # = 0.0205 s. A small step (duty 0.50 -> 0.55, on the ground, no battery sag) rises
    # to 63 % of the change in ~tau.
    t63, w_final = _rise_time_to_63_percent(NO_BATTERY_SAG, 0.50, 0.55, 0.0005)
    tau = motor_time_constant_s(NO_BATTERY_SAG, w_final)
    assert 0.018 < tau < 0.023
    assert t63 == pytest.approx(tau, rel=0.15)


def test_motor_step_from_rest_is_slower_than_the_linear_tau() -> None:
    # From standstill the quadratic load is weaker at low speed; the exact Riccati solution
    # x/x0 = E span / (span - O+ (1 - E)), E = exp(-t/tau), span/O+ = 2 s / (s - b)
    # reaches 63 % when E = 0.368 (1 - r) / (1 - 0.368 r), r = O+ / span.
    apv, b, c = motor_ode_coefficients(NO_BATTERY_SAG)
    a = apv * 0.55 * 16.8
    sq = math.sqrt(b * b + 4 * a * c)
    r = (sq - b) / (2 * sq)
    e63 = 0.368 * (1 - r) / (1 - 0.368 * r)
    t63_expected = -math.log(e63) / sq
    t63, _ = _rise_time_to_63_percent(NO_BATTERY_SAG, 0.0, 0.55, 0.0005)
    assert t63 == pytest.approx(t63_expected, rel=0.02)
    assert t63 > 1.1 * (1 / sq)


def test_exact_motor_solution_matches_fine_integration() -> None:
    apv, b, c = motor_ode_coefficients(P)
    v, w = 9.0, 100.0
    w_exact = propagate_rotor(w, v, 0.05, apv, b, c)
    for _ in range(50_000):  # Euler with dt = 1 µs
        w += 1e-6 * (apv * v - b * w - c * w * w)
    assert w_exact == pytest.approx(w, rel=1e-4)


def test_plant_rotor_speeds_are_the_exact_motor_solution() -> None:
    s = airborne(rotor=400.0)
    s2 = step(s, [0.3, 0.4, 0.5, 0.6, 0.7, 0.8], P, DT)
    apv, b, c = motor_ode_coefficients(P)
    for i, d in enumerate([0.3, 0.4, 0.5, 0.6, 0.7, 0.8]):
        expected = propagate_rotor(400.0, d * s2.battery_voltage_v, DT, apv, b, c)
        assert s2.rotor_rad_s[i] == pytest.approx(expected, rel=1e-12)


def test_battery_voltage_under_load_by_hand() -> None:
    # six rotors at 600 rad/s, duty 0.5, full battery V_oc = 4 * 4.2 = 16.8 V:
    # sum d² = 1.5, sum d O = 1800, Rb/Rm = 0.024 / 0.6 = 0.04
    # V = (16.8 + 0.04 * 0.0086 * 1800) / (1 + 0.04 * 1.5) = 17.4192 / 1.06 = 16.43321 V
    # I = (V * 1.5 - 0.0086 * 1800) / 0.6 = (24.64981 - 15.48) / 0.6 = 15.28302 A
    s = step(airborne(rotor=600.0), [0.5] * 6, P, DT)
    assert s.battery_voltage_v == pytest.approx(16.43321, abs=1e-5)
    assert s.battery_current_a == pytest.approx(15.28302, abs=1e-5)
    # V = V_oc - I R_int
    assert s.battery_voltage_v == pytest.approx(16.8 - 0.024 * s.battery_current_a, abs=1e-12)


def test_charge_runs_down_and_voltage_follows() -> None:
    s = initial_state(P)
    s = run(s, [0.45] * 6, 10.0)  # below hover thrust: stays on the ground, rotors spinning
    assert s.on_ground
    # charge is the integral of the current; rotors settle within ~0.1 s, current ~const
    assert s.charge_used_c == pytest.approx(10.0 * s.battery_current_a, rel=0.01)
    v_oc = open_circuit_voltage_v(P.battery, s.charge_used_c)
    assert v_oc < 16.8
    assert s.battery_voltage_v == pytest.approx(v_oc - 0.024 * s.battery_current_a, abs=1e-3)


def test_default_vehicle_thrust_to_weight_is_two_at_full_duty() -> None:
    s = run(initial_state(P), [1.0] * 6, 0.3)  # lifts off; rotor speed settles in ~0.1 s
    w = s.rotor_rad_s[0]
    assert (w / OMEGA_H) ** 2 == pytest.approx(2.0, abs=0.05)  # (880.8 / 621.5)² = 2.009
    assert w == pytest.approx(P.max_rotor_rad_s, rel=0.02)


def test_failed_motor_spins_down_and_upsets_the_vehicle() -> None:
    s = airborne(rotor=OMEGA_H)
    d = holding_duty(s)
    s = run(s, [d] * 6, 0.3, failed_motor_mask=0b000001)
    assert s.rotor_rad_s[0] < 0.02 * OMEGA_H  # back-emf braking, ~0.05 s time constant
    assert s.rotor_rad_s[1] > 0.9 * OMEGA_H
    p_rate, q_rate, r_rate = s.rates_body_rad_s
    # losing rotor 1 (front right, spin -1): roll right, nose down, yaw right
    assert p_rate > 0.0
    assert q_rate < 0.0
    assert r_rate > 0.0


# --- ground contact ------------------------------------------------------------------------


def test_resting_vehicle_stays_put_for_10_s() -> None:
    s0 = initial_state(P, yaw_rad=0.5)
    s = s0
    for duty in (0.0, 0.3):  # stopped, then idling below lift-off thrust
        for _ in range(1250):  # 5 s each
            s = step(s, [duty] * 6, P, DT)
            assert s.on_ground
            assert s.pos_ned_m == (0.0, 0.0, 0.0)
            assert s.vel_ned_m_s == (0.0, 0.0, 0.0)
            assert s.rates_body_rad_s == (0.0, 0.0, 0.0)
            assert s.quat_wxyz == s0.quat_wxyz
    assert s.accel_body_m_s2 == pytest.approx((0.0, 0.0, -G), abs=1e-12)


def test_elevated_ground() -> None:
    s = initial_state(P, ground_d_m=-12.5)
    s = run(s, [0.0] * 6, 1.0, ground_d_m=-12.5)
    assert s.pos_ned_m == (0.0, 0.0, -12.5)
    assert s.on_ground


def test_drop_from_1_m_lands_and_stays() -> None:
    s = airborne(d_m=-1.0, rpy=(0.05, -0.03, 1.0))
    t_touch = None
    for i in range(750):  # 3 s
        s = step(s, [0.0] * 6, P, DT)
        if s.on_ground and t_touch is None:
            t_touch = (i + 1) * DT
        if t_touch is not None:
            assert s.on_ground
            assert abs(s.pos_ned_m[2]) < 0.01  # no bounce above 1 cm (in fact exactly 0)
    # fall time sqrt(2 h / g) = sqrt(2 / 9.80665) = 0.4516 s without drag; with drag
    # (tau = m / aT = 2.02 s) d(t) = g tau (t - tau (1 - exp(-t / tau))) = 1 m at t = 0.4686 s,
    # detected at the end of the step that crosses the ground (0.472 s)
    assert t_touch is not None
    assert 0.4686 <= t_touch < 0.4686 + DT
    assert s.pos_ned_m[2] == 0.0
    assert s.vel_ned_m_s == (0.0, 0.0, 0.0)
    roll, pitch, yaw = euler_from_quat(s.quat_wxyz)
    assert (roll, pitch) == pytest.approx((0.0, 0.0), abs=1e-12)  # sits level on its gear
    assert yaw == pytest.approx(1.0, abs=1e-6)


def test_lift_off_needs_thrust_above_weight() -> None:
    below = holding_duty(initial_state(P)) - 0.02  # spins up to just under the weight
    s = run(initial_state(P), [below] * 6, 2.0)
    assert s.on_ground
    assert s.pos_ned_m == (0.0, 0.0, 0.0)
    s = run(s, [0.7] * 6, 1.0)
    assert not s.on_ground
    assert s.pos_ned_m[2] < -0.5


# --- numerics ------------------------------------------------------------------------------

angles = st.floats(-3.0, 3.0, allow_nan=False)
rates_st = st.floats(-8.0, 8.0, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(
    rpy=st.tuples(angles, st.floats(-1.4, 1.4), angles),
    rates=st.tuples(rates_st, rates_st, rates_st),
    duty=st.lists(st.floats(0.0, 1.0), min_size=6, max_size=6),
)
def test_quaternion_stays_unit(
    rpy: tuple[float, float, float], rates: tuple[float, float, float], duty: list[float]
) -> None:
    s = airborne(d_m=-1000.0, rpy=rpy, rates=rates, rotor=OMEGA_H)
    for _ in range(50):
        s = step(s, duty, P, DT)
        qn = math.sqrt(sum(c * c for c in s.quat_wxyz))
        assert qn == pytest.approx(1.0, abs=1e-12)


def _generic_rk4(x: BodyState, u0: tuple, uh: tuple, u1: tuple, w: tuple, h: float) -> list[float]:
    k = body_constants(P)

    def f(state: list[float], u: tuple) -> tuple[float, ...]:
        return body_derivative(tuple(state), u, k, w)  # type: ignore[arg-type]

    k1 = f(list(x), u0)
    k2 = f([a + 0.5 * h * b for a, b in zip(x, k1, strict=True)], uh)
    k3 = f([a + 0.5 * h * b for a, b in zip(x, k2, strict=True)], uh)
    k4 = f([a + h * b for a, b in zip(x, k3, strict=True)], u1)
    return [
        a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
        for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)
    ]


@settings(max_examples=50, deadline=None)
@given(
    vals=st.lists(st.floats(-5.0, 5.0), min_size=13, max_size=13),
    inputs=st.lists(st.floats(-30.0, 30.0), min_size=15, max_size=15),
    wind=st.tuples(finite, finite, finite),
)
def test_unrolled_rk4_equals_textbook_rk4_of_the_derivative(
    vals: list[float], inputs: list[float], wind: tuple[float, float, float]
) -> None:
    x: BodyState = tuple(vals)  # type: ignore[assignment]
    u0, uh, u1 = tuple(inputs[0:5]), tuple(inputs[5:10]), tuple(inputs[10:15])
    got = rk4_step(x[0:3], x[3:6], x[6:10], x[10:13], u0, uh, u1, body_constants(P), wind, 0.004)  # type: ignore[arg-type]
    expected = _generic_rk4(x, u0, uh, u1, wind, 0.004)
    assert list(got) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_duty_is_clipped_and_nan_is_zero() -> None:
    s = airborne(rotor=300.0)
    a = step(s, [float("nan"), -1.0, 2.0, 0.0, 1.0, 0.5], P, DT)
    b = step(s, [0.0, 0.0, 1.0, 0.0, 1.0, 0.5], P, DT)
    assert a == b


def test_bad_time_step_is_refused() -> None:
    with pytest.raises(ValueError, match="dt_s"):
        step(initial_state(P), [0.0] * 6, P, 0.0)


def test_spin_table_matches_thesis() -> None:
    assert ROTOR_SPIN == (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)
    assert ROTOR_X_PER_ARM[0] == pytest.approx(math.sqrt(3) / 2)
    assert ROTOR_Y_PER_ARM == (0.5, 1.0, 0.5, -0.5, -1.0, -0.5)


def test_step_returns_an_ordinary_plant_state() -> None:
    # step builds its result through the slot setters (faster than the frozen __init__)
    s = step(airborne(rotor=500.0), [0.5] * 6, P, DT)
    assert replace(s) == s
    assert repr(s).startswith("PlantState(pos_ned_m=")
    with pytest.raises(AttributeError):
        s.on_ground = True  # type: ignore[misc]
