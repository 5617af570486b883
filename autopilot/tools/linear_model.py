"""The hexacopter linearised about hover: numerically from the simulator's own equations and
analytically, plus per-axis SISO models from the rate loop's output to the body rate.

Why both: the analytic model is what a control engineer writes on paper (and what the
thesis tuned its inner PIDs on); the numerical one differentiates the very functions the
plant integrates (``sim.rigid_body.body_derivative``, ``sim.rotors``, the battery sag of
``sim.plant``), so a test holding the two together catches a sign or factor error in
either. Derivation and equations: docs/tuning.md.

State x (18): n, e, d, vn, ve, vd (earth NED), roll, pitch, yaw (ZYX Euler), p, q, r
(body rates), Ω1..Ω6 (rotor speeds). Input (6): ESC duties d1..d6.

Per axis (roll, pitch, yaw) the rate loop's normalised torque command u (the mixer's input,
1 = ``MixerGeometry.torque_ref_nm``) reaches the body rate through

    u -> mixer (pinv, Ω² -> duty at the measured voltage) -> motor lag 1/(τ s + 1)
      -> torque K u -> J ω' = M - aR ω,      G(s) = K / ((J s + aR)(τ s + 1))

with K = torque_ref × (ESC chain gain, 1 when the mixer's motor model matches the plant's).
The 250 Hz loop holds the duty over each 4 ms step: :meth:`AxisPlant.discrete` is the exact
zero-order-hold model, :meth:`AxisPlant.transfer_function` adds a first-order Padé of the
equivalent half-sample delay for continuous-time work.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

from autopilot.control.mixer import Mixer
from autopilot.lib.rotation import euler_from_quat, quat_from_euler
from autopilot.sitl.airframe import configured_geometry
from sim.battery import open_circuit_voltage_v
from sim.rigid_body import body_constants, body_derivative
from sim.rotors import (
    ROTOR_SPIN,
    ROTOR_X_PER_ARM,
    ROTOR_Y_PER_ARM,
    motor_accel_rad_s2,
    motor_ode_coefficients,
    motor_time_constant_s,
    rotor_forces,
    steady_input_voltage_v,
)
from sim.vehicle_params import GRAVITY_M_S2, VehicleParams, hover_rotor_speed_rad_s

AXES: tuple[str, str, str] = ("roll", "pitch", "yaw")
STATE_NAMES: tuple[str, ...] = (
    "n", "e", "d", "vn", "ve", "vd", "roll", "pitch", "yaw", "p", "q", "r",
    "w1", "w2", "w3", "w4", "w5", "w6",
)  # fmt: skip
N_STATES = len(STATE_NAMES)
N_INPUTS = 6
LOOP_DT_S = 0.004
"""The inner loop's period (autopilot.sitl.vehicle.FAST_RATE_HZ = 250)."""
FloatSeq = Sequence[float] | np.ndarray
_RATE_INDEX = {"roll": 9, "pitch": 10, "yaw": 11}
_ANGLE_INDEX = {"roll": 6, "pitch": 7, "yaw": 8}


@dataclass(frozen=True, slots=True)
class HoverPoint:
    """The trim: six rotors at one speed carrying the weight, level, at rest."""

    rotor_rad_s: float
    duty: float
    battery_voltage_v: float
    """Terminal voltage at that duty (the open-circuit voltage less the sag)."""
    open_circuit_v: float
    charge_used_c: float
    motor_tau_s: float
    """Motor time constant linearised at the hover speed (sim.rotors)."""


def battery_voltage_v(
    p: VehicleParams, duty: Sequence[float], rotor_rad_s: Sequence[float], charge_used_c: float
) -> float:
    """The terminal voltage the plant solves in its step 2:
    V = V_oc - R_b Σ d_i (d_i V - Kv Ω_i) / R_m."""
    k = p.battery.internal_resistance_ohm / p.motor_resistance_ohm
    v_oc = open_circuit_voltage_v(p.battery, charge_used_c)
    sum_d2 = sum(d * d for d in duty)
    sum_do = sum(d * o for d, o in zip(duty, rotor_rad_s, strict=True))
    return max(0.0, (v_oc + k * p.motor_kv_v_s * sum_do) / (1.0 + k * sum_d2))


