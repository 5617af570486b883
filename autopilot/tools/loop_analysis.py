"""Frequency-domain analysis of the inner loops (rate, and attitude around the closed rate
loop) on the hover linear model, with the controller structure the cascade really runs.

Modelled as the 250 Hz sampled system it is (autopilot.sitl.vehicle.tick: plant step with the
held duty, gyro sample, controller, new duty), so no delay approximation is needed:

* plant: zero-order-hold discretisation of ``AxisPlant`` (autopilot.tools.linear_model);
* rate controller (autopilot.control.rate_control): u = Kp e + I - Kd D(z) y with the
  integrator I_k = I_{k-1} + Ki e_k dt, i.e. Ki dt z/(z - 1), and the derivative of the
  *measured* rate through the first-order low-pass of IMU_DGYRO_CUTOFF,
  D(z) = (a/dt)(z - 1)/(z - (1 - a)), a = dt/(τ_d + dt);
* attitude controller (autopilot.control.attitude_control): small-angle rate setpoint
  MC_*_P × angle error (2 × quaternion error vector; for yaw the MC_YAW_WEIGHT split cancels);

Loops are broken at the measurement: L_rate = (C_e + Kd D) P_ω, and with the rate loop
closed L_att = K_att C_e P_θ / (1 + L_rate). Saturations and integrator clamps are left out
(the linear model holds for small steps).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import signal
from scipy.optimize import brentq

from autopilot.control.gains import Gains
from autopilot.params.registry import ParamStore
from autopilot.tools.linear_model import AXES, LOOP_DT_S, AxisPlant

Response = Callable[[np.ndarray], np.ndarray]
"""ω (rad/s, array) -> complex frequency response."""


@dataclass(frozen=True, slots=True)
class AxisGains:
    """The gains of one axis as the cascade uses them (PX4 parameter units)."""

    rate_p: float
    rate_i: float
    rate_d: float
    att_p: float
    d_cutoff_hz: float = 30.0


def gains_from_store(ps: ParamStore) -> dict[str, AxisGains]:
    """Roll/pitch/yaw gains from MC_*RATE_P/I/D, MC_*_P and IMU_DGYRO_CUTOFF."""
    g = Gains.from_store(ps)
    return {
        ax: AxisGains(g.rate_p[i], g.rate_i[i], g.rate_d[i], g.att_p[i], g.rate_d_cutoff_hz)
        for i, ax in enumerate(AXES)
    }


@dataclass(frozen=True, slots=True)
class Margins:
    """Stability margins of an open loop L(jω)."""

    crossover_rad_s: float
    """Lowest gain crossover |L| = 1 (NaN if none)."""
    phase_margin_deg: float
    """Smallest 180° + ∠L over all gain crossovers."""
    gain_margin_db: float
    """-20 log10 |L| at the first phase crossover (∠L = -180°) above the gain crossover;
    inf when there is none."""
    phase_crossover_rad_s: float

    @property
    def crossover_hz(self) -> float:
        return self.crossover_rad_s / (2.0 * math.pi)


def _grid(w_min: float, w_max: float, n: int) -> np.ndarray:
    return np.logspace(math.log10(w_min), math.log10(w_max), n)


def _roots(f: Callable[[float], float], w: np.ndarray, vals: np.ndarray) -> list[float]:
    """Zeros of f bracketed by sign changes of ``vals`` on the grid, refined by brentq."""
    out = []
    idx = np.nonzero(np.signbit(vals[:-1]) != np.signbit(vals[1:]))[0]
    for i in idx:
        out.append(float(brentq(f, float(w[i]), float(w[i + 1]), xtol=1e-12, rtol=1e-12)))
    return out


def margins(resp: Response, w_min: float = 0.01, w_max: float = 1e4, n: int = 4000) -> Margins:
    """Gain and phase margins of the open loop ``resp`` on [w_min, w_max] rad/s.

    Gain crossovers are the zeros of log|L|, phase crossovers the zeros of Im L where
    Re L < 0 (no phase unwrapping needed), each refined by brentq between grid points."""
    w = _grid(w_min, w_max, n)
    lw = resp(w)

    def log_mag(x: float) -> float:
        return float(np.log(np.abs(resp(np.array([x]))[0])))

    def imag(x: float) -> float:
        return float(resp(np.array([x]))[0].imag)

    gc = _roots(log_mag, w, np.log(np.abs(lw)))
    pms = []
    for x in gc:
        ang = math.degrees(float(np.angle(resp(np.array([x]))[0])))
        pm = (ang + 180.0) % 360.0
        pms.append(pm - 360.0 if pm > 180.0 else pm)
    pc = [x for x in _roots(imag, w, lw.imag) if resp(np.array([x]))[0].real < 0.0]
    # a discrete loop is real at Nyquist: a -180° there is a phase crossover too
    if w[-1] >= w_max and lw[-1].real < 0.0 and abs(lw[-1].imag) < 1e-9 * abs(lw[-1]):
        pc.append(float(w[-1]))
    wc = gc[0] if gc else math.nan
    above = [x for x in pc if not gc or x > wc]
    if above:
        w180 = min(above)
        gm = -20.0 * math.log10(float(abs(resp(np.array([w180]))[0])))
    else:
        w180, gm = math.nan, math.inf
    return Margins(wc, min(pms) if pms else math.nan, gm, w180)


def bandwidth_rad_s(
    closed: Response, w_min: float = 0.01, w_max: float = 1e4, n: int = 4000
) -> float:
    """-3 dB bandwidth: the lowest ω where |T| falls to 1/√2 of its DC value (taken at
    w_min/10^4, where a sampled loop with an integrator is still finite)."""
    w = _grid(w_min, w_max, n)
    mag = np.abs(closed(w))
    ref = float(np.abs(closed(np.array([w_min * 1e-4])))[0]) / math.sqrt(2.0)  # ~DC gain

    def f(x: float) -> float:
        return float(abs(closed(np.array([x]))[0]) - ref)

    roots = _roots(f, w, mag - ref)
    return roots[0] if roots else math.nan


class AxisLoop:
    """The sampled rate and attitude loops of one axis (see the module doc)."""

    def __init__(self, plant: AxisPlant, gains: AxisGains, dt_s: float = LOOP_DT_S) -> None:
        self.plant = plant
        self.gains = gains
        self.dt_s = dt_s
        self.nyquist_rad_s = math.pi / dt_s
        tau_d = 1.0 / (2.0 * math.pi * gains.d_cutoff_hz) if gains.d_cutoff_hz > 0.0 else 0.0
        self._a = dt_s / (tau_d + dt_s)
        self._phi, self._gam = plant.discrete(dt_s)
        c = np.eye(3)[:2]  # outputs: angle, rate
        num, den = signal.ss2tf(self._phi, self._gam.reshape(3, 1), c, np.zeros((2, 1)))
        self._num_angle, self._num_rate, self._den = num[0], num[1], den

    def _z(self, w: np.ndarray) -> np.ndarray:
        return np.exp(1j * np.asarray(w, dtype=float) * self.dt_s)

    def controller_error(self, w: np.ndarray) -> np.ndarray:
        """C_e(z) = Kp + Ki dt z/(z - 1): the path from the rate error."""
        z = self._z(w)
        g = self.gains
        return g.rate_p + g.rate_i * self.dt_s * z / (z - 1.0)

    def derivative_filter(self, w: np.ndarray) -> np.ndarray:
        """D(z): the filtered derivative of the measured rate."""
        z = self._z(w)
        a = self._a
        return (a / self.dt_s) * (z - 1.0) / (z - (1.0 - a))

    def plant_rate(self, w: np.ndarray) -> np.ndarray:
        """P_ω(z), the ZOH plant from u to the sampled rate."""
        z = self._z(w)
        return np.polyval(self._num_rate, z) / np.polyval(self._den, z)

    def plant_angle(self, w: np.ndarray) -> np.ndarray:
        """P_θ(z), the ZOH plant from u to the sampled angle."""
        z = self._z(w)
        return np.polyval(self._num_angle, z) / np.polyval(self._den, z)

    def rate_open(self, w: np.ndarray) -> np.ndarray:
        """L_rate = (C_e + Kd D) P_ω, broken at the gyro."""
        return (self.controller_error(w) + self.gains.rate_d * self.derivative_filter(w)) * (
            self.plant_rate(w)
        )

    def rate_closed(self, w: np.ndarray) -> np.ndarray:
        """Rate setpoint -> rate: C_e P_ω / (1 + L_rate)."""
        return self.controller_error(w) * self.plant_rate(w) / (1.0 + self.rate_open(w))

    def att_open(self, w: np.ndarray) -> np.ndarray:
        """L_att = K_att C_e P_θ / (1 + L_rate), broken at the attitude measurement."""
        ce = self.controller_error(w)
        return self.gains.att_p * ce * self.plant_angle(w) / (1.0 + self.rate_open(w))

    def att_closed(self, w: np.ndarray) -> np.ndarray:
        lo = self.att_open(w)
        return lo / (1.0 + lo)

    def w_max(self) -> float:
        return self.nyquist_rad_s

    def simulate(
        self, n_steps: int, rate_sp: float = 0.0, angle_sp: float = math.nan
    ) -> np.ndarray:
        """Linear time response to a step at t = 0, sample by sample as the vehicle runs
        it (rate_control.py without clamps). Rows (t_s, angle, rate); the attitude loop is
        closed when ``angle_sp`` is given."""
        phi, gam = self._phi, self._gam
        g = self.gains
        dt, a = self.dt_s, self._a
        x = np.zeros(3)
        integ = dfilt = prev = 0.0
        out = np.zeros((n_steps + 1, 3))
        for k in range(n_steps + 1):
            ang, rate = float(x[0]), float(x[1])
            out[k] = (k * dt, ang, rate)
            sp = g.att_p * (angle_sp - ang) if angle_sp == angle_sp else rate_sp
            e = sp - rate
            dfilt += ((rate - prev) / dt - dfilt) * a
            prev = rate
            integ += g.rate_i * e * dt
            u = g.rate_p * e + integ - g.rate_d * dfilt
            x = phi @ x + gam * u
        return out


@dataclass(frozen=True, slots=True)
class LoopReport:
    """Margins and bandwidth of one axis's rate loop and attitude loop."""

    axis: str
    gains: AxisGains
    rate: Margins
    rate_bw_rad_s: float
    att: Margins
    att_bw_rad_s: float


