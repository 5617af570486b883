"""Wind: the mean wind exactly, MIL-F-8785C Dryden scales, turbulence statistics and axes,
the exact discretisation's invariants, 1-cosine gusts, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.wind import (
    FT_M,
    Gust,
    WindModel,
    WindParams,
    dryden_scales,
    first_order_coeffs,
    second_order_coeffs,
)


def model(seed: int = 1, **kw: object) -> WindModel:
    return WindModel(WindParams(**kw), np.random.default_rng(seed))  # type: ignore[arg-type]


def test_without_turbulence_the_wind_is_the_constant_wind_exactly() -> None:
    # 5 m/s from the north: the air moves south, (-5, 0, 0); cos 0 = 1 and sin 0 = 0 exactly
    w = model(speed_m_s=5.0, from_direction_rad=0.0, down_m_s=0.5)
    for k in range(100):
        assert w.sample((0.0, 0.0, -20.0), (3.0, 1.0, 0.0), 4000 * k, 0.004) == (-5.0, 0.0, 0.5)
    # from the east (pi/2): towards the west, (-8 cos(pi/2), -8 sin(pi/2), 0) = (~0, -8, 0)
    e = model(speed_m_s=8.0, from_direction_rad=math.pi / 2).sample((0, 0, 0), (0, 0, 0), 0, 0.004)
    assert e == pytest.approx((0.0, -8.0, 0.0), abs=1e-12)


def test_dryden_scales_follow_mil_f_8785c_low_altitude() -> None:
    # h = 100 ft: k = 0.177 + 0.000823 x 100 = 0.2593; k^1.2 = 0.19793, k^0.4 = 0.58279
    # L_u = L_v = 100 / 0.19793 = 505.2 ft = 154.0 m; L_w = 100 ft = 30.48 m
    # sigma_w = 0.1 W20 = 0.8 m/s; sigma_u = sigma_v = 0.8 / 0.58279 = 1.3727 m/s
    l_u, l_v, l_w, s_uv, s_w = dryden_scales(100.0 * FT_M, 8.0)
    assert l_u == l_v == pytest.approx(154.0, abs=0.1)
    assert l_w == pytest.approx(30.48)
    assert s_w == pytest.approx(0.8)
    assert s_uv == pytest.approx(1.3727, abs=1e-3)
    # below 10 ft the model is held at 10 ft: k = 0.18523, L_u = 10 / 0.13221 = 75.64 ft
    assert dryden_scales(0.5, 8.0) == dryden_scales(10.0 * FT_M, 8.0)
    assert dryden_scales(0.5, 8.0)[0] == pytest.approx(75.64 * FT_M, abs=0.02)


def _autocorr(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float(np.mean(x[:-lag] * x[lag:]) / np.var(x))


def test_turbulence_sigma_and_correlation_match_the_spec_over_a_long_run() -> None:
    # wind 8 m/s from the east (air moving west), W20 = 8 m/s, vehicle at 2 m (held at
    # 10 ft) flying 12 m/s east: V = |v - w| = 20 m/s. L_u = L_v = 23.05 m, L_w = 3.048 m,
    # sigma_u = sigma_v = 0.8 / 0.18523^0.4 = 1.5704 m/s, sigma_w = 0.8 m/s.
    # tau = L / V: 1.153 s (u, v), 0.152 s (w). 4000 s at 50 Hz = 3500 tau_u.
    w = model(seed=3, speed_m_s=8.0, from_direction_rad=math.pi / 2, turbulence_w20_m_s=8.0)
    dt = 0.02
    n = 200_000
    xs = np.array([w.sample((0.0, 0.0, -2.0), (0.0, 12.0, 0.0), round(k * dt * 1e6), dt)
                   for k in range(n)])  # fmt: skip
    l_uv, _, l_w, s_uv, s_w = dryden_scales(2.0, 8.0)
    # along the wind (u) is the east axis, across (v) the north axis, w is down
    along, across, vert = xs[:, 1] + 8.0, xs[:, 0], xs[:, 2]
    assert np.std(along) == pytest.approx(s_uv, rel=0.15)
    assert np.std(across) == pytest.approx(s_uv, rel=0.15)
    assert np.std(vert) == pytest.approx(s_w, rel=0.15)
    assert abs(np.mean(along)) < 0.1 and abs(np.mean(vert)) < 0.05
    # one length scale of travel: u (first order) exp(-1) = 0.368; v, w (Dryden second
    # order) (1 - 1/2) exp(-1) = 0.184. The different shapes also check the axes.
    # (evaluated at the whole-sample lag: xi = lag dt V, e.g. w: 8 x 0.02 x 20 = 3.2 m)
    lag_uv = round(l_uv / 20.0 / dt)
    lag_w = round(l_w / 20.0 / dt)
    xi_uv, xi_w = lag_uv * dt * 20.0 / l_uv, lag_w * dt * 20.0 / l_w

    def dryden2(x: float) -> float:
        return (1.0 - 0.5 * x) * math.exp(-x)

    assert _autocorr(along, lag_uv) == pytest.approx(math.exp(-xi_uv), rel=0.15)
    assert _autocorr(across, lag_uv) == pytest.approx(dryden2(xi_uv), rel=0.15)
    assert _autocorr(vert, lag_w) == pytest.approx(dryden2(xi_w), rel=0.15)
    # the v/w autocorrelation crosses zero at two length scales
    assert abs(_autocorr(across, 2 * lag_uv)) < 0.05


@given(st.floats(0.01, 1000.0), st.floats(1e-4, 0.5))
def test_first_order_filter_keeps_unit_variance(tau_s: float, dt_s: float) -> None:
    phi, g = first_order_coeffs(tau_s, dt_s)
    assert phi * phi + g * g == pytest.approx(1.0, abs=1e-12)


@given(st.floats(0.05, 1000.0), st.floats(1e-4, 0.5))
def test_second_order_filter_keeps_its_stationary_covariance(tau_s: float, dt_s: float) -> None:
    """The unit-variance states (u1, u2), correlated 1/sqrt2, are a fixed point of the
    discrete recursion: A S A^T + L L^T = S; so is the output variance 1.5 + ... = 1."""
    phi, c, l11, l21, l22 = second_order_coeffs(tau_s, dt_s)
    a = np.array([[phi, 0.0], [phi * c, phi]])
    ll = np.array([[l11, 0.0], [l21, l22]])
    s = np.array([[1.0, math.sqrt(0.5)], [math.sqrt(0.5), 1.0]])
    assert np.allclose(a @ s @ a.T + ll @ ll.T, s, atol=1e-9)
    out = np.array([math.sqrt(1.5), 0.5 * (1.0 - math.sqrt(3.0))])
    assert out @ s @ out == pytest.approx(1.0)


def test_one_minus_cosine_gust_shape() -> None:
    # starts at 1 s, lasts 2 s, peaks at 6 m/s east at mid-duration (2 s):
    # 6/2 (1 - cos(2 pi 0.5/2)) = 3 at 1.5 s; 6 at 2 s; 3 at 2.5 s; 0 at 3 s and outside
    g = Gust(start_s=1.0, duration_s=2.0, peak_ned_m_s=(0.0, 6.0, 0.0))
    w = model(speed_m_s=2.0, from_direction_rad=math.pi, gusts=(g,))  # mean (2, 0, 0)
    at = {t: w.sample((0, 0, -10), (0, 0, 0), round(t * 1e6), 0.004) for t in
          (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5)}  # fmt: skip
    for t, east in ((0.5, 0.0), (1.0, 0.0), (1.5, 3.0), (2.0, 6.0), (2.5, 3.0), (3.0, 0.0),
                    (3.5, 0.0)):  # fmt: skip
        assert at[t] == pytest.approx((2.0, east, 0.0), abs=1e-9)


def test_same_seed_same_turbulence() -> None:
    def run(seed: int) -> list[tuple[float, float, float]]:
        w = model(seed=seed, speed_m_s=6.0, turbulence_w20_m_s=6.0)
        return [w.sample((0.0, 0.0, -15.0), (5.0, 0.0, 0.0), 4000 * k, 0.004) for k in range(500)]

    assert run(5) == run(5)
    assert run(5) != run(6)


def test_invalid_params_raise() -> None:
    with pytest.raises(ValueError, match="speed_m_s"):
        WindParams(speed_m_s=-1.0)
    with pytest.raises(ValueError, match="duration_s"):
        Gust(0.0, 0.0, (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="min_airspeed"):
        WindParams(min_airspeed_m_s=0.0)
