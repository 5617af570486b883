"""The hover linearisation: trim, numerical vs analytic Jacobians, per-axis SISO models."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from autopilot.tools.linear_model import (
    AXES,
    LOOP_DT_S,
    analytic_linearisation,
    axis_plants,
    hover_point,
    hover_state,
    mixer_duty_gain,
    numerical_axis_response,
    numerical_linearisation,
    plant_derivative,
)
from sim.plant import initial_state, step
from sim.vehicle_params import DEFAULT_VEHICLE as P

HP = hover_point(P)


def test_hover_point_is_the_documented_trim() -> None:
    # Ω_h = sqrt(m g / (6 kT)) = sqrt(2.02 * 9.80665 / (6 * 8.54858e-6)) = 621.46 rad/s
    assert HP.rotor_rad_s == pytest.approx(621.46, abs=0.01)
    # τ = J_P / (Kt Kv / R + 2 kQ Ω_h) = 6e-6 / (1.2327e-4 + 1.7003e-4) = 0.020457 s
    assert HP.motor_tau_s == pytest.approx(0.020457, rel=1e-4)
    # duty × terminal voltage = the steady motor voltage Kv Ω + R kQ Ω² / Kt
    #   = 0.0086 * 621.46 + 0.6 * 1.368e-7 * 621.46² / 0.0086 = 5.3446 + 3.6862 = 9.031 V,
    # and the 4S pack sags below 16.8 V under the hover current
    assert HP.duty * HP.battery_voltage_v == pytest.approx(9.031, abs=0.002)
    assert 15.5 < HP.battery_voltage_v < 16.8


def test_the_derivative_vanishes_at_hover() -> None:
    dx = plant_derivative(hover_state(HP), [HP.duty] * 6, P)
    # rotor accelerations are ~1e5 rad/s² per unit of duty error: 1e-8 is "exactly zero"
    assert np.max(np.abs(dx)) < 1e-8


def test_the_real_plant_holds_hover_at_the_trim_duty() -> None:
    w = HP.rotor_rad_s
    s = replace(initial_state(P), pos_ned_m=(0.0, 0.0, -10.0), on_ground=False,
                rotor_rad_s=(w,) * 6)  # fmt: skip
    for _ in range(250):  # 1 s at 250 Hz; the battery drains a little (~0.01 % charge)
        s = step(s, [HP.duty] * 6, P, LOOP_DT_S)
    assert math.dist(s.pos_ned_m, (0.0, 0.0, -10.0)) < 2e-3
    assert max(abs(r) for r in s.rates_body_rad_s) < 1e-9


def test_numerical_and_analytic_jacobians_agree() -> None:
    an, bn = numerical_linearisation(P, HP)
    aa, ba = analytic_linearisation(P, HP)
    # smallest non-zero entry is the battery coupling ~5e-3; central differences err ~1e-9
    np.testing.assert_allclose(an, aa, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(bn, ba, rtol=1e-6, atol=1e-6)


def test_analytic_entries_by_hand() -> None:
    a, b = analytic_linearisation(P, HP)
    g = 9.80665
    assert a[3, 7] == pytest.approx(-g)  # vn' = -g θ: nose up accelerates backwards
    assert a[4, 6] == pytest.approx(g)  # ve' = +g φ: right wing down accelerates right
    # rotor 2 sits at y = +l: dp'/dΩ2 = -l 2 kT Ω_h / Jxx
    #   = -0.243 * 2 * 8.54858e-6 * 621.46 / 0.011 = -0.23472
    assert a[9, 13] == pytest.approx(-0.23472, rel=1e-4)
    # p' = -aR/Jxx p = -0.025 / 0.011 = -2.2727
    assert a[9, 9] == pytest.approx(-2.2727, rel=1e-4)
    # duty 1 -> rotor 1: a_V (V_h + d_h ∂V/∂d_1), a_V = Kt/(R J_P) = 0.0086/(0.6 * 6e-6)
    #   = 2388.9 /(V s²); with k = R_b/R_m = 0.04, d_h = 0.55368, V_h = 16.3102 V:
    #   ∂V/∂d_1 = (k Kv Ω_h - 2 k d_h V_h)/(1 + 6 k d_h²)
    #           = (0.21378 - 0.72246)/1.07357 = -0.47381 V
    #   b = 2388.9 * (16.3102 - 0.55368 * 0.47381) = 2388.9 * 16.0479 = 38336.5
    assert b[12, 0] == pytest.approx(38336.5, rel=1e-4)
    # the shared battery couples every duty to every rotor: a_V d_h ∂V/∂d_2 = -626.70
    assert b[12, 1] == pytest.approx(-626.70, rel=1e-4)


def test_axis_plants_by_hand() -> None:
    pl = axis_plants(P, HP)
    # normalised torque 1 = three rotors on one side at full thrust: kT Ωmax² = 6.6200 N
    # roll: 6.6200 * Σ|y_i| / 2 = 6.6200 * 2 l = 6.6200 * 0.486 = 3.2173 N m
    assert pl["roll"].torque_ref_nm == pytest.approx(3.2173, rel=1e-4)
    # pitch: 6.6200 * Σ|x_i| / 2 = 6.6200 * 2 l √3/2 = 2.7863 N m
    assert pl["pitch"].torque_ref_nm == pytest.approx(2.7863, rel=1e-4)
    # yaw: kQ Ωmax² * 6/2 = 1.368e-7 * 774400 * 3 = 0.31781 N m
    assert pl["yaw"].torque_ref_nm == pytest.approx(0.31781, rel=1e-4)
    for ax in AXES:
        # the mixer's steady-state ESC model is the plant's: the chain has DC gain 1
        assert pl[ax].esc_gain == pytest.approx(1.0, abs=1e-12)
        assert pl[ax].motor_tau_s == HP.motor_tau_s


@pytest.mark.parametrize("axis", AXES)
def test_siso_model_matches_the_full_numerical_model_and_real_mixer(axis: str) -> None:
    w = np.array([0.5, 5.0, 50.0, 500.0])
    full = numerical_axis_response(P, axis, w, HP)
    _, siso = axis_plants(P, HP)[axis].transfer_function().freqresp(w)
    np.testing.assert_allclose(full, siso, rtol=1e-6)


def test_mixer_commands_a_pure_moment() -> None:
    m = mixer_duty_gain(P, HP)
    # roll and yaw commands change the duties antisymmetrically: the collective (and so
    # the battery current) does not move, which is why the SISO models decouple
    assert np.abs(m.sum(axis=0)).max() < 1e-9
    assert m[1, 1] == pytest.approx(0.0, abs=1e-12)  # rotor 2 (x = 0) takes no pitch


def test_zoh_model_samples_the_continuous_step_response() -> None:
    pl = axis_plants(P, HP)["pitch"]
    n = 50
    t = np.arange(n) * LOOP_DT_S
    _, y_cont = signal.step(pl.transfer_function(), T=t)
    _, y_disc = signal.dstep(pl.discrete_transfer_function(), n=n)
    # a held unit input is a unit step: the discrete model is exact at the samples
    np.testing.assert_allclose(np.ravel(y_disc[0]), y_cont, rtol=1e-9, atol=1e-12)


def test_pade_half_sample_delay_approximates_the_hold() -> None:
    pl = axis_plants(P, HP)["roll"]
    w = np.array([10.0, 50.0])
    disc, _ = pl.discrete_response(w)
    _, pade = pl.transfer_function(delay_s=LOOP_DT_S / 2).freqresp(w)
    # the hold adds ω T/2 of lag: 50 * 0.002 rad = 5.7°; the Padé gets it within 0.01°
    assert np.degrees(np.abs(np.angle(disc / pade))).max() < 0.01
    _, no_delay = pl.transfer_function().freqresp(w)
    assert np.degrees(np.angle(no_delay[1] / disc[1])) == pytest.approx(5.73, abs=0.01)
