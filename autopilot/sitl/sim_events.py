"""Events that happen to the world at given sim times: failures, wind changes, GNSS outages.

A test schedules them (``hexsitl run --events FILE`` for a process, the harness's
``InProcessVehicle.schedule`` in-process); the runner calls :meth:`EventSchedule.apply_due`
once per loop and the schedule keeps its next due time in a plain attribute, so an empty or
idle schedule costs one integer comparison. Effects go through the simulator's adapters
(the fault adapter, the wind model): the flight stack learns of them only from its
sensors, as it would of a real failure. Failures here bypass the stack's SYS_FAILURE_EN
gate on purpose: the world fails, nobody commanded it.

The TOML file is a list of ``[[event]]`` tables, each with ``at_s`` (sim seconds) and one
``kind``::

    [[event]]
    at_s = 20.0
    kind = "failure"       # unit: gyro accel mag baro gps battery motor; type: off stuck ...
    unit = "motor"
    type = "off"
    instance = 3

    [[event]]
    at_s = 30.0
    kind = "wind"          # the new mean wind (and optionally turbulence and gusts)
    speed_m_s = 8.0
    from_deg = 270.0

    [[event]]
    at_s = 40.0
    kind = "gnss_outage"   # GPS off now, back duration_s later
    duration_s = 10.0
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from autopilot.lib.clock import US_PER_S
from autopilot.msg import fault
from sim.wind import WindModel, scenario_wind_params

if TYPE_CHECKING:
    from autopilot.sitl.vehicle import Vehicle

FAILURE_UNITS: dict[str, int] = {
    "gyro": fault.FAILURE_UNIT_SENSOR_GYRO,
    "accel": fault.FAILURE_UNIT_SENSOR_ACCEL,
    "mag": fault.FAILURE_UNIT_SENSOR_MAG,
    "baro": fault.FAILURE_UNIT_SENSOR_BARO,
    "gps": fault.FAILURE_UNIT_SENSOR_GPS,
    "battery": fault.FAILURE_UNIT_SYSTEM_BATTERY,
    "motor": fault.FAILURE_UNIT_SYSTEM_MOTOR,
}
FAILURE_TYPES: dict[str, int] = {
    "ok": fault.FAILURE_TYPE_OK,
    "off": fault.FAILURE_TYPE_OFF,
    "stuck": fault.FAILURE_TYPE_STUCK,
    "garbage": fault.FAILURE_TYPE_GARBAGE,
    "wrong": fault.FAILURE_TYPE_WRONG,
    "slow": fault.FAILURE_TYPE_SLOW,
    "delayed": fault.FAILURE_TYPE_DELAYED,
    "intermittent": fault.FAILURE_TYPE_INTERMITTENT,
}
KINDS = ("failure", "wind", "gnss_outage")
_WIND_RNG_TAG = 421  # a wind change draws its turbulence and gusts from [seed, 421, index]


class EventError(ValueError):
    """A bad events file or event: the message names the event and the field."""


@dataclass(frozen=True, slots=True)
class FailureEvent:
    """A unit fails (or recovers, ``failure_type`` "ok") at ``at_us``; MAVLink's numbers."""

    at_us: int
    unit: int
    failure_type: int
    instance: int = 0


@dataclass(frozen=True, slots=True)
class WindEvent:
    """The mean wind becomes ``speed_m_s`` from ``from_deg`` (clockwise from north)."""

    at_us: int
    speed_m_s: float
    from_deg: float
    w20_m_s: float = 0.0
    gust_m_s: float = 0.0
    gust_interval_s: float = 0.0


@dataclass(frozen=True, slots=True)
class GnssOutageEvent:
    """Every GNSS receiver output stops at ``at_us`` for ``duration_us``."""

    at_us: int
    duration_us: int


SimEvent = FailureEvent | WindEvent | GnssOutageEvent


def _expand(events: tuple[SimEvent, ...]) -> list[FailureEvent | WindEvent]:
    """An outage is a GPS "off" and a GPS "ok" failure; sorted stably by time."""
    out: list[FailureEvent | WindEvent] = []
    for e in events:
        if isinstance(e, GnssOutageEvent):
            gps = fault.FAILURE_UNIT_SENSOR_GPS
            out.append(FailureEvent(e.at_us, gps, fault.FAILURE_TYPE_OFF))
            out.append(FailureEvent(e.at_us + e.duration_us, gps, fault.FAILURE_TYPE_OK))
        else:
            out.append(e)
    return sorted(out, key=lambda e: e.at_us)


