"""Events at sim times, built by name and written as the ``hexsitl run --events`` TOML.

The event types and their effects live in :mod:`autopilot.sitl.sim_events` (the runner
applies them); these are the friendly constructors a test uses, in seconds and names.
"""

from __future__ import annotations

from pathlib import Path

from autopilot.lib.clock import US_PER_S
from autopilot.sitl.sim_events import (
    FAILURE_TYPES,
    FAILURE_UNITS,
    EventError,
    FailureEvent,
    GnssOutageEvent,
    SimEvent,
    WindEvent,
)

__all__ = ["failure", "gnss_outage", "wind", "write_events"]

_UNIT_NAMES = {v: k for k, v in FAILURE_UNITS.items()}
_TYPE_NAMES = {v: k for k, v in FAILURE_TYPES.items()}


def _at_us(at_s: float) -> int:
    if not at_s >= 0:
        raise EventError(f"at_s: {at_s!r} must be >= 0")
    return round(at_s * US_PER_S)


def failure(at_s: float, unit: str, failure_type: str = "off", instance: int = 0) -> FailureEvent:
    """``unit`` (gyro accel mag baro gps battery motor) fails as ``failure_type`` (off stuck
    garbage wrong slow delayed intermittent; "ok" clears it) at ``at_s`` sim seconds;
    ``instance`` 0 is every instance, 1.. one of them (motor 3 is 3), as PX4's."""
    if unit not in FAILURE_UNITS:
        raise EventError(f"unit: {unit!r} is not one of {', '.join(FAILURE_UNITS)}")
    if failure_type not in FAILURE_TYPES:
        raise EventError(f"type: {failure_type!r} is not one of {', '.join(FAILURE_TYPES)}")
    return FailureEvent(_at_us(at_s), FAILURE_UNITS[unit], FAILURE_TYPES[failure_type], instance)


def wind(
    at_s: float,
    speed_m_s: float,
    from_deg: float = 0.0,
    *,
    w20_m_s: float = 0.0,
    gust_m_s: float = 0.0,
    gust_interval_s: float = 0.0,
) -> WindEvent:
    """From ``at_s`` on, the mean wind is ``speed_m_s`` from ``from_deg`` (clockwise from
    north), with optional turbulence (wind speed at 20 ft) and gusts along it."""
    return WindEvent(_at_us(at_s), speed_m_s, from_deg, w20_m_s, gust_m_s, gust_interval_s)


def gnss_outage(at_s: float, duration_s: float) -> GnssOutageEvent:
    """No GNSS output from ``at_s`` for ``duration_s`` sim seconds."""
    if not duration_s > 0:
        raise EventError(f"duration_s: {duration_s!r} must be > 0")
    return GnssOutageEvent(_at_us(at_s), round(duration_s * US_PER_S))


def _table(e: SimEvent) -> list[str]:
    lines = ["[[event]]", f"at_s = {e.at_us / US_PER_S!r}"]
    if isinstance(e, FailureEvent):
        lines += [
            'kind = "failure"',
            f'unit = "{_UNIT_NAMES[e.unit]}"',
            f'type = "{_TYPE_NAMES[e.failure_type]}"',
            f"instance = {e.instance}",
        ]
    elif isinstance(e, WindEvent):
        lines += ['kind = "wind"'] + [
            f"{k} = {float(getattr(e, k))!r}"
            for k in ("speed_m_s", "from_deg", "w20_m_s", "gust_m_s", "gust_interval_s")
        ]
    else:
        lines += ['kind = "gnss_outage"', f"duration_s = {e.duration_us / US_PER_S!r}"]
    return lines


def write_events(path: Path, events: tuple[SimEvent, ...]) -> Path:
    """The ``--events`` TOML of ``events`` (read back by sim_events.load_events)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n\n".join("\n".join(_table(e)) for e in events) + "\n")
    return path
