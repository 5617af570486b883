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
from dataclasses import dataclass
from math import floor
from typing import Final

import numpy as np

from autopilot.msg.power import Esc6, EscStatus
from sim.plant import PlantState
from sim.vehicle_params import VehicleParams

RAD_S_TO_RPM: Final = 60.0 / (2.0 * math.pi)
N_ESC: Final = 6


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


class EscTelemetry:
    """Six ESCs reading the plant's rotors; nothing reads a clock.

    ``sample`` runs at the ESC telemetry rate in the vehicle's tick, so it works in ADC
    counts with its constants premultiplied (~2 us for the six)."""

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
        noise = buf[i : i + 12]
        n0, n1, n2, n3, n4, n5, m0, m1, m2, m3, m4, m5 = noise
        d0, d1, d2, d3, d4, d5 = duty
        # written out for the six, rounding with floor(x + 0.5) (a loop, a comprehension or
        # round() cost twice as much); the rare cases are redone one ESC at a time below
        rpm: Esc6 = (
            floor(w0 * k_rpm + sd_rpm * n0 + 0.5) * lsb_rpm,
            floor(w1 * k_rpm + sd_rpm * n1 + 0.5) * lsb_rpm,
            floor(w2 * k_rpm + sd_rpm * n2 + 0.5) * lsb_rpm,
            floor(w3 * k_rpm + sd_rpm * n3 + 0.5) * lsb_rpm,
            floor(w4 * k_rpm + sd_rpm * n4 + 0.5) * lsb_rpm,
            floor(w5 * k_rpm + sd_rpm * n5 + 0.5) * lsb_rpm,
        )
        amps: Esc6 = (
            floor(d0 * (d0 * v - kv * w0) * k_amp + sd_amp * m0 + 0.5) * lsb_amp,
            floor(d1 * (d1 * v - kv * w1) * k_amp + sd_amp * m1 + 0.5) * lsb_amp,
            floor(d2 * (d2 * v - kv * w2) * k_amp + sd_amp * m2 + 0.5) * lsb_amp,
            floor(d3 * (d3 * v - kv * w3) * k_amp + sd_amp * m3 + 0.5) * lsb_amp,
            floor(d4 * (d4 * v - kv * w4) * k_amp + sd_amp * m4 + 0.5) * lsb_amp,
            floor(d5 * (d5 * v - kv * w5) * k_amp + sd_amp * m5 + 0.5) * lsb_amp,
        )
        if (
            failed_mask
            or min(rotors) < w_min
            or min(duty) <= 0.0
            or max(duty) > 1.0
            or min(rpm) < 0.0
            or min(amps) < 0.0
        ):
            rpm, amps = self._one_by_one(rotors, duty, v, failed_mask, noise)
        return EscStatus(time_us, rpm, amps)

    def _one_by_one(
        self,
        rotors: Sequence[float],
        duty: Sequence[float],
        v: float,
        failed_mask: int,
        noise: Sequence[float],
    ) -> tuple[Esc6, Esc6]:
        """The frame with the rare cases: a rotor too slow to see (0 rpm), an idle ESC or
        a failed motor (no power: 0 A), a duty above 1 (the ESC saturates), no negative
        readings (no regeneration reported)."""
        k_rpm, sd_rpm, lsb_rpm, w_min, kv, k_amp, sd_amp, lsb_amp = self._k
        rpm = [0.0] * N_ESC
        amps = [0.0] * N_ESC
        for k in range(N_ESC):
            w = rotors[k]
            if w >= w_min:
                r = floor(w * k_rpm + sd_rpm * noise[k] + 0.5) * lsb_rpm
                rpm[k] = r if r > 0.0 else 0.0
            d = duty[k]
            if d > 0.0 and not failed_mask >> k & 1:
                d = d if d < 1.0 else 1.0
                a = floor(d * (d * v - kv * w) * k_amp + sd_amp * noise[N_ESC + k] + 0.5)
                amps[k] = a * lsb_amp if a > 0 else 0.0
        return (rpm[0], rpm[1], rpm[2], rpm[3], rpm[4], rpm[5]), (
            amps[0],
            amps[1],
            amps[2],
            amps[3],
            amps[4],
            amps[5],
        )