class EventSchedule:
    """The pending events of one vehicle, applied in time order."""

    __slots__ = ("_pending", "_seed", "applied", "next_us")

    def __init__(self, events: tuple[SimEvent, ...] = (), seed: int = 0) -> None:
        self._pending = _expand(events)
        self._seed = seed
        self.applied: list[tuple[int, SimEvent, bool]] = []
        """(sim µs, event, whether the simulator could produce it), in order applied."""
        self.next_us: int | float = self._pending[0].at_us if self._pending else math.inf
        """When the next event is due (inf: none): the runner's cheap check."""

    def add(self, event: SimEvent) -> None:
        self._pending = _expand((*self._pending, event))
        self.next_us = self._pending[0].at_us

    def apply_due(self, vehicle: Vehicle) -> None:
        """Apply every event due at ``vehicle.now_us``."""
        now = vehicle.now_us
        while self._pending and self._pending[0].at_us <= now:
            e = self._pending.pop(0)
            self.applied.append((now, e, self._apply(vehicle, e)))
        self.next_us = self._pending[0].at_us if self._pending else math.inf

    def _apply(self, vehicle: Vehicle, e: FailureEvent | WindEvent) -> bool:
        if isinstance(e, FailureEvent):
            return vehicle.failures.inject(e.unit, e.failure_type, e.instance)
        rng = np.random.default_rng([self._seed, _WIND_RNG_TAG, len(self.applied)])
        wp = scenario_wind_params(
            e.speed_m_s, e.from_deg, e.w20_m_s, e.gust_m_s, e.gust_interval_s, rng
        )
        vehicle.set_wind(WindModel(wp, rng), wp.turbulence_w20_m_s > 0.0 or bool(wp.gusts))
        return True


def _number(t: dict[str, Any], key: str, where: str, default: float | None = None) -> float:
    v = t.get(key, default)
    if v is None:
        raise EventError(f"{where}: missing {key}")
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise EventError(f"{where}.{key}: {v!r} is not a finite number")
    return float(v)


def _name(t: dict[str, Any], key: str, table: dict[str, int], where: str) -> int:
    v = t.get(key)
    if v not in table:
        raise EventError(f"{where}.{key}: {v!r} is not one of {', '.join(table)}")
    return table[v]


def event_from_mapping(t: dict[str, Any], where: str = "event") -> SimEvent:
    """One event from its TOML table (see the module docstring)."""
    at_s = _number(t, "at_s", where)
    if at_s < 0:
        raise EventError(f"{where}.at_s: {at_s:g} must be >= 0")
    at_us = round(at_s * US_PER_S)
    kind = t.get("kind")
    known = {"at_s", "kind"}
    ev: SimEvent
    if kind == "failure":
        known |= {"unit", "type", "instance"}
        instance = _number(t, "instance", where, 0)
        if instance < 0 or instance != int(instance):
            raise EventError(f"{where}.instance: {instance:g} is not an index >= 0")
        ev = FailureEvent(
            at_us,
            _name(t, "unit", FAILURE_UNITS, where),
            _name(t, "type", FAILURE_TYPES, where),
            int(instance),
        )
    elif kind == "wind":
        known |= {"speed_m_s", "from_deg", "w20_m_s", "gust_m_s", "gust_interval_s"}
        vals = [
            _number(t, k, where, d)
            for k, d in (("speed_m_s", None), ("from_deg", 0.0), ("w20_m_s", 0.0),
                         ("gust_m_s", 0.0), ("gust_interval_s", 0.0))
        ]  # fmt: skip
        for k, v in zip(("speed_m_s", "w20_m_s", "gust_m_s", "gust_interval_s"),
                        (vals[0], *vals[2:]), strict=True):  # fmt: skip
            if v < 0:
                raise EventError(f"{where}.{k}: {v:g} must be >= 0")
        ev = WindEvent(at_us, *vals)
    elif kind == "gnss_outage":
        known |= {"duration_s"}
        d = _number(t, "duration_s", where)
        if d <= 0:
            raise EventError(f"{where}.duration_s: {d:g} must be > 0")
        ev = GnssOutageEvent(at_us, round(d * US_PER_S))
    else:
        raise EventError(f"{where}.kind: {kind!r} is not one of {', '.join(KINDS)}")
    extra = sorted(set(t) - known)
    if extra:
        raise EventError(f"{where}.{extra[0]}: unknown field for kind {kind!r}")
    return ev


def load_events(path: Path) -> tuple[SimEvent, ...]:
    """The events of a TOML file; EventError names the file, the event and the field."""
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise EventError(f"{path}: {exc}") from None
    tables = data.get("event", [])
    extra = sorted(set(data) - {"event"})
    if extra:
        raise EventError(f"{path}: unknown top-level key {extra[0]!r} (expected [[event]])")
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise EventError(f"{path}: event must be a list of tables ([[event]])")
    return tuple(event_from_mapping(t, f"{path}: event[{i}]") for i, t in enumerate(tables))