def analyse_axis(plant: AxisPlant, gains: AxisGains, dt_s: float = LOOP_DT_S) -> LoopReport:
    loop = AxisLoop(plant, gains, dt_s)
    wmax = loop.w_max()
    return LoopReport(
        plant.axis,
        gains,
        margins(loop.rate_open, w_max=wmax),
        bandwidth_rad_s(loop.rate_closed, w_max=wmax),
        margins(loop.att_open, w_max=wmax),
        bandwidth_rad_s(loop.att_closed, w_max=wmax),
    )


def analyse(
    plants: dict[str, AxisPlant], gains: dict[str, AxisGains], dt_s: float = LOOP_DT_S
) -> list[LoopReport]:
    return [analyse_axis(plants[ax], gains[ax], dt_s) for ax in AXES]


def _hz(w: float) -> str:
    return "-" if not math.isfinite(w) else f"{w / (2.0 * math.pi):.2f}"


def _db(x: float) -> str:
    return "inf" if math.isinf(x) else ("-" if math.isnan(x) else f"{x:.1f}")


def format_reports(reports: list[LoopReport]) -> str:
    """A fixed-width table: per axis and loop, crossover, -3 dB bandwidth, PM, GM."""
    head = f"{'axis':<6}{'loop':<6}{'gains':<28}{'wc Hz':>7}{'bw Hz':>7}{'PM deg':>8}{'GM dB':>7}"
    lines = [head]
    for r in reports:
        g = r.gains
        rg = f"P {g.rate_p:.3f} I {g.rate_i:.3f} D {g.rate_d:.4f}"
        lines.append(
            f"{r.axis:<6}{'rate':<6}{rg:<28}{_hz(r.rate.crossover_rad_s):>7}"
            f"{_hz(r.rate_bw_rad_s):>7}{r.rate.phase_margin_deg:>8.1f}{_db(r.rate.gain_margin_db):>7}"
        )
        lines.append(
            f"{'':<6}{'att':<6}{f'P {g.att_p:.2f}':<28}{_hz(r.att.crossover_rad_s):>7}"
            f"{_hz(r.att_bw_rad_s):>7}{r.att.phase_margin_deg:>8.1f}{_db(r.att.gain_margin_db):>7}"
        )
    return "\n".join(lines)
