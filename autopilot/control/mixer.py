"""The hexacopter mixer: (collective thrust, Mp, Mq, Mr) -> Ω_i² -> ESC duty, the inverse of
eq. 2.36, with saturation priorities and motor-failure masks.

Convention (THESIS_MODEL.md, body FRD, l = arm length): rotor i sits at (x_i, y_i)
  1 (+l√3/2, +l/2) spin −1   2 (0, +l) +1   3 (−l√3/2, +l/2) −1
  4 (−l√3/2, −l/2) +1        5 (0, −l) −1   6 (+l√3/2, −l/2) +1
so rotor 2 is on the right (+y). Fw = kT ΣΩ², Mp = Σ −y_i kT Ω_i², Mq = Σ x_i kT Ω_i²,
Mr = kQ Σ spin_i Ω_i². The geometry is the airframe the autopilot is *configured* with
(PX4's CA_ROTOR* params, ``autopilot.control.airframe_params``), never read from the plant.

Allocation works in u_i = Ω_i² / Ω_avail², where Ω_avail is the fastest a rotor can turn at
the measured battery voltage (full duty), so saturation is judged against what the motors
can really do as the battery sags. Priorities when a demand is out of reach: yaw is reduced
first, then the collective is shifted, and only then roll/pitch are scaled down. With motors
failed the thrust/roll/pitch part is the minimum-norm solution over the remaining rotors and
yaw gets whatever authority is left, so a five-rotor vehicle keeps its attitude and gives up
heading hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

Duties6 = tuple[float, float, float, float, float, float]
_SQRT3_2: Final = math.sqrt(3.0) / 2.0
N_ROTORS: Final = 6
ALL_MASKS: Final = 1 << N_ROTORS


@dataclass(frozen=True, slots=True)
class MixerGeometry:
    """Rotor layout and propulsion constants of the configured airframe (SI units), as the
    CA_* parameters give them (``autopilot.control.airframe_params.geometry_from_store``).

    Per rotor: position, signed moment coefficient km = ±kQ/kT (+: CCW, yaws the body +z) and
    CT, its thrust at Ω = ``max_rotor_rad_s``. The steady-state motor model (one for all six
    ESCs) loads the motor with the mean rotor's kQ."""

    rotor_x_m: tuple[float, ...]
    rotor_y_m: tuple[float, ...]
    rotor_km: tuple[float, ...]
    rotor_ct_n: tuple[float, ...]
    max_rotor_rad_s: float
    motor_resistance_ohm: float
    motor_kv_v_s: float
    motor_kt_nm_a: float
    nominal_voltage_v: float = 16.8

    def __post_init__(self) -> None:
        for name in ("rotor_x_m", "rotor_y_m", "rotor_km", "rotor_ct_n"):
            if len(getattr(self, name)) != N_ROTORS:
                raise ValueError(f"MixerGeometry.{name} needs {N_ROTORS} values")
        if not all(ct > 0.0 for ct in self.rotor_ct_n):
            raise ValueError("MixerGeometry.rotor_ct_n must be > 0")

    @classmethod
    def hexacopter(
        cls,
        arm_length_m: float,
        kt_n_s2: float,
        kq_nm_s2: float,
        max_rotor_rad_s: float,
        motor_resistance_ohm: float,
        motor_kv_v_s: float,
        motor_kt_nm_a: float,
        nominal_voltage_v: float = 16.8,
    ) -> MixerGeometry:
        """The thesis's hexacopter layout (table above) for an arm length ``l``."""
        a = arm_length_m
        s = a * _SQRT3_2
        km = kq_nm_s2 / kt_n_s2
        ct = kt_n_s2 * max_rotor_rad_s**2
        return cls(
            rotor_x_m=(s, 0.0, -s, -s, 0.0, s),
            rotor_y_m=(a / 2.0, a, a / 2.0, -a / 2.0, -a, -a / 2.0),
            rotor_km=tuple(sp * km for sp in (-1.0, 1.0, -1.0, 1.0, -1.0, 1.0)),
            rotor_ct_n=(ct,) * N_ROTORS,
            max_rotor_rad_s=max_rotor_rad_s,
            motor_resistance_ohm=motor_resistance_ohm,
            motor_kv_v_s=motor_kv_v_s,
            motor_kt_nm_a=motor_kt_nm_a,
            nominal_voltage_v=nominal_voltage_v,
        )

    # --- derived quantities -------------------------------------------------------------
    @property
    def spin(self) -> tuple[float, ...]:
        """+1 for a CCW rotor (km > 0), -1 for CW."""
        return tuple(1.0 if km > 0.0 else -1.0 for km in self.rotor_km)

    @property
    def rotor_kt_n_s2(self) -> tuple[float, ...]:
        """kT_i = CT_i / Ωmax² (N per (rad/s)²)."""
        w2 = self.max_rotor_rad_s**2
        return tuple(ct / w2 for ct in self.rotor_ct_n)

    @property
    def kt_n_s2(self) -> float:
        """The mean rotor's thrust coefficient kT."""
        return sum(self.rotor_kt_n_s2) / N_ROTORS

    @property
    def kq_nm_s2(self) -> float:
        """The mean rotor's torque coefficient kQ = |km| kT (the motor model's load)."""
        return (
            sum(abs(km) * kt for km, kt in zip(self.rotor_km, self.rotor_kt_n_s2, strict=True))
            / N_ROTORS
        )

    @property
    def rotor_thrust_max_n(self) -> float:
        """The mean rotor's thrust at full command."""
        return sum(self.rotor_ct_n) / N_ROTORS

    @property
    def thrust_max_n(self) -> float:
        """Collective thrust with every rotor at max speed: normalised thrust 1."""
        return sum(self.rotor_ct_n)

    @property
    def torque_ref_nm(self) -> tuple[float, float, float]:
        """Moments that normalised torque 1 stands for: one half of the rotors (by the sign
        of their lever arm) at full thrust, the other half stopped."""
        ct = self.rotor_ct_n
        roll = sum(abs(y) * t for y, t in zip(self.rotor_y_m, ct, strict=True)) / 2.0
        pitch = sum(abs(x) * t for x, t in zip(self.rotor_x_m, ct, strict=True)) / 2.0
        yaw = sum(abs(km) * t for km, t in zip(self.rotor_km, ct, strict=True)) / 2.0
        return (roll, pitch, yaw)

    def effectiveness(self) -> np.ndarray:
        """Eq. 2.36 per rotor as a 4×6 matrix B: (Fw, Mp, Mq, Mr) = B Ω²."""
        kt = self.rotor_kt_n_s2
        return np.array(
            [
                list(kt),
                [-y * k for y, k in zip(self.rotor_y_m, kt, strict=True)],
                [x * k for x, k in zip(self.rotor_x_m, kt, strict=True)],
                [m * k for m, k in zip(self.rotor_km, kt, strict=True)],
            ]
        )

    def forward(self, omega_sq: tuple[float, ...]) -> tuple[float, float, float, float]:
        """Eq. 2.36: (Fw N, Mp, Mq, Mr N·m) produced by rotor speeds squared."""
        fw, mp, mq, mr = (float(v) for v in self.effectiveness() @ np.asarray(omega_sq))
        return (fw, mp, mq, mr)

    def omega_at_full_duty(self, battery_voltage_v: float) -> float:
        """Steady rotor speed at duty 1: a Ω² + Kv Ω = V with a = R kQ / Kt."""
        a = self.motor_resistance_ohm * self.kq_nm_s2 / self.motor_kt_nm_a
        kv = self.motor_kv_v_s
        v = max(battery_voltage_v, 0.0)
        return (-kv + math.sqrt(kv * kv + 4.0 * a * v)) / (2.0 * a)

    def duty_for_omega(self, omega_rad_s: float, battery_voltage_v: float) -> float:
        """Motor steady state d = (R kQ Ω²/Kt + Kv Ω) / V (not clamped)."""
        a = self.motor_resistance_ohm * self.kq_nm_s2 / self.motor_kt_nm_a
        return (a * omega_rad_s * omega_rad_s + self.motor_kv_v_s * omega_rad_s) / battery_voltage_v


