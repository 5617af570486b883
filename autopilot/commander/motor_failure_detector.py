"""Autopilot-side motor failure detection from ESC telemetry, and what it asks for next.

A real ESC reports its motor's speed (eRPM). A motor that is commanded well above idle but
turns far slower than that command should make it turn, for longer than a spin-up could
explain, has failed (PX4's FailureDetector does the same on ESC current/telemetry with
FD_ACT_MOT_THR and FD_ACT_MOT_TOUT). The detector then tells the allocation to do without
that rotor (PX4: CA_FAILURE_MODE = 1 removes the first failed motor from the effectiveness
matrix) and raises ``land_requested`` for the commander (PX4: COM_ACT_FAIL_ACT = land).

Expected speed for duty d at battery voltage V is the motor's steady state
a Ω² + Kv Ω = d V with a = R kQ / Kt (the mixer's own model, control.mixer). Failures latch
until disarm, as in PX4: a motor that stutters back to life is not trusted again in flight.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

from autopilot.control.mixer import N_ROTORS, MixerGeometry
from autopilot.msg.power import EscStatus
from autopilot.params.registry import ParamDef, ParamStore

PARAMS: tuple[ParamDef, ...] = (
    ParamDef("FD_ACT_EN", 1, 0, 1, "", "Detect motor failures from ESC telemetry (1 = on)"),
    ParamDef(
        "FD_ACT_MOT_THR",
        0.2,
        0.0,
        1.0,
        "norm",
        "Duty above which a motor must be turning for the failure check to apply",
    ),
    ParamDef(
        "FD_ACT_MOT_TOUT",
        80,
        10,
        10_000,
        "ms",
        "How long a motor may lag its command before it is declared failed",
    ),
)
"""Registered through autopilot/params/groups.py; the detector reads them when present."""

_STOPPED = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

SPEED_FRACTION: Final = 0.35
"""A motor below this fraction of the speed its duty should give is "not turning".
A healthy rotor spinning up from idle to full duty passes 35 % of its target within ~30 ms
in this airframe's motor model, well inside FD_ACT_MOT_TOUT."""


