"""ESC telemetry: each of the six ESCs reports its rotor's speed and the current it draws.

Defaults are those of BLHeli_32 / bidirectional-DShot telemetry: speed is sent as eRPM / 100,
so with a 14-pole (7 pole-pair) motor one step is 100 / 7 = 14.3 rev/min; current in 10 mA
steps. A sensorless ESC measures speed from the back-emf zero crossings: below
``min_rpm`` it sees none and reports 0 (a stopped or stalled rotor reads 0 rpm, exactly).

The current is the ESC's input current, d I_m with the motor current
I_m = (d V - Kv Omega) / R_m (the plant's motor model, so the six sum to the pack current);
an ESC does not report regeneration, so it reads >= 0. A failed motor (``failed_mask``: it
gets no power, as the plant models it) draws nothing and spins down under back-emf braking:
its ESC reports that falling speed, then 0.

Randomness comes from the Generator passed in; same seed and same calls -> same frames.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from autopilot.msg.power import EscStatus
from sim.plant import PlantState
from sim.vehicle_params import VehicleParams

RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)
N_ESC = 6


@dataclass(frozen=True, slots=True)
class EscTelemetryParams:
    """Error model of the ESC telemetry (rev/min and A)."""

    rpm_noise: float = 20.0
    """White noise sigma of one speed report (~0.3 % at hover, ~5900 rev/min)."""
    rpm_lsb: float = 100.0 / 7.0
    """Speed resolution: eRPM / 100 over 7 pole pairs."""
    min_rpm: float = 200.0
    """Below this the ESC detects no commutation and reports 0."""
    current_noise_a: float = 0.1
    current_lsb_a: float = 0.01

    def __post_init__(self) -> None:
        for name in ("rpm_noise", "rpm_lsb", "min_rpm", "current_noise_a", "current_lsb_a"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"EscTelemetryParams.{name} must be >= 0, got {v!r}")


# the frame is built without the frozen __init__'s per-field object.__setattr__ (50 Hz)
_new = object.__new__
_SET_T, _SET_RPM, _SET_A = (getattr(EscStatus, f.name).__set__ for f in fields(EscStatus))


class EscTelemetry:
    """Six ESCs reading the plant's rotors; nothing reads a clock.

    ``sample`` runs at the ESC telemetry rate in the vehicle's tick, so it works in ADC
    counts with its constants premultiplied (~3 us for the six)."""

    __slots__ = ("_buf", "_i", "_k", "_rng", "params")

    def __init__(
        self, params: EscTelemetryParams, vehicle: VehicleParams, rng: np.random.Generator
    ) -> None:
        self.params = params
        p = params
        # rpm counts per rad/s, noise in counts, the count, the slowest speed seen (rad/s),
        # Kv, 1 / R_m, current noise in counts, the current count
        rpm_lsb = p.rpm_lsb if p.rpm_lsb > 0.0 else 1e-9
        a_lsb = p.current_lsb_a if p.current_lsb_a > 0.0 else 1e-9
        self._k = (
            RAD_S_TO_RPM / rpm_lsb,
            p.rpm_noise / rpm_lsb,
            rpm_lsb,
            p.min_rpm / RAD_S_TO_RPM,
            vehicle.motor_kv_v_s,
            1.0 / (vehicle.motor_resistance_ohm * a_lsb),
            p.current_noise_a / a_lsb,
            a_lsb,
        )
        self._rng = rng
        self._buf: list[float] = []
        self._i = 0

    def sample(
        self, s: PlantState, duty: Sequence[float], failed_mask: int, time_us: int
    ) -> EscStatus:
        """The six ESCs' report of state ``s`` driven by ``duty`` (the commanded duties;
        motors in ``failed_mask`` get none)."""
        i = self._i
        buf = self._buf
        if i + 2 * N_ESC > len(buf):
            buf = self._buf = self._rng.standard_normal(1020).tolist()
            i = 0
        self._i = i + 2 * N_ESC
        k_rpm, sd_rpm, lsb_rpm, w_min, kv, k_amp, sd_amp, lsb_amp = self._k
        v = s.battery_voltage_v
        rotors = s.rotor_rad_s
        w0, w1, w2, w3, w4, w5 = rotors
        n0, n1, n2, n3, n4, n5, m0, m1, m2, m3, m4, m5 = buf[i : i + 12]
        d0, d1, d2, d3, d4, d5 = duty
        # written out for the six (a loop or comprehension costs twice as much)
        rpm: tuple[float, ...] = (
            round(w0 * k_rpm + sd_rpm * n0) * lsb_rpm if w0 >= w_min else 0.0,
            round(w1 * k_rpm + sd_rpm * n1) * lsb_rpm if w1 >= w_min else 0.0,
            round(w2 * k_rpm + sd_rpm * n2) * lsb_rpm if w2 >= w_min else 0.0,
            round(w3 * k_rpm + sd_rpm * n3) * lsb_rpm if w3 >= w_min else 0.0,
            round(w4 * k_rpm + sd_rpm * n4) * lsb_rpm if w4 >= w_min else 0.0,
            round(w5 * k_rpm + sd_rpm * n5) * lsb_rpm if w5 >= w_min else 0.0,
        )
        amps: tuple[float, ...] = (
            round(d0 * (d0 * v - kv * w0) * k_amp + sd_amp * m0) * lsb_amp if d0 > 0.0 else 0.0,
            round(d1 * (d1 * v - kv * w1) * k_amp + sd_amp * m1) * lsb_amp if d1 > 0.0 else 0.0,
            round(d2 * (d2 * v - kv * w2) * k_amp + sd_amp * m2) * lsb_amp if d2 > 0.0 else 0.0,
            round(d3 * (d3 * v - kv * w3) * k_amp + sd_amp * m3) * lsb_amp if d3 > 0.0 else 0.0,
            round(d4 * (d4 * v - kv * w4) * k_amp + sd_amp * m4) * lsb_amp if d4 > 0.0 else 0.0,
            round(d5 * (d5 * v - kv * w5) * k_amp + sd_amp * m5) * lsb_amp if d5 > 0.0 else 0.0,
        )
        if min(rpm) < 0.0:  # noise below a crawling rotor's speed: 0
            rpm = tuple([r if r > 0.0 else 0.0 for r in rpm])
        if failed_mask or min(amps) < 0.0 or max(duty) > 1.0:
            amps = self._clamped(amps, rotors, duty, v, failed_mask, buf[i + 6 : i + 12])
        out = _new(EscStatus)
        _SET_T(out, time_us)
        _SET_RPM(out, rpm)
        _SET_A(out, amps)
        return out

    def _clamped(
        self,
        amps: tuple[float, ...],
        rotors: Sequence[float],
        duty: Sequence[float],
        v: float,
        failed_mask: int,
        noise: Sequence[float],
    ) -> tuple[float, ...]:
        """The rare cases: a duty above 1 (the ESC saturates), no regeneration reported
        (>= 0 A), no power to a failed motor."""
        _, _, _, _, kv, k_amp, sd_amp, lsb_amp = self._k
        out = list(amps)
        for k in range(N_ESC):
            d = duty[k]
            if failed_mask >> k & 1:
                out[k] = 0.0
            elif d > 1.0:
                out[k] = round((v - kv * rotors[k]) * k_amp + sd_amp * noise[k]) * lsb_amp
            if out[k] < 0.0:
                out[k] = 0.0
        return tuple(out)