def hover_point(p: VehicleParams, charge_used_c: float = 0.0) -> HoverPoint:
    """Hover speed sqrt(m g / 6 kT) and the duty that holds it against the sagging battery.

    With V_in = Kv Ω + R kQ Ω²/Kt the steady motor voltage, d V(d) = V_in and the battery
    law above give 6 k (Kv Ω - V_in) d² + V_oc d - V_in = 0 (k = R_b/R_m), whose root in
    (0, 1] is the duty."""
    w = hover_rotor_speed_rad_s(p)
    v_in = steady_input_voltage_v(p, w)
    k = p.battery.internal_resistance_ohm / p.motor_resistance_ohm
    v_oc = open_circuit_voltage_v(p.battery, charge_used_c)
    a2 = 6.0 * k * (p.motor_kv_v_s * w - v_in)
    if abs(a2) < 1e-12:
        d = v_in / v_oc
    else:
        d = (-v_oc + math.sqrt(v_oc * v_oc + 4.0 * a2 * v_in)) / (2.0 * a2)
    vb = v_in / d
    return HoverPoint(w, d, vb, v_oc, charge_used_c, motor_time_constant_s(p, w))


def hover_state(hp: HoverPoint) -> np.ndarray:
    """x at hover: everything zero except the rotor speeds."""
    x = np.zeros(N_STATES)
    x[12:] = hp.rotor_rad_s
    return x


def plant_derivative(
    x: FloatSeq, duty: FloatSeq, p: VehicleParams, charge_used_c: float = 0.0
) -> np.ndarray:
    """dx/dt of the simulator's physics at state x and duties (the functions sim.plant uses).

    The attitude is carried as Euler angles here (a minimal state for a linear model); the
    quaternion derivative of ``body_derivative`` is mapped to Euler rates by differentiating
    ``euler_from_quat`` along it, so the kinematics are the plant's own."""
    xs = [float(v) for v in x]
    rotors = xs[12:18]
    d = [min(1.0, max(0.0, float(v))) for v in duty]
    vb = battery_voltage_v(p, d, rotors, charge_used_c)
    quat = quat_from_euler(xs[6], xs[7], xs[8])
    body = (*xs[0:6], *quat, *xs[9:12])
    dx = body_derivative(
        body,  # type: ignore[arg-type]
        rotor_forces(p, rotors),
        body_constants(p),
        (0.0, 0.0, 0.0),
    )
    dq = dx[6:10]
    h = 1e-6
    e_plus = euler_from_quat([quat[i] + h * dq[i] for i in range(4)])
    e_minus = euler_from_quat([quat[i] - h * dq[i] for i in range(4)])
    euler_rates = [(e_plus[i] - e_minus[i]) / (2.0 * h) for i in range(3)]
    motor = [motor_accel_rad_s2(p, d[i] * vb, rotors[i]) for i in range(6)]
    return np.array([*dx[0:6], *euler_rates, *dx[10:13], *motor])


def numerical_linearisation(
    p: VehicleParams, hp: HoverPoint | None = None, rel_step: float = 1e-5
) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) by central differences of :func:`plant_derivative` about hover.

    Steps are relative to the variable's scale (1 for angles, rates, velocities; Ω_h for
    rotor speeds; d_h for duties) so truncation and rounding errors stay ~1e-8 relative."""
    hp = hp if hp is not None else hover_point(p)
    x0 = hover_state(hp)
    u0 = np.full(N_INPUTS, hp.duty)
    c = hp.charge_used_c
    a = np.zeros((N_STATES, N_STATES))
    b = np.zeros((N_STATES, N_INPUTS))
    for j in range(N_STATES):
        h = rel_step * (hp.rotor_rad_s if j >= 12 else 1.0)
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        a[:, j] = (plant_derivative(xp, u0, p, c) - plant_derivative(xm, u0, p, c)) / (2.0 * h)
    for j in range(N_INPUTS):
        h = rel_step * hp.duty
        up, um = u0.copy(), u0.copy()
        up[j] += h
        um[j] -= h
        b[:, j] = (plant_derivative(x0, up, p, c) - plant_derivative(x0, um, p, c)) / (2.0 * h)
    return a, b


def analytic_linearisation(
    p: VehicleParams, hp: HoverPoint | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the textbook hover linearisation (docs/tuning.md):

    n' = vn, vn' = -g θ - (aT/m) vn;  e' = ve, ve' = g φ - (aT/m) ve;
    d' = vd, vd' = -(2 kT Ω_h/m) Σ δΩ_i - (aT/m) vd;  φ' = p, θ' = q, ψ' = r;
    Jxx p' = Σ -y_i 2 kT Ω_h δΩ_i - aR p  (= U2),  Jyy q' = Σ x_i 2 kT Ω_h δΩ_i - aR q (U3),
    Jzz r' = Σ s_i 2 kQ Ω_h δΩ_i - aR r (U4)   (gyroscopic terms vanish: W_G = 0 at hover);
    δΩ_i' = -δΩ_i/τ + a_V (V_h δd_i + d_h δV),  δV = Σ_j (∂V/∂d_j δd_j + ∂V/∂Ω_j δΩ_j),
    with a_V = Kt/(R_m J_P) and the battery sag V(d, Ω) of :func:`battery_voltage_v`."""
    hp = hp if hp is not None else hover_point(p)
    g = GRAVITY_M_S2
    cv = p.drag_lin_n_s_m / p.mass_kg
    w0, d0, v0 = hp.rotor_rad_s, hp.duty, hp.battery_voltage_v
    a = np.zeros((N_STATES, N_STATES))
    b = np.zeros((N_STATES, N_INPUTS))
    for i in range(3):
        a[i, 3 + i] = 1.0
        a[3 + i, 3 + i] = -cv
        a[6 + i, 9 + i] = 1.0
    a[3, 7] = -g
    a[4, 6] = g
    arm = p.arm_length_m
    dthrust = 2.0 * p.kt_n_s2 * w0  # dT_i/dΩ_i
    dtorque = 2.0 * p.kq_nm_s2 * w0
    for i in range(6):
        col = 12 + i
        a[5, col] = -dthrust / p.mass_kg
        a[9, col] = -ROTOR_Y_PER_ARM[i] * arm * dthrust / p.jxx_kg_m2
        a[10, col] = ROTOR_X_PER_ARM[i] * arm * dthrust / p.jyy_kg_m2
        a[11, col] = ROTOR_SPIN[i] * dtorque / p.jzz_kg_m2
    a[9, 9] = -p.drag_rot_nm_s / p.jxx_kg_m2
    a[10, 10] = -p.drag_rot_nm_s / p.jyy_kg_m2
    a[11, 11] = -p.drag_rot_nm_s / p.jzz_kg_m2
    # motors and the shared battery
    a_v, _, _ = motor_ode_coefficients(p)
    k = p.battery.internal_resistance_ohm / p.motor_resistance_ohm
    den = 1.0 + 6.0 * k * d0 * d0
    dv_dd = (k * p.motor_kv_v_s * w0 - 2.0 * k * d0 * v0) / den
    dv_dw = k * p.motor_kv_v_s * d0 / den
    for i in range(6):
        row = 12 + i
        a[row, row] = -1.0 / hp.motor_tau_s
        b[row, i] = a_v * v0
        for j in range(6):
            a[row, 12 + j] += a_v * d0 * dv_dw
            b[row, j] += a_v * d0 * dv_dd
    return a, b


