"""Time-parameterised references p_d(t) with analytic velocity and acceleration.

A trajectory is sampled on the sim clock (``sample(t_s) -> (pos, vel, acc)``, NED metres
about the trajectory's own origin, t in seconds from its start); the position controller
flies the position with the velocity and acceleration as feedforward, so a reference whose
derivatives are exact is tracked without the lag a differentiated position would add
(``Commander.follow_trajectory`` samples it every outer tick; after ``duration_s`` the last
point is held).

Pieces:

* the five trajectories of the thesis's chapter 4 (:data:`THESIS_CASES`), each with the
  per-axis amplitude its "% error" figures are relative to;
* :class:`TimedPolyline`: 4-D waypoints (position + arrival time), straight legs, a
  rest-to-rest speed profile per leg (trapezoidal or minimum-jerk) that reaches each
  waypoint exactly at its time;
* :class:`Shifted`: any trajectory anchored at a start position and start time;
* :class:`RunUp`: any trajectory preceded by a smooth run-up from rest, so that a
  reference that starts moving (the thesis's 5t) is joined at its own velocity.

Axis functions are plain-float closures (called at 50 Hz, no numpy).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final, Literal, Protocol

Vec3 = tuple[float, float, float]
Sample = tuple[Vec3, Vec3, Vec3]
AxisFn = Callable[[float], tuple[float, float, float]]
"""One axis: t_s -> (position m, velocity m/s, acceleration m/s^2)."""

_ZERO: Vec3 = (0.0, 0.0, 0.0)


class Trajectory(Protocol):
    """What ``Commander.follow_trajectory`` flies."""

    @property
    def duration_s(self) -> float: ...

    def sample(self, t_s: float) -> Sample: ...


# ---------------------------------------------------------------- analytic axis pieces


def constant(value_m: float = 0.0) -> AxisFn:
    """p = value."""
    return lambda t: (value_m, 0.0, 0.0)


def ramp(rate_m_s: float) -> AxisFn:
    """p = k t (the thesis's 5t)."""
    return lambda t: (rate_m_s * t, rate_m_s, 0.0)


def one_minus_cos(amplitude_m: float, omega_rad_s: float) -> AxisFn:
    """p = A (1 - cos wt): starts at rest at 0, swings to 2A."""
    a, w = amplitude_m, omega_rad_s

    def f(t: float) -> tuple[float, float, float]:
        c, s = math.cos(w * t), math.sin(w * t)
        return a * (1.0 - c), a * w * s, a * w * w * c

    return f


def sine(amplitude_m: float, omega_rad_s: float) -> AxisFn:
    """p = A sin wt."""
    a, w = amplitude_m, omega_rad_s

    def f(t: float) -> tuple[float, float, float]:
        c, s = math.cos(w * t), math.sin(w * t)
        return a * s, a * w * c, -a * w * w * s

    return f


def soft_climb(height_m: float, rate_1_s: float) -> AxisFn:
    """z = H (e^{-λt} - 1) in NED: a climb of H metres that slows exponentially."""
    h, lam = height_m, rate_1_s

    def f(t: float) -> tuple[float, float, float]:
        e = math.exp(-lam * t)
        return h * (e - 1.0), -h * lam * e, h * lam * lam * e

    return f


def expanding_one_minus_cos(r0_m: float, growth_m_s: float, omega_rad_s: float) -> AxisFn:
    """x = r(t)(1 - cos wt) with r = r0 + k t (product rule for the derivatives)."""
    r0, k, w = r0_m, growth_m_s, omega_rad_s

    def f(t: float) -> tuple[float, float, float]:
        r = r0 + k * t
        c, s = math.cos(w * t), math.sin(w * t)
        return r * (1.0 - c), k * (1.0 - c) + r * w * s, 2.0 * k * w * s + r * w * w * c

    return f


def expanding_sine(r0_m: float, growth_m_s: float, omega_rad_s: float) -> AxisFn:
    """y = r(t) sin wt with r = r0 + k t."""
    r0, k, w = r0_m, growth_m_s, omega_rad_s

    def f(t: float) -> tuple[float, float, float]:
        r = r0 + k * t
        c, s = math.cos(w * t), math.sin(w * t)
        return r * s, k * s + r * w * c, 2.0 * k * w * c - r * w * w * s

    return f


@dataclass(frozen=True, slots=True)
class AxisTrajectory:
    """Three independent axis functions (north, east, down) over ``[0, duration_s]``.

    ``sample`` evaluates the formulas at any t (the commander clamps t to the duration)."""

    north: AxisFn
    east: AxisFn
    down: AxisFn
    duration_s: float

    def sample(self, t_s: float) -> Sample:
        pn, vn, an = self.north(t_s)
        pe, ve, ae = self.east(t_s)
        pd, vd, ad = self.down(t_s)
        return (pn, pe, pd), (vn, ve, vd), (an, ae, ad)


# ---------------------------------------------------------------- the thesis's chapter 4

THESIS_OMEGA_RAD_S: Final = 0.9
THESIS_CLIMB_M: Final = 10.0
THESIS_CLIMB_RATE_1_S: Final = 0.1
THESIS_DURATION_S: Final = 30.0
"""The seed text has no figure axes; 30 s is three time constants of the 10 m climb (95 %
of it, "climbs until it reaches 10 m") and 4.3 periods of the 0.9 rad/s circles."""
HELIX_GROWTH_M_S: Final = 0.2
"""Case 4.5's printed formula repeats 4.4's although the text says the radius "expands
constantly": hexsitl uses r(t) = 3 + 0.2 t (3 m to 9 m over 30 s)."""


@dataclass(frozen=True, slots=True)
class ThesisCase:
    """One trajectory of chapter 4 and what the thesis reported for it."""

    case_id: str
    title: str
    formula: str
    trajectory: AxisTrajectory
    amplitude_m: Vec3
    """What "% error" is relative to, per axis (north, east, down): the 5 m / 3 m of the
    cosine and sine axes; for the ramps 5t the same 5 m (the thesis's coefficient: one
    second of travel), so all horizontal figures share a scale; 10 m (the climb) on z; for
    the expanding helix its initial 3 m radius (the strictest reading)."""
    thesis_result: str
    """The thesis's own words (THESIS_MODEL.md, chapter 4 table)."""
    thesis_error_pct: tuple[float | None, float | None, float | None]
    """The thesis's per-axis bound in % of amplitude (None: not stated)."""
    thesis_max_tilt_deg: float | None
    """The thesis's stated max |roll|, |pitch| (None: not stated)."""


def _climb() -> AxisFn:
    return soft_climb(THESIS_CLIMB_M, THESIS_CLIMB_RATE_1_S)


def thesis_cases(duration_s: float = THESIS_DURATION_S) -> tuple[ThesisCase, ...]:
    """The five cases of chapter 4, z in NED (negative = up), t in s."""
    w = THESIS_OMEGA_RAD_S
    z = "10(e^{-0.1t} - 1)"

    def traj(north: AxisFn, east: AxisFn) -> AxisTrajectory:
        return AxisTrajectory(north, east, _climb(), duration_s)

    return (
        ThesisCase(
            "4.1", "linear", f"x = 5t, y = 5t, z = {z}",
            traj(ramp(5.0), ramp(5.0)), (5.0, 5.0, THESIS_CLIMB_M),
            "error cancelled in the first seconds; max |roll|,|pitch| 25 deg",
            (None, None, None), 25.0,
        ),
        ThesisCase(
            "4.2", "cosine on x", f"x = 5(1 - cos 0.9t), y = 5t, z = {z}",
            traj(one_minus_cos(5.0, w), ramp(5.0)), (5.0, 5.0, THESIS_CLIMB_M),
            "x error <= 5 %; angles oscillate within +-20 deg",
            (5.0, None, None), 20.0,
        ),
        ThesisCase(
            "4.3", "sine on y", f"x = 5t, y = 5 sin 0.9t, z = {z}",
            traj(ramp(5.0), sine(5.0, w)), (5.0, 5.0, THESIS_CLIMB_M),
            "y error <= 5 %",
            (None, 5.0, None), None,
        ),
        ThesisCase(
            "4.4", "helix", f"x = 3(1 - cos 0.9t), y = 3 sin 0.9t, z = {z}",
            traj(one_minus_cos(3.0, w), sine(3.0, w)), (3.0, 3.0, THESIS_CLIMB_M),
            "x <= 5 %, y <= 10 %; settles within ~1 s",
            (5.0, 10.0, None), None,
        ),
        ThesisCase(
            "4.5", "expanding helix",
            f"x = r(1 - cos 0.9t), y = r sin 0.9t, r = 3 + 0.2t, z = {z}",
            traj(
                expanding_one_minus_cos(3.0, HELIX_GROWTH_M_S, w),
                expanding_sine(3.0, HELIX_GROWTH_M_S, w),
            ),
            (3.0, 3.0, THESIS_CLIMB_M),
            "x, y <= 5 %",
            (5.0, 5.0, None), None,
        ),
    )  # fmt: skip


THESIS_CASES: tuple[ThesisCase, ...] = thesis_cases()


def thesis_case(case_id: str, duration_s: float = THESIS_DURATION_S) -> ThesisCase:
    """Case ``"4.1"`` .. ``"4.5"`` (KeyError for another id)."""
    for c in thesis_cases(duration_s):
        if c.case_id == case_id:
            return c
    raise KeyError(case_id)


# ---------------------------------------------------------------- 4-D waypoints

Profile = Literal["trapezoid", "smooth"]


@dataclass(frozen=True, slots=True)
class TimedWaypoint:
    """A 4-D waypoint: where (NED m about the trajectory origin) and when (s from start)."""

    time_s: float
    pos_ned_m: Vec3


def _trapezoid_cruise(dist_m: float, time_s: float, acc_m_s2: float) -> float:
    """Cruise speed of a rest-to-rest trapezoid covering ``dist_m`` in ``time_s``.

    d = v (T - v / a)  =>  v = (a T - sqrt(a² T² - 4 a d)) / 2 (the smaller root, so that
    the ramps v / a fit in T / 2); needs a T² >= 4 d."""
    disc = acc_m_s2 * acc_m_s2 * time_s * time_s - 4.0 * acc_m_s2 * dist_m
    return 0.5 * (acc_m_s2 * time_s - math.sqrt(max(disc, 0.0)))


class TimedPolyline:
    """Straight legs between 4-D waypoints, stopping at each at exactly its time.

    Each leg is rest to rest: a straight line can only be held through a corner by
    stopping at it. ``"trapezoid"``: accelerate at ``acc_m_s2``, cruise, brake (a leg that
    would need more than ``acc_m_s2`` raises ValueError naming it); ``"smooth"``: the
    minimum-jerk profile s(u) = 10u³ - 15u⁴ + 6u⁵ (continuous acceleration, peak speed
    1.875 d/T, peak acceleration 5.77 d/T²). Before the first time the first point is
    held, after the last time the last one. The first waypoint's time is t = 0 of the
    trajectory only if it is 0: times are absolute on the trajectory's clock.
    """

    __slots__ = ("_legs", "_profile", "_times", "acc_m_s2", "waypoints")

    def __init__(
        self,
        waypoints: Sequence[TimedWaypoint],
        profile: Profile = "trapezoid",
        acc_m_s2: float = 2.0,
    ) -> None:
        if len(waypoints) < 1:
            raise ValueError("TimedPolyline needs at least one waypoint")
        if profile not in ("trapezoid", "smooth"):
            raise ValueError(f"unknown speed profile {profile!r}")
        if not (math.isfinite(acc_m_s2) and acc_m_s2 > 0.0):
            raise ValueError(f"acc_m_s2 must be > 0, got {acc_m_s2!r}")
        self.waypoints = tuple(waypoints)
        self._profile = profile
        self.acc_m_s2 = acc_m_s2
        legs: list[tuple[float, float, Vec3, Vec3, float, float]] = []
        for i, (a, b) in enumerate(zip(self.waypoints, self.waypoints[1:], strict=False)):
            dt = b.time_s - a.time_s
            if not dt > 0.0:
                raise ValueError(f"waypoint {i + 1}: time {b.time_s} s is not after {a.time_s} s")
            d = math.dist(a.pos_ned_m, b.pos_ned_m)
            (an, ae, ad), (bn, be, bd) = a.pos_ned_m, b.pos_ned_m
            unit: Vec3 = _ZERO if d == 0.0 else ((bn - an) / d, (be - ae) / d, (bd - ad) / d)
            cruise = 0.0
            if profile == "trapezoid" and d > 0.0:
                need = 4.0 * d / (dt * dt)
                if need > acc_m_s2 * (1.0 + 1e-9):
                    raise ValueError(
                        f"leg {i} -> {i + 1}: {d:.1f} m in {dt:.1f} s needs "
                        f"{need:.2f} m/s^2 > {acc_m_s2:.2f}"
                    )
                cruise = _trapezoid_cruise(d, dt, acc_m_s2)
            legs.append((a.time_s, dt, a.pos_ned_m, unit, d, cruise))
        self._legs = tuple(legs)
        self._times = tuple(leg[0] for leg in legs)

    @property
    def duration_s(self) -> float:
        return self.waypoints[-1].time_s

    def _along(self, u_s: float, dt: float, d: float, cruise: float) -> tuple[float, float, float]:
        """Distance, speed, acceleration along a leg, ``u_s`` seconds into it."""
        if d == 0.0:
            return 0.0, 0.0, 0.0
        if self._profile == "smooth":
            u = u_s / dt
            u2 = u * u
            s = d * u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
            v = d / dt * 30.0 * u2 * (1.0 - u) ** 2
            a = d / (dt * dt) * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
            return s, v, a
        acc = self.acc_m_s2
        t_ramp = cruise / acc
        if u_s < t_ramp:
            return 0.5 * acc * u_s * u_s, acc * u_s, acc
        rest = dt - u_s
        if rest < t_ramp:
            return d - 0.5 * acc * rest * rest, acc * rest, -acc
        return 0.5 * acc * t_ramp * t_ramp + cruise * (u_s - t_ramp), cruise, 0.0

    def sample(self, t_s: float) -> Sample:
        first, last = self.waypoints[0], self.waypoints[-1]
        if not self._legs or t_s <= first.time_s:
            return first.pos_ned_m, _ZERO, _ZERO
        if t_s >= last.time_s:
            return last.pos_ned_m, _ZERO, _ZERO
        i = _leg_index(self._times, t_s)
        t0, dt, p0, e, d, cruise = self._legs[i]
        s, v, a = self._along(t_s - t0, dt, d, cruise)
        return (
            (p0[0] + s * e[0], p0[1] + s * e[1], p0[2] + s * e[2]),
            (v * e[0], v * e[1], v * e[2]),
            (a * e[0], a * e[1], a * e[2]),
        )


def _leg_index(starts: tuple[float, ...], t_s: float) -> int:
    """Index of the last leg starting at or before ``t_s`` (bisection)."""
    lo, hi = 0, len(starts) - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if starts[mid] <= t_s:
            lo = mid
        else:
            hi = mid - 1
    return lo


# ---------------------------------------------------------------- anchoring


@dataclass(frozen=True, slots=True)
class Shifted:
    """``inner`` anchored at ``origin_ned_m`` and started ``start_s`` seconds late.

    Before ``start_s`` the inner trajectory's first point is held (at rest); the duration
    counts from the outer clock's zero, so ``start_s + inner.duration_s``."""

    inner: Trajectory
    origin_ned_m: Vec3 = _ZERO
    start_s: float = 0.0

    @property
    def duration_s(self) -> float:
        return self.start_s + self.inner.duration_s

    def sample(self, t_s: float) -> Sample:
        o = self.origin_ned_m
        u = t_s - self.start_s
        p, v, a = self.inner.sample(max(u, 0.0))
        if u < 0.0:
            v = a = _ZERO
        return (o[0] + p[0], o[1] + p[1], o[2] + p[2]), v, a


def anchored_at(inner: Trajectory, start_ned_m: Vec3, start_s: float = 0.0) -> Shifted:
    """``inner`` moved so that its first point is ``start_ned_m`` (e.g. the hover point)."""
    p0 = inner.sample(0.0)[0]
    origin = (start_ned_m[0] - p0[0], start_ned_m[1] - p0[1], start_ned_m[2] - p0[2])
    return Shifted(inner, origin, start_s)


# ---------------------------------------------------------------- run-up from rest


class RunUp:
    """``inner`` preceded by ``run_up_s`` seconds that bring a vehicle at rest onto it.

    The run-up leaves its start point at rest (v = a = 0) and arrives at inner's t = 0
    with inner's position, velocity and acceleration. Of all such curves it is the one of
    least integrated squared jerk when the start point is left free: the optimality
    condition at a free end makes the fifth derivative vanish, so the quintic is a quartic
    in position, i.e. per axis a cubic Hermite velocity (s = t / T in [0, 1])

        v(s) = v0 (3s² - 2s³) + T a0 (s³ - s²),  a(s) = v0 (6s - 6s²) / T + a0 (3s² - 2s),

    and the start point is p0 - T (v0 / 2 - T a0 / 12) (the integral of v). Peak run-up
    acceleration per axis: 1.5 v0 / T from speed, up to |a0| at the end. Time here runs
    from the run-up's start: inner's t is ``t - run_up_s``; the duration includes both.
    """

    __slots__ = ("_a0", "_p_start", "_v0", "inner", "run_up_s")

    def __init__(self, inner: Trajectory, run_up_s: float) -> None:
        if not (math.isfinite(run_up_s) and run_up_s > 0.0):
            raise ValueError(f"run_up_s must be > 0, got {run_up_s!r}")
        self.inner = inner
        self.run_up_s = run_up_s
        p0, v0, a0 = inner.sample(0.0)
        t = run_up_s
        self._v0 = v0
        self._a0 = a0
        self._p_start: Vec3 = (
            p0[0] - t * (0.5 * v0[0] - t * a0[0] / 12.0),
            p0[1] - t * (0.5 * v0[1] - t * a0[1] / 12.0),
            p0[2] - t * (0.5 * v0[2] - t * a0[2] / 12.0),
        )

    @property
    def duration_s(self) -> float:
        return self.run_up_s + self.inner.duration_s

    @property
    def start_ned_m(self) -> Vec3:
        """Where the run-up starts, in inner's coordinates."""
        return self._p_start

    def sample(self, t_s: float) -> Sample:
        big_t = self.run_up_s
        if t_s >= big_t:
            return self.inner.sample(t_s - big_t)
        u = max(t_s, 0.0) / big_t
        u2 = u * u
        u3 = u2 * u
        u4 = u3 * u
        # Hermite basis for v (h01, h11), their integrals (i01, i11) and slopes (d01, d11)
        h01, h11 = 3.0 * u2 - 2.0 * u3, u3 - u2
        i01, i11 = u3 - 0.5 * u4, 0.25 * u4 - u3 / 3.0
        d01, d11 = (6.0 * u - 6.0 * u2) / big_t, 3.0 * u2 - 2.0 * u
        ps, v0, a0 = self._p_start, self._v0, self._a0
        tv = big_t * big_t
        return (
            (
                ps[0] + big_t * v0[0] * i01 + tv * a0[0] * i11,
                ps[1] + big_t * v0[1] * i01 + tv * a0[1] * i11,
                ps[2] + big_t * v0[2] * i01 + tv * a0[2] * i11,
            ),
            (
                v0[0] * h01 + big_t * a0[0] * h11,
                v0[1] * h01 + big_t * a0[1] * h11,
                v0[2] * h01 + big_t * a0[2] * h11,
            ),
            (
                v0[0] * d01 + a0[0] * d11,
                v0[1] * d01 + a0[1] * d11,
                v0[2] * d01 + a0[2] * d11,
            ),
        )
