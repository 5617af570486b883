"""Mixer: the inverse of eq. 2.36, the motor steady state, saturation priorities, failures."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.control.airframe_params import geometry_from_store
from autopilot.control.gains import control_store
from autopilot.control.mixer import Mixer
from autopilot.sitl.airframe import configure_airframe
from sim.rotors import steady_rotor_speed_rad_s
from sim.vehicle_params import DEFAULT_VEHICLE as P
from sim.vehicle_params import GRAVITY_M_S2

GEOM = geometry_from_store(configure_airframe(control_store(), P))
V_FULL = 16.8  # 4S pack at full charge; duty 1 could reach ~950 rad/s > Ωmax = 880
TMAX = GEOM.thrust_max_n
REF = GEOM.torque_ref_nm


def _realised(duties: tuple[float, ...], v: float, mask: int = 0) -> tuple[float, ...]:
    """(Fw, Mp, Mq, Mr) the plant's motors settle to at these duties (eq. 2.36)."""
    omega_sq = []
    for i, d in enumerate(duties):
        w = 0.0 if (mask >> i) & 1 else steady_rotor_speed_rad_s(P, d * v)
        omega_sq.append(w * w)
    return GEOM.forward(tuple(omega_sq))


def test_geometry_is_the_thesis_table() -> None:
    l_m = P.arm_length_m
    s = l_m * math.sqrt(3.0) / 2.0
    assert GEOM.rotor_x_m == pytest.approx((s, 0.0, -s, -s, 0.0, s))
    assert GEOM.rotor_y_m == pytest.approx((l_m / 2, l_m, l_m / 2, -l_m / 2, -l_m, -l_m / 2))
    assert GEOM.spin == (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)


def test_torque_references_by_hand() -> None:
    tmax = P.kt_n_s2 * 880.0**2  # 8.54858e-6 * 774400 = 6.6200 N per rotor
    # roll: one side full, lever arms l/2 + l + l/2 = 2 l = 0.486 m -> 3.2173 N m
    assert REF[0] == pytest.approx(tmax * 2 * 0.243)
    # pitch: 4 rotors at l√3/2, half of them: 2 * 0.21044 = √3 l -> 2.7863 N m
    assert REF[1] == pytest.approx(tmax * math.sqrt(3.0) * 0.243)
    # yaw: three rotors of one spin at full: 3 kQ Ωmax² = 3 * 1.368e-7 * 774400 = 0.31781
    assert REF[2] == pytest.approx(0.31781, rel=1e-4)


def test_hover_duty_by_hand() -> None:
    mixer = Mixer(GEOM)
    weight = P.mass_kg * GRAVITY_M_S2  # 2.02 * 9.80665 = 19.8094 N
    d = mixer.mix(weight, 0.0, 0.0, 0.0, V_FULL)
    # Ω_h² = 19.8094 / (6 * 8.54858e-6) = 386 219 -> Ω_h = 621.47 rad/s
    # a = R kQ / Kt = 0.6 * 1.368e-7 / 0.0086 = 9.5442e-6
    # d = (a Ω² + Kv Ω) / V = (3.6862 + 5.3446) / 16.8 = 0.53755
    assert d == pytest.approx((0.53755,) * 6, abs=1e-4)


def test_duty_scales_inversely_with_voltage() -> None:
    mixer = Mixer(GEOM)
    d_full = mixer.mix(20.0, 0.1, -0.1, 0.01, 16.8)
    d_low = mixer.mix(20.0, 0.1, -0.1, 0.01, 14.0)
    # same Ω wanted (both voltages reach Ωmax at duty 1), d ∝ 1/V
    for a, b in zip(d_full, d_low, strict=True):
        assert b == pytest.approx(a * 16.8 / 14.0)


def test_missing_voltage_falls_back_to_the_full_pack() -> None:
    mixer = Mixer(GEOM)
    assert mixer.mix(20.0, 0.0, 0.0, 0.0, math.nan) == mixer.mix(20.0, 0.0, 0.0, 0.0, V_FULL)
    assert mixer.mix(20.0, 0.0, 0.0, 0.0, 0.0) == mixer.mix(20.0, 0.0, 0.0, 0.0, V_FULL)


# Within authority: per-rotor u = T_n ± (2/3 |τr| + 1/2 |τp| + 1/2 |τy|) (pinv columns of the
# hexagon), so T_n in [0.4, 0.6] with |τ| <= 0.2 keeps every u in [0.07, 0.93].
@given(
    st.floats(0.4, 0.6),
    st.floats(-0.2, 0.2),
    st.floats(-0.2, 0.2),
    st.floats(-0.2, 0.2),
    st.floats(15.0, 16.8),
)
def test_forward_of_mixer_output_reproduces_the_demand(
    t_n: float, tr: float, tp: float, ty: float, v: float
) -> None:
    mixer = Mixer(GEOM)
    want = (t_n * TMAX, tr * REF[0], tp * REF[1], ty * REF[2])
    duties = mixer.mix(*want, v)
    assert mixer.rp_scale == 1.0 and mixer.yaw_scale == 1.0
    got = _realised(duties, v)
    assert got[0] == pytest.approx(want[0], rel=1e-6)
    for g, w, ref in zip(got[1:], want[1:], REF, strict=True):
        assert g == pytest.approx(w, abs=1e-6 * ref)