def mixer_duty_gain(p: VehicleParams, hp: HoverPoint | None = None) -> np.ndarray:
    """∂duty/∂u (6×3) of the real mixer at hover for the normalised (roll, pitch, yaw)
    torque commands, by central differences of ``Mixer.mix`` at the hover voltage."""
    hp = hp if hp is not None else hover_point(p)
    geom = configured_geometry(p)
    mixer = Mixer(geom)
    ref = geom.torque_ref_nm
    thrust = p.mass_kg * GRAVITY_M_S2
    h = 1e-4
    out = np.zeros((6, 3))
    for j in range(3):
        plus = [0.0, 0.0, 0.0]
        minus = [0.0, 0.0, 0.0]
        plus[j], minus[j] = h * ref[j], -h * ref[j]
        dp = mixer.mix(thrust, plus[0], plus[1], plus[2], hp.battery_voltage_v)
        dm = mixer.mix(thrust, minus[0], minus[1], minus[2], hp.battery_voltage_v)
        out[:, j] = (np.array(dp) - np.array(dm)) / (2.0 * h)
    return out


def numerical_axis_response(
    p: VehicleParams, axis: str, w_rad_s: np.ndarray, hp: HoverPoint | None = None
) -> np.ndarray:
    """G(jω) from normalised torque u to body rate through the full 18-state numerical
    model and the real mixer: C (jω I - A)^-1 B ∂d/∂u (no sample/hold)."""
    hp = hp if hp is not None else hover_point(p)
    a, b = numerical_linearisation(p, hp)
    bu = b @ mixer_duty_gain(p, hp)[:, AXES.index(axis)]
    row = _RATE_INDEX[axis]
    eye = np.eye(N_STATES)
    return np.array([np.linalg.solve(1j * w * eye - a, bu)[row] for w in np.atleast_1d(w_rad_s)])


