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


class EscTelemetry:
    """Six ESCs reading the plant's rotors; nothing reads a clock."""

    __slots__ = ("_buf", "_i", "_inv_rm", "_kv", "_rng", "params")

    def __init__(
        self, params: EscTelemetryParams, vehicle: VehicleParams, rng: np.random.Generator
    ) -> None:
        self.params = params
        self._kv = vehicle.motor_kv_v_s
        self._inv_rm = 1.0 / vehicle.motor_resistance_ohm
        self._rng = rng
        self._buf: list[float] = []
        self._i = 0

    def sample(
        self, s: PlantState, duty: Sequence[float], failed_mask: int, time_us: int
    ) -> EscStatus:
        """The six ESCs' report of state ``s`` driven by ``duty`` (the commanded duties;
        motors in ``failed_mask`` get none)."""
        i = self._i
        if i + 2 * N_ESC > len(self._buf):
            self._buf = self._rng.standard_normal(1024).tolist()
            i = 0
        self._i = i + 2 * N_ESC
        buf = self._buf
        p = self.params
        rpm_lsb, rpm_sd, rpm_min = p.rpm_lsb, p.rpm_noise, p.min_rpm
        a_lsb, a_sd = p.current_lsb_a, p.current_noise_a
        v = s.battery_voltage_v
        kv, inv_rm = self._kv, self._inv_rm
        rpm = [0.0] * N_ESC
        amps = [0.0] * N_ESC
        for k, w in enumerate(s.rotor_rad_s):
            r = w * RAD_S_TO_RPM
            if r >= rpm_min:
                r = round((r + rpm_sd * buf[i + k]) / rpm_lsb) * rpm_lsb
                rpm[k] = r if r > 0.0 else 0.0
            if failed_mask >> k & 1:
                continue
            d = duty[k]
            if not d > 0.0:
                continue  # an idle ESC drives nothing and reports 0 A
            if d > 1.0:
                d = 1.0
            a = d * (d * v - kv * w) * inv_rm + a_sd * buf[i + N_ESC + k]
            if a > 0.0:
                amps[k] = round(a / a_lsb) * a_lsb
        return EscStatus(time_us, tuple(rpm), tuple(amps))  # type: ignore[arg-type]