def test_big_yaw_demand_gives_way_before_roll_pitch_and_thrust() -> None:
    mixer = Mixer(GEOM)
    want = (0.5 * TMAX, 0.3 * REF[0], -0.3 * REF[1], 1.0 * REF[2])
    got = _realised(mixer.mix(*want, V_FULL), V_FULL)
    assert got[0] == pytest.approx(want[0], rel=1e-6)
    assert got[1] == pytest.approx(want[1], rel=1e-6)
    assert got[2] == pytest.approx(want[2], rel=1e-6)
    assert 0.0 < got[3] < want[3]  # yaw reduced, same sign
    assert 0.0 < mixer.yaw_scale < 1.0
    assert mixer.rp_scale == 1.0


def test_roll_at_high_thrust_shifts_the_collective_down() -> None:
    mixer = Mixer(GEOM)
    # rotor 5 would need u = 0.9 + 2/3 * 0.3 = 1.1: lower all rotors by 0.1 instead
    want = (0.9 * TMAX, 0.3 * REF[0], 0.0, 0.0)
    got = _realised(mixer.mix(*want, V_FULL), V_FULL)
    assert got[1] == pytest.approx(want[1], rel=1e-6)
    assert got[0] == pytest.approx(0.8 * TMAX, rel=1e-6)
    assert mixer.thrust_shift == pytest.approx(-0.1 * TMAX)
    assert mixer.rp_scale == 1.0


def test_roll_beyond_authority_is_scaled_keeping_thrust() -> None:
    mixer = Mixer(GEOM)
    # full roll needs a span 2 * 2/3 = 4/3 > 1 between rotors 2 and 5: α = 3/4
    want = (0.5 * TMAX, 1.0 * REF[0], 0.0, 0.0)
    got = _realised(mixer.mix(*want, V_FULL), V_FULL)
    assert mixer.rp_scale == pytest.approx(0.75)
    assert got[1] == pytest.approx(0.75 * want[1], rel=1e-6)
    assert got[0] == pytest.approx(want[0], rel=1e-6)


@given(
    st.floats(-1.0 * TMAX, 2.0 * TMAX),
    st.floats(-3.0, 3.0),
    st.floats(-3.0, 3.0),
    st.floats(-3.0, 3.0),
    st.floats(5.0, 17.0),
    st.integers(0, 63),
)
def test_duties_always_in_range_and_roll_pitch_keep_their_sign(
    t: float, tr: float, tp: float, ty: float, v: float, mask: int
) -> None:
    mixer = Mixer(GEOM)
    duties = mixer.mix(t, tr * REF[0], tp * REF[1], ty * REF[2], v, mask)
    assert all(0.0 <= d <= 1.0 for d in duties)
    assert all(duties[i] == 0.0 for i in range(6) if (mask >> i) & 1)
    if mask == 0:
        got = _realised(duties, v)
        assert got[1] * tr >= -1e-9
        assert got[2] * tp >= -1e-9


@given(st.integers(0, 5), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
def test_one_failed_rotor_still_delivers_thrust_roll_pitch(
    failed: int, tr: float, tp: float
) -> None:
    mixer = Mixer(GEOM)
    mask = 1 << failed
    weight = P.mass_kg * GRAVITY_M_S2
    want = (weight, tr * REF[0], tp * REF[1], 0.0)
    duties = mixer.mix(*want, V_FULL, mask)
    assert duties[failed] == 0.0
    got = _realised(duties, V_FULL, mask)
    assert got[0] == pytest.approx(weight, rel=1e-6)
    assert got[1] == pytest.approx(want[1], abs=1e-6)
    assert got[2] == pytest.approx(want[2], abs=1e-6)


def test_failed_rotor_hover_needs_no_yaw_sacrifice() -> None:
    # rotor 1 out: rotors 2, 3, 5, 6 (spins +, -, -, +) carry the weight, torque-balanced
    mixer = Mixer(GEOM)
    weight = P.mass_kg * GRAVITY_M_S2
    got = _realised(mixer.mix(weight, 0.0, 0.0, 0.0, V_FULL, 0b000001), V_FULL, 0b000001)
    assert got == pytest.approx((weight, 0.0, 0.0, 0.0), abs=1e-6)