class MotorFailureDetector:
    """Watches six ESC speeds against their commands; latches a failed-motor mask."""

    __slots__ = (
        "_a",
        "_enabled",
        "_inv_rpm_k",
        "_kv",
        "_since_us",
        "_thr",
        "_timeout_us",
        "_timing",
        "detected_at_us",
        "land_requested",
        "mask",
    )

    def __init__(self, geometry: MixerGeometry, params: ParamStore | None = None) -> None:
        self._a = geometry.motor_resistance_ohm * geometry.kq_nm_s2 / geometry.motor_kt_nm_a
        self._kv = geometry.motor_kv_v_s
        self._inv_rpm_k = 2.0 * self._a * 2.0 * math.pi / 60.0 / SPEED_FRACTION
        """x per rev/min in :meth:`on_esc_status`."""
        self._enabled = True
        self._thr = 0.2
        self._timeout_us = 80_000
        if params is not None:
            if "FD_ACT_EN" in params:
                self._enabled = params.get_int("FD_ACT_EN") == 1
            if "FD_ACT_MOT_THR" in params:
                self._thr = params.get("FD_ACT_MOT_THR")
            if "FD_ACT_MOT_TOUT" in params:
                self._timeout_us = round(params.get("FD_ACT_MOT_TOUT") * 1000.0)
        self._since_us: list[int] = [-1] * N_ROTORS
        self._timing = False
        """A lag timer runs (some ``_since_us`` >= 0): :meth:`on_esc_status` takes its loop."""
        self.mask = 0
        """Failed motors (bit i = motor i+1), for ControlCascade.failed_motor_mask."""
        self.detected_at_us = -1
        """Sim time of the first detection (-1: none)."""
        self.land_requested = False
        """True from the first detection while armed until disarm: the commander should
        land (PX4 COM_ACT_FAIL_ACT = 2); see :meth:`acknowledge`."""

    def reset(self) -> None:
        """Disarmed: forget everything (PX4 clears motor failures on disarm)."""
        self.mask = 0
        self.detected_at_us = -1
        self.land_requested = False
        since = self._since_us
        for i in range(N_ROTORS):
            since[i] = -1
        self._timing = False

    def acknowledge(self) -> None:
        """The commander has acted on ``land_requested``."""
        self.land_requested = False

    def expected_speed_rad_s(self, duty: float, battery_voltage_v: float) -> float:
        """Steady speed for ``duty``: Ω = (−Kv + √(Kv² + 4 a d V)) / (2a)."""
        a, kv = self._a, self._kv
        dv = duty * battery_voltage_v
        if not dv > 0.0:
            return 0.0
        return (-kv + math.sqrt(kv * kv + 4.0 * a * dv)) / (2.0 * a)

    def on_esc_status(
        self, esc: EscStatus, duty: Sequence[float], battery_voltage_v: float, armed: bool
    ) -> int:
        """One ESC telemetry frame (rev/min, reported after ``duty`` was applied) -> mask.

        The same test as :meth:`update`, inlined and without the square root: it runs on
        every frame (50 Hz) in the vehicle's tick. With x = rpm / (SPEED_FRACTION x 60 /
        (2 pi) / (2a)), i.e. x = 2a Omega / SPEED_FRACTION, the motor lags when
        x < -Kv + sqrt(Kv^2 + 4 a d V), i.e. (x >= 0) when x (x + 2 Kv) < 4 a d V."""
        if not armed or not self._enabled:
            return self.update(esc.time_us, _STOPPED, duty, battery_voltage_v, armed)
        a4v = 4.0 * self._a * battery_voltage_v
        kv2 = 2.0 * self._kv
        inv_k = self._inv_rpm_k
        thr = self._thr
        r0, r1, r2, r3, r4, r5 = esc.rpm
        d0, d1, d2, d3, d4, d5 = duty
        x0, x1, x2, x3 = r0 * inv_k, r1 * inv_k, r2 * inv_k, r3 * inv_k
        x4, x5 = r4 * inv_k, r5 * inv_k
        if not self._timing and not (
            (d0 > thr and x0 * (x0 + kv2) < a4v * d0)
            or (d1 > thr and x1 * (x1 + kv2) < a4v * d1)
            or (d2 > thr and x2 * (x2 + kv2) < a4v * d2)
            or (d3 > thr and x3 * (x3 + kv2) < a4v * d3)
            or (d4 > thr and x4 * (x4 + kv2) < a4v * d4)
            or (d5 > thr and x5 * (x5 + kv2) < a4v * d5)
        ):
            return self.mask  # the usual frame: every motor turns as commanded, no timer runs
        mask = self.mask
        since = self._since_us
        now_us = esc.time_us
        timing = False
        for i, (r, d) in enumerate(zip(esc.rpm, duty, strict=True)):
            x = r * inv_k
            if d > thr and x * (x + kv2) < a4v * d and not mask >> i & 1:
                if since[i] < 0:
                    since[i] = now_us
                    timing = True
                elif now_us - since[i] >= self._timeout_us:
                    self.mask |= 1 << i
                    if self.detected_at_us < 0:
                        self.detected_at_us = now_us
                    self.land_requested = True
                    since[i] = -1
                else:
                    timing = True
            elif since[i] >= 0:
                since[i] = -1
        self._timing = timing
        return self.mask

    def update(
        self,
        now_us: int,
        esc_speed_rad_s: Sequence[float],
        duty: Sequence[float],
        battery_voltage_v: float,
        armed: bool,
    ) -> int:
        """One ESC telemetry sample (speeds after ``duty`` was applied) -> failed mask."""
        if not armed:
            if self.mask or self.land_requested:
                self.reset()
            return 0
        if not self._enabled:
            return self.mask
        thr = self._thr
        since = self._since_us
        for i in range(N_ROTORS):
            bit = 1 << i
            if self.mask & bit:
                continue
            d = duty[i]
            lagging = d > thr and esc_speed_rad_s[i] < SPEED_FRACTION * self.expected_speed_rad_s(
                d, battery_voltage_v
            )
            if not lagging:
                since[i] = -1
                continue
            if since[i] < 0:
                since[i] = now_us
            elif now_us - since[i] >= self._timeout_us:
                self.mask |= bit
                if self.detected_at_us < 0:
                    self.detected_at_us = now_us
                self.land_requested = True
        self._timing = max(since) >= 0
        return self.mask