@dataclass(frozen=True, slots=True)
class AxisPlant:
    """One axis, u (normalised torque) -> body rate: G(s) = K / ((J s + aR)(τ s + 1))."""

    axis: str
    torque_ref_nm: float
    """N m per unit u (``MixerGeometry.torque_ref_nm``)."""
    esc_gain: float
    """DC gain of mixer -> duty -> voltage -> Ω -> thrust/torque relative to the command
    (1 when the mixer's steady-state motor model matches the plant's)."""
    inertia_kg_m2: float
    damping_nm_s: float
    motor_tau_s: float

    @property
    def gain_nm(self) -> float:
        """K: N m delivered per unit u at steady state."""
        return self.torque_ref_nm * self.esc_gain

    def transfer_function(self, delay_s: float = 0.0) -> signal.TransferFunction:
        """Continuous G(s), times a first-order Padé (1 - s T/2)/(1 + s T/2) of ``delay_s``."""
        num = np.array([self.gain_nm])
        den = np.polymul([self.inertia_kg_m2, self.damping_nm_s], [self.motor_tau_s, 1.0])
        if delay_s > 0.0:
            num = np.polymul(num, [-delay_s / 2.0, 1.0])
            den = np.polymul(den, [delay_s / 2.0, 1.0])
        return signal.TransferFunction(num, den)

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) with x = (angle, rate, delivered torque): the axis as a 3-state system."""
        j, ar, tau = self.inertia_kg_m2, self.damping_nm_s, self.motor_tau_s
        a = np.array([[0.0, 1.0, 0.0], [0.0, -ar / j, 1.0 / j], [0.0, 0.0, -1.0 / tau]])
        b = np.array([0.0, 0.0, self.gain_nm / tau])
        return a, b

    def discrete(self, dt_s: float = LOOP_DT_S) -> tuple[np.ndarray, np.ndarray]:
        """(Φ, Γ) of the zero-order-hold discretisation: the duty computed from the sample at
        t_k is held over [t_k, t_k + dt] (autopilot.sitl.vehicle.tick), so
        x_{k+1} = Φ x_k + Γ u_k exactly. Cached (the tuner asks for it many times)."""
        phi, gam = _zoh(self, dt_s)
        return phi.copy(), gam.copy()

    def discrete_transfer_function(self, dt_s: float = LOOP_DT_S) -> signal.TransferFunction:
        """The ZOH model u -> sampled rate as a discrete scipy TransferFunction (in z)."""
        phi, gam = _zoh(self, dt_s)
        # the angle does not feed back: the (rate, torque) block alone, no z = 1 pole
        num, den = signal.ss2tf(
            phi[1:, 1:], gam[1:].reshape(2, 1), np.array([[1.0, 0.0]]), np.zeros((1, 1))
        )
        b = num[0]
        b = np.trim_zeros(np.where(np.abs(b) < 1e-12 * np.abs(b).max(), 0.0, b), "f")
        return signal.TransferFunction(b, den, dt=dt_s)

    def discrete_response(
        self, w_rad_s: np.ndarray, dt_s: float = LOOP_DT_S
    ) -> tuple[np.ndarray, np.ndarray]:
        """(rate, angle) frequency responses of the ZOH model at z = e^{jω dt}."""
        phi, gam = self.discrete(dt_s)
        z = np.exp(1j * np.atleast_1d(w_rad_s) * dt_s)
        eye = np.eye(3)
        x = np.array([np.linalg.solve(zk * eye - phi, gam) for zk in z])
        return x[:, 1], x[:, 0]


@functools.lru_cache(maxsize=64)
def _zoh(plant: AxisPlant, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    a, b = plant.state_space()
    phi, gam, _, _, _ = signal.cont2discrete(
        (a, b.reshape(3, 1), np.eye(3), np.zeros((3, 1))), dt_s, method="zoh"
    )
    return np.asarray(phi), np.asarray(gam).ravel()


def axis_plants(p: VehicleParams, hp: HoverPoint | None = None) -> dict[str, AxisPlant]:
    """The analytic per-axis models at hover.

    ESC chain at hover: duty -> V_in = d V_b; V_in -> Ω (steady) dΩ/dV_in = a_V τ;
    Ω -> thrust 2 kT Ω_h; the mixer's duty map d = (R kQ Ω²/Kt + Kv Ω)/V_b gives
    dd/dΩ = (2 R kQ Ω_h/Kt + Kv)/V_b, and the product a_V τ (2 R kQ Ω_h/Kt + Kv) is 1
    (τ = J_P/(Kt Kv/R + 2 kQ Ω_h)): the motor lag is the only dynamics between them."""
    hp = hp if hp is not None else hover_point(p)
    geom = configured_geometry(p)
    a_v, _, _ = motor_ode_coefficients(p)
    w0 = hp.rotor_rad_s
    dd_dw = (
        2.0 * p.motor_resistance_ohm * p.kq_nm_s2 * w0 / p.motor_kt_nm_a + p.motor_kv_v_s
    ) / hp.battery_voltage_v
    esc = dd_dw * hp.battery_voltage_v * a_v * hp.motor_tau_s
    inertia = (p.jxx_kg_m2, p.jyy_kg_m2, p.jzz_kg_m2)
    return {
        ax: AxisPlant(ax, geom.torque_ref_nm[i], esc, inertia[i], p.drag_rot_nm_s, hp.motor_tau_s)
        for i, ax in enumerate(AXES)
    }
