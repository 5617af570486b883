"""Wind: a constant mean wind, Dryden turbulence (MIL-F-8785C, low altitude) and 1-cosine gusts.

The mean wind is given as a speed and the direction it blows *from* (meteorological, 0 = from
north). Turbulence follows the MIL-F-8785C low-altitude Dryden model (h < 1000 ft), with the
turbulence axes aligned with the mean wind (u along it, v across it, w vertical):

    L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2          (h, L in feet)
    sigma_w = 0.1 W20,  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4

W20 is the wind speed at 20 ft (6.1 m): 15 kt light, 30 kt moderate, 45 kt severe. Time
scales follow Taylor's frozen-turbulence hypothesis, tau = L / V with V the speed of the
vehicle through the air (floored, so a hovering vehicle still sees turbulence change).

The shaping filters are discretised exactly, not by forward Euler: u is a first-order
Gauss–Markov process (autocorrelation sigma^2 exp(-xi/L)), v and w are the second-order
Dryden process (autocorrelation sigma^2 (1 - xi/(2L)) exp(-xi/L)) written in states of unit
stationary variance, so a change of tau or sigma (climbing, speeding up) never makes the
state's variance jump. Coefficients are recomputed only when a time constant or dt moved by
more than 1 %, which keeps a sample at a few microseconds. Normals come from the Generator
passed in, 1024 at a time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

Vec3 = tuple[float, float, float]

FT_M: Final = 0.3048
KNOT_M_S: Final = 0.514444
W20_LIGHT_M_S: Final = 15.0 * KNOT_M_S
"""MIL-F-8785C wind speed at 20 ft for light turbulence (15 kt = 7.7 m/s)."""
W20_MODERATE_M_S: Final = 30.0 * KNOT_M_S
W20_SEVERE_M_S: Final = 45.0 * KNOT_M_S
_H_MIN_FT: Final = 10.0
"""Below 10 ft the model's L_w = h collapses; MATLAB's Dryden blocks hold it at 10 ft too."""
_H_MAX_FT: Final = 1000.0
"""Top of the low-altitude model (above it MIL-F-8785C switches to the medium/high model)."""
_RECOMPUTE_REL: Final = 0.01


@dataclass(frozen=True, slots=True)
class Gust:
    """A discrete 1-cosine gust: v(t) = A/2 (1 - cos(2 pi (t - t0) / T)) for t0 <= t <= t0 + T.

    It rises smoothly from zero to the peak ``peak_ned_m_s`` at mid-duration and returns to
    zero (the shape of the certification "1-cos" gust), added to the mean wind."""

    start_s: float
    duration_s: float
    peak_ned_m_s: Vec3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"Gust.duration_s must be > 0, got {self.duration_s!r}")
        if not math.isfinite(self.start_s):
            raise ValueError("Gust.start_s must be finite")


@dataclass(frozen=True, slots=True)
class WindParams:
    """Wind of one scenario (SI units)."""

    speed_m_s: float = 0.0
    """Mean horizontal wind speed."""
    from_direction_rad: float = 0.0
    """Direction the wind blows from, clockwise from north (pi/2: from the east)."""
    down_m_s: float = 0.0
    """Mean vertical wind, NED (positive down)."""
    turbulence_w20_m_s: float = 0.0
    """MIL-F-8785C wind speed at 20 ft setting the turbulence intensity; 0 turns it off
    (W20_LIGHT_M_S / W20_MODERATE_M_S / W20_SEVERE_M_S are the spec's levels)."""
    min_airspeed_m_s: float = 1.0
    """Floor of V in tau = L / V (Taylor's hypothesis has no meaning at V = 0)."""
    gusts: tuple[Gust, ...] = ()

    def __post_init__(self) -> None:
        for name in ("speed_m_s", "turbulence_w20_m_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"WindParams.{name} must be >= 0, got {v!r}")
        if not (math.isfinite(self.min_airspeed_m_s) and self.min_airspeed_m_s > 0.0):
            raise ValueError("WindParams.min_airspeed_m_s must be > 0")
        for name in ("from_direction_rad", "down_m_s"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"WindParams.{name} must be finite")

    @property
    def mean_ned_m_s(self) -> Vec3:
        """The mean wind as a NED velocity (the air moves *towards* from_direction + pi)."""
        s = self.speed_m_s
        return (
            -s * math.cos(self.from_direction_rad),
            -s * math.sin(self.from_direction_rad),
            self.down_m_s,
        )


def dryden_scales(alt_agl_m: float, w20_m_s: float) -> tuple[float, float, float, float, float]:
    """MIL-F-8785C low-altitude (L_u, L_v, L_w in m, sigma_uv, sigma_w in m/s) at a height
    above ground (held within 10..1000 ft)."""
    h_ft = min(max(alt_agl_m / FT_M, _H_MIN_FT), _H_MAX_FT)
    k = 0.177 + 0.000823 * h_ft
    l_uv_m = h_ft / k**1.2 * FT_M
    sigma_w = 0.1 * w20_m_s
    return l_uv_m, l_uv_m, h_ft * FT_M, sigma_w / k**0.4, sigma_w


def _int_tk_exp(k: int, b: float, h: float) -> float:
    """Integral of t^k exp(-b t) over [0, h], accurate also when b h is tiny."""
    x = b * h
    if x < 0.1:  # series h^(k+1) sum (-x)^n / (n! (n+k+1)): 10 terms reach 1e-17
        s, term = 0.0, 1.0
        for n in range(10):
            s += term / (n + k + 1)
            term *= -x / (n + 1)
        return h ** (k + 1) * s
    e = math.exp(-x)
    if k == 0:
        return (1.0 - e) / b
    if k == 1:
        return (1.0 - e * (1.0 + x)) / (b * b)
    return (2.0 - e * (x * x + 2.0 * x + 2.0)) / (b * b * b)


def first_order_coeffs(tau_s: float, dt_s: float) -> tuple[float, float]:
    """(phi, g): u <- phi u + g n keeps unit variance with autocorrelation exp(-t/tau)."""
    phi = math.exp(-dt_s / tau_s)
    return phi, math.sqrt(max(0.0, 1.0 - phi * phi))


def second_order_coeffs(tau_s: float, dt_s: float) -> tuple[float, float, float, float, float]:
    """Exact discretisation of the Dryden v/w filter in unit-variance states.

    The filter (1 + sqrt3 tau s) / (1 + tau s)^2 is the sum of x1 = n/(s + a) and
    x2 = n/(s + a)^2 (a = 1/tau); scaled to unit variance (u1, u2 correlated 1/sqrt2) the
    output is sqrt(3/2) u1 + (1 - sqrt3)/2 u2. Over dt: u1 <- phi u1 + l11 n1,
    u2 <- phi (c u1 + u2) + l21 n1 + l22 n2 with c = sqrt2 a dt and L the Cholesky factor
    of the discrete noise covariance. Returns (phi, c, l11, l21, l22)."""
    a = 1.0 / tau_s
    phi = math.exp(-a * dt_s)
    b = 2.0 * a
    q11 = 2.0 * a * _int_tk_exp(0, b, dt_s)
    q12 = math.sqrt(8.0) * a * a * _int_tk_exp(1, b, dt_s)
    q22 = 4.0 * a * a * a * _int_tk_exp(2, b, dt_s)
    l11 = math.sqrt(q11)
    l21 = q12 / l11
    l22 = math.sqrt(max(0.0, q22 - l21 * l21))
    return phi, math.sqrt(2.0) * a * dt_s, l11, l21, l22


_C_U1: Final = math.sqrt(1.5)
_C_U2: Final = 0.5 * (1.0 - math.sqrt(3.0))


class WindModel:
    """Wind felt at the vehicle: mean + turbulence + gusts, one ``sample`` per plant step."""

    __slots__ = (
        "_buf",
        "_coef",
        "_cos",
        "_g0",
        "_gusts",
        "_i",
        "_key",
        "_mean",
        "_rng",
        "_scale_key",
        "_scales",
        "_sin",
        "_v_min",
        "_x",
        "params",
    )

    def __init__(self, params: WindParams, rng: np.random.Generator) -> None:
        self.params = params
        self._rng = rng
        self._mean = params.mean_ned_m_s
        self._v_min = params.min_airspeed_m_s
        # turbulence axes: u along the air's motion (towards), v to its right, w down
        to = params.from_direction_rad + math.pi
        self._cos, self._sin = math.cos(to), math.sin(to)
        self._buf: list[float] = []
        self._i = 0
        self._gusts = tuple(sorted(params.gusts, key=lambda g: g.start_s))
        self._g0 = 0
        """Index of the first gust that has not ended (time runs forward; reset if not)."""
        # states: u, v1, v2, w1, w2 drawn from their stationary distribution at first use
        self._x: list[float] | None = None
        self._key = (0.0, 0.0, 0.0, 0.0)  # (tau_u, tau_v, tau_w, dt) the coefficients are for
        self._coef: tuple[float, ...] = ()
        self._scale_key = math.nan
        self._scales = (0.0, 0.0, 0.0, 0.0, 0.0)

    def _normals(self, n: int) -> list[float]:
        i = self._i
        j = i + n
        if j > len(self._buf):
            self._buf = self._rng.standard_normal(1024).tolist()
            i, j = 0, n
        self._i = j
        return self._buf[i:j]

    def sample(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3, t_us: int, dt_s: float) -> Vec3:
        """Wind velocity (NED, m/s) at the vehicle at time ``t_us``, advancing the turbulence
        filters by ``dt_s``. ``vel_ned_m_s`` is the vehicle's ground velocity; its speed
        relative to the mean wind sets the turbulence time scales."""
        p = self.params
        wn, we, wd = self._mean
        if p.turbulence_w20_m_s > 0.0:
            tn, te, td = self._turbulence(pos_ned_m, vel_ned_m_s, dt_s)
            wn += tn
            we += te
            wd += td
        if p.gusts:
            t = t_us * 1e-6
            gusts = self._gusts
            i = self._g0
            if i > 0 and t < gusts[i - 1].start_s + gusts[i - 1].duration_s:
                i = self._g0 = 0  # time went back: rescan
            while i < len(gusts) and t > gusts[i].start_s + gusts[i].duration_s:
                i += 1
            self._g0 = i
            for k in range(i, len(gusts)):
                g = gusts[k]
                x = t - g.start_s
                if x < 0.0:
                    break
                if x <= g.duration_s:
                    f = 0.5 * (1.0 - math.cos(2.0 * math.pi * x / g.duration_s))
                    a = g.peak_ned_m_s
                    wn += f * a[0]
                    we += f * a[1]
                    wd += f * a[2]
        return wn, we, wd

    def _turbulence(self, pos: Vec3, vel: Vec3, dt_s: float) -> Vec3:
        alt_m = -pos[2]
        if not abs(alt_m - self._scale_key) <= 0.05:  # L, sigma barely change in 5 cm (nan: first)
            self._scale_key = alt_m
            self._scales = dryden_scales(alt_m, self.params.turbulence_w20_m_s)
        l_u, l_v, l_w, s_uv, s_w = self._scales
        m = self._mean
        ax, ay, az = vel[0] - m[0], vel[1] - m[1], vel[2] - m[2]
        v = math.sqrt(ax * ax + ay * ay + az * az)
        v = max(v, self._v_min)
        tu, tv, tw = l_u / v, l_v / v, l_w / v
        k = self._key
        if (
            abs(tu - k[0]) > _RECOMPUTE_REL * k[0]
            or abs(tw - k[2]) > _RECOMPUTE_REL * k[2]
            or abs(tv - k[1]) > _RECOMPUTE_REL * k[1]
            or abs(dt_s - k[3]) > _RECOMPUTE_REL * k[3]
        ):
            self._key = (tu, tv, tw, dt_s)
            self._coef = (
                *first_order_coeffs(tu, dt_s),
                *second_order_coeffs(tv, dt_s),
                *second_order_coeffs(tw, dt_s),
            )
        x = self._x
        if x is None:  # stationary start: u1, u2 correlated 1/sqrt2
            z = self._normals(5)
            r = math.sqrt(0.5)
            x = self._x = [z[0], z[1], r * z[1] + r * z[2], z[3], r * z[3] + r * z[4]]
        pu, gu, pv, cv, a1, b1, b2, pw, cw, d1, e1, e2 = self._coef
        i = self._i  # self._normals(5) inlined (this runs at the plant rate)
        buf = self._buf
        if i + 5 > len(buf):
            buf = self._buf = self._rng.standard_normal(1024).tolist()
            i = 0
        self._i = i + 5
        n0, n1, n2, n3, n4 = buf[i : i + 5]
        u = pu * x[0] + gu * n0
        v1 = x[1]
        v2 = pv * (cv * v1 + x[2]) + b1 * n1 + b2 * n2
        v1 = pv * v1 + a1 * n1
        w1 = x[3]
        w2 = pw * (cw * w1 + x[4]) + e1 * n3 + e2 * n4
        w1 = pw * w1 + d1 * n3
        x[0], x[1], x[2], x[3], x[4] = u, v1, v2, w1, w2
        tu_m = s_uv * u
        tv_m = s_uv * (_C_U1 * v1 + _C_U2 * v2)
        c, s = self._cos, self._sin
        return c * tu_m - s * tv_m, s * tu_m + c * tv_m, s_w * (_C_U1 * w1 + _C_U2 * w2)


GUST_DURATION_S: Final = 4.0
"""Length of a scenario's random gusts (a 1-cos gust of a few seconds, as in the
certification gust shapes for slow vehicles)."""
_GUST_HORIZON_S: Final = 4 * 3600.0
_MAX_GUSTS: Final = 10_000


def scenario_wind_params(
    speed_m_s: float,
    from_deg: float,
    w20_m_s: float,
    gust_m_s: float,
    gust_interval_s: float,
    rng: np.random.Generator,
) -> WindParams:
    """WindParams of a scenario's ``[wind]`` table (sim.world.Wind's fields).

    Gusts: start times a Poisson process of mean interval ``gust_interval_s`` (drawn from
    ``rng`` over four hours of sim time), each GUST_DURATION_S long with the peak
    ``gust_m_s`` along the mean wind (from ``from_deg`` when the mean wind is calm)."""
    gusts: list[Gust] = []
    if gust_m_s > 0.0 and gust_interval_s > 0.0:
        to = math.radians(from_deg) + math.pi
        peak = (gust_m_s * math.cos(to), gust_m_s * math.sin(to), 0.0)
        t = 0.0
        while len(gusts) < _MAX_GUSTS:
            t += float(rng.exponential(gust_interval_s))
            if t > _GUST_HORIZON_S:
                break
            gusts.append(Gust(start_s=t, duration_s=GUST_DURATION_S, peak_ned_m_s=peak))
    return WindParams(
        speed_m_s=speed_m_s,
        from_direction_rad=math.radians(from_deg),
        turbulence_w20_m_s=w20_m_s,
        gusts=tuple(gusts),
    )