_Row = tuple[float, float, float, float]


def _allocation_rows(geom: MixerGeometry, mask: int) -> tuple[tuple[_Row, ...], _Row]:
    """Per-rotor allocation coefficients for one failure mask (computed once, cached).

    Returns rows (aT, ap, aq, ay) giving Ω_i² = aT T + ap Mp + aq Mq + ay Mr_residual, and
    the yaw moment that the thrust/roll/pitch part produces per unit (T, Mp, Mq) as
    (yT, yp, yq, 0). aT/ap/aq are the minimum-norm inverse of the (T, Mp, Mq) rows over the
    live rotors; ay is the pure-yaw column of the full 4-row pseudo-inverse.
    """
    b = geom.effectiveness()
    live = [i for i in range(N_ROTORS) if not (mask >> i) & 1]
    rows = [(0.0, 0.0, 0.0, 0.0)] * N_ROTORS
    if not live:
        return tuple(rows), (0.0, 0.0, 0.0, 0.0)
    bl = b[:, live]
    p3 = np.linalg.pinv(bl[:3, :])  # n×3
    p4 = np.linalg.pinv(bl)  # n×4
    yaw0 = bl[3, :] @ p3  # yaw produced per unit T, Mp, Mq
    for k, i in enumerate(live):
        rows[i] = (float(p3[k, 0]), float(p3[k, 1]), float(p3[k, 2]), float(p4[k, 3]))
    return tuple(rows), (float(yaw0[0]), float(yaw0[1]), float(yaw0[2]), 0.0)


class Mixer:
    """Allocates wanted thrust and moments to six duty cycles.

    After each call, ``rp_scale`` (1: roll/pitch delivered in full), ``yaw_scale`` and
    ``thrust_shift`` (collective change, N) tell the rate loop whether to hold its
    integrators.
    """

    __slots__ = (
        "_a_motor",
        "_cache",
        "_flat",
        "_kv",
        "_wmax2",
        "geometry",
        "rp_scale",
        "thrust_shift",
        "yaw_scale",
    )

    def __init__(self, geometry: MixerGeometry) -> None:
        self.geometry = geometry
        self._a_motor = geometry.motor_resistance_ohm * geometry.kq_nm_s2 / geometry.motor_kt_nm_a
        self._kv = geometry.motor_kv_v_s
        self._wmax2 = geometry.max_rotor_rad_s**2
        self._cache: dict[int, tuple[tuple[_Row, ...], _Row]] = {}
        self._flat: dict[int, tuple[float, ...]] = {}
        self.rp_scale = 1.0
        self.yaw_scale = 1.0
        self.thrust_shift = 0.0
        self._rows(0)

    def _rows(self, mask: int) -> tuple[tuple[_Row, ...], _Row]:
        r = self._cache.get(mask)
        if r is None:
            r = _allocation_rows(self.geometry, mask & (ALL_MASKS - 1))
            self._cache[mask] = r
            rows, y0 = r
            self._flat[mask] = (
                tuple(a[0] for a in rows)
                + tuple(a[1] for a in rows)
                + tuple(a[2] for a in rows)
                + tuple(a[3] for a in rows)
                + y0[:3]
            )
        return r

    def omega_avail_sq(self, battery_voltage_v: float) -> float:
        """Ω_avail²: max rotor speed², or less if the battery cannot drive it at duty 1."""
        w = self.geometry.omega_at_full_duty(battery_voltage_v)
        w2 = w * w
        return w2 if w2 < self._wmax2 else self._wmax2

    def allocate(
        self,
        thrust_n: float,
        mp_nm: float,
        mq_nm: float,
        mr_nm: float,
        omega_avail_sq: float,
        failed_mask: int = 0,
    ) -> tuple[float, ...]:
        """Normalised u_i = Ω_i²/Ω_avail² in [0, 1] for the wanted thrust and moments."""
        flat = self._flat.get(failed_mask)
        if flat is None:
            self._rows(failed_mask)
            flat = self._flat[failed_mask]
        s = 1.0 / omega_avail_sq
        t = thrust_n * s
        p = mp_nm * s
        q = mq_nm * s
        (t0, t1, t2, t3, t4, t5, p0, p1, p2, p3, p4, p5,
         q0, q1, q2, q3, q4, q5, y0, y1, y2, y3, y4, y5, yt, yp, yq) = flat  # fmt: skip
        x0 = t0 * t + p0 * p + q0 * q
        x1 = t1 * t + p1 * p + q1 * q
        x2 = t2 * t + p2 * p + q2 * q
        x3 = t3 * t + p3 * p + q3 * q
        x4 = t4 * t + p4 * p + q4 * q
        x5 = t5 * t + p5 * p + q5 * q
        r = mr_nm * s - (yt * t + yp * p + yq * q)
        self.rp_scale = 1.0
        self.thrust_shift = 0.0
        if (
            0.0 <= x0 <= 1.0
            and 0.0 <= x1 <= 1.0
            and 0.0 <= x2 <= 1.0
            and 0.0 <= x3 <= 1.0
            and 0.0 <= x4 <= 1.0
            and 0.0 <= x5 <= 1.0
        ):
            z0 = x0 + y0 * r
            z1 = x1 + y1 * r
            z2 = x2 + y2 * r
            z3 = x3 + y3 * r
            z4 = x4 + y4 * r
            z5 = x5 + y5 * r
            if (
                0.0 <= z0 <= 1.0
                and 0.0 <= z1 <= 1.0
                and 0.0 <= z2 <= 1.0
                and 0.0 <= z3 <= 1.0
                and 0.0 <= z4 <= 1.0
                and 0.0 <= z5 <= 1.0
            ):
                self.yaw_scale = 1.0
                return (z0, z1, z2, z3, z4, z5)
            x = [x0, x1, x2, x3, x4, x5]
        else:
            x = [x0, x1, x2, x3, x4, x5]
            rows = self._rows(failed_mask)[0]
            shift = self._desaturate(x, rows, t, p, q)
            self.thrust_shift = shift * omega_avail_sq
            # yaw left over after what the (shifted, scaled) thrust/roll/pitch part makes
            r = mr_nm * s - (yt * (t + shift) + self.rp_scale * (yp * p + yq * q))
        return self._fit_yaw(x, (y0, y1, y2, y3, y4, y5), r)

    def _fit_yaw(self, x: list[float], ay: tuple[float, ...], r: float) -> tuple[float, ...]:
        """Add as much of the yaw column as fits in [0, 1] (yaw is the first to give way)."""
        beta = 1.0
        for xi, a in zip(x, ay, strict=True):
            yi = a * r
            if yi > 0.0:
                room = (1.0 - xi) / yi
            elif yi < 0.0:
                room = -xi / yi
            else:
                continue
            if room < beta:
                beta = room
        if beta < 0.0:
            beta = 0.0
        self.yaw_scale = beta
        return tuple(min(1.0, max(0.0, xi + beta * a * r)) for xi, a in zip(x, ay, strict=True))

    def _desaturate(
        self, x: list[float], rows: tuple[_Row, ...], t: float, p: float, q: float
    ) -> float:
        """Bring thrust + roll/pitch into [0, 1]: shift collective, else scale roll/pitch.

        Shifting along the thrust column t̂ changes only Fw. It is feasible iff some s has
        −x_i/t̂_i ≤ s ≤ (1−x_i)/t̂_i for all live rotors; otherwise roll/pitch r are scaled by
        α = min_j (1/t̂_j)/(ρ_j − ρ_min), ρ_i = r_i/t̂_i, the largest α that makes it feasible.
        """
        live = [i for i in range(N_ROTORS) if rows[i][0] > 0.0]
        if not live:
            for i in range(N_ROTORS):
                x[i] = 0.0
            return 0.0
        rp = [rows[i][1] * p + rows[i][2] * q for i in range(N_ROTORS)]
        s_low, s_high = _shift_bounds(x, rows, live)
        if s_low > s_high:
            rho = {i: rp[i] / rows[i][0] for i in live}
            rho_min = min(rho.values())
            alpha = 1.0
            for j in live:
                span = rho[j] - rho_min
                if span > 0.0:
                    cand = (1.0 / rows[j][0]) / span
                    if cand < alpha:
                        alpha = cand
            self.rp_scale = alpha
            for i in range(N_ROTORS):
                x[i] = rows[i][0] * t + alpha * rp[i]
            s_low, s_high = _shift_bounds(x, rows, live)
        if s_low <= s_high:
            shift = 0.0 if s_low <= 0.0 <= s_high else (s_low if s_low > 0.0 else s_high)
        else:  # only by rounding, after scaling
            shift = 0.5 * (s_low + s_high)
        for i in range(N_ROTORS):
            v = x[i] + shift * rows[i][0]
            x[i] = 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)
        return shift

    def mix(
        self,
        thrust_n: float,
        mp_nm: float,
        mq_nm: float,
        mr_nm: float,
        battery_voltage_v: float,
        failed_mask: int = 0,
    ) -> Duties6:
        """Six ESC duties in [0, 1] from the steady-state motor model at the measured voltage."""
        v = battery_voltage_v
        if not v > 0.5:  # no or absurd reading (also NaN): assume the nominal pack
            v = self.geometry.nominal_voltage_v
        a = self._a_motor
        kv = self._kv
        w = (-kv + math.sqrt(kv * kv + 4.0 * a * v)) / (2.0 * a)
        w2 = w * w
        if w2 > self._wmax2:
            w2 = self._wmax2
            w = self.geometry.max_rotor_rad_s
        u0, u1, u2, u3, u4, u5 = self.allocate(thrust_n, mp_nm, mq_nm, mr_nm, w2, failed_mask)
        c1 = a * w2 / v
        c2 = kv * w / v
        sq = math.sqrt
        d0 = c1 * u0 + c2 * sq(u0)
        d1 = c1 * u1 + c2 * sq(u1)
        d2 = c1 * u2 + c2 * sq(u2)
        d3 = c1 * u3 + c2 * sq(u3)
        d4 = c1 * u4 + c2 * sq(u4)
        d5 = c1 * u5 + c2 * sq(u5)
        return (
            d0 if d0 < 1.0 else 1.0,
            d1 if d1 < 1.0 else 1.0,
            d2 if d2 < 1.0 else 1.0,
            d3 if d3 < 1.0 else 1.0,
            d4 if d4 < 1.0 else 1.0,
            d5 if d5 < 1.0 else 1.0,
        )


def _shift_bounds(x: list[float], rows: tuple[_Row, ...], live: list[int]) -> tuple[float, float]:
    s_low = -math.inf
    s_high = math.inf
    for i in live:
        ti = rows[i][0]
        lo = -x[i] / ti
        hi = (1.0 - x[i]) / ti
        if lo > s_low:
            s_low = lo
        if hi < s_high:
            s_high = hi
    return s_low, s_high
