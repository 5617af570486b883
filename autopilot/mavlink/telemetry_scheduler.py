"""Per-link telemetry rates on sim time, changed by SET_MESSAGE_INTERVAL.

Defaults follow PX4's stream set for an API/onboard link, scaled to what MAVSDK's
telemetry plugin reads. A client changes one stream with MAV_CMD_SET_MESSAGE_INTERVAL
(p2 interval µs, -1 = off, 0 = back to default) and reads it with GET_MESSAGE_INTERVAL;
:func:`request_interval` holds the rules a peer's request must pass first.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Final

from pymavlink.dialects.v20 import common as mavlink2

US_PER_S: Final = 1_000_000
MIN_INTERVAL_US: Final = 1_000  # at most 1 kHz per stream
MAX_INTERVAL_US: Final = 2**31 - 1  # MESSAGE_INTERVAL.interval_us is an int32

# msg id -> default rate in Hz (PX4 "onboard"-like, trimmed to what this vehicle has)
DEFAULT_RATES_HZ: dict[int, float] = {
    mavlink2.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink2.MAVLINK_MSG_ID_SYS_STATUS: 5.0,
    mavlink2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE: 20.0,
    mavlink2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 20.0,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 20.0,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 20.0,
    mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    mavlink2.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    mavlink2.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    mavlink2.MAVLINK_MSG_ID_ALTITUDE: 10.0,
    mavlink2.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    mavlink2.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 1.0,
    mavlink2.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    mavlink2.MAVLINK_MSG_ID_WIND_COV: 1.0,
    mavlink2.MAVLINK_MSG_ID_GIMBAL_MANAGER_STATUS: 5.0,  # gimbal_manager.py
    mavlink2.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: 5.0,
}


def request_interval(
    scheduler: TelemetryScheduler, msg_id: int, interval_us: float, streams: Collection[int]
) -> int:
    """A peer's MAV_CMD_SET_MESSAGE_INTERVAL, as PX4's ``set_message_interval``: refused
    (DENIED) for HEARTBEAT at any interval, so no sender can silence or flood the link's
    1 Hz heartbeat, and for ids that are not among ``streams`` (COMMAND_LONG,
    PARAM_VALUE, ...: PX4 refuses ids without a stream of that name). PX4 answers FAILED
    for both; DENIED is what the spec names for "not allowed". Otherwise ``set_interval``.
    (The vehicle itself may still use ``set_interval`` on any id.)"""
    if msg_id == mavlink2.MAVLINK_MSG_ID_HEARTBEAT or msg_id not in streams:
        return mavlink2.MAV_RESULT_DENIED
    return scheduler.set_interval(msg_id, interval_us)


def _period_us(rate_hz: float) -> int:
    return max(MIN_INTERVAL_US, round(US_PER_S / rate_hz))


class TelemetryScheduler:
    """Which streams are due at a sim time; each stream keeps its own phase."""

    __slots__ = ("_defaults_us", "_intervals_us", "_next_us")

    def __init__(self, defaults_hz: dict[int, float] | None = None) -> None:
        rates = DEFAULT_RATES_HZ if defaults_hz is None else defaults_hz
        self._defaults_us: dict[int, int] = {k: _period_us(v) for k, v in rates.items() if v > 0}
        self._intervals_us: dict[int, int] = dict(self._defaults_us)
        self._next_us: dict[int, int] = {}

    def interval_us(self, msg_id: int) -> int:
        """Current interval as MESSAGE_INTERVAL reports it: -1 when not streamed."""
        return self._intervals_us.get(msg_id, -1)

    def set_interval(self, msg_id: int, interval_us: float) -> int:
        """Apply SET_MESSAGE_INTERVAL; returns the MAV_RESULT to ACK with."""
        if msg_id not in mavlink2.mavlink_map:
            return mavlink2.MAV_RESULT_DENIED
        if interval_us != interval_us:  # NaN
            return mavlink2.MAV_RESULT_DENIED
        if not -1.0 <= interval_us <= MAX_INTERVAL_US:
            return mavlink2.MAV_RESULT_DENIED  # MESSAGE_INTERVAL carries an int32
        iv = int(interval_us)
        if iv == -1:
            self._intervals_us.pop(msg_id, None)
            self._next_us.pop(msg_id, None)
        elif iv == 0:
            if msg_id in self._defaults_us:
                self._intervals_us[msg_id] = self._defaults_us[msg_id]
            else:
                self._intervals_us.pop(msg_id, None)
                self._next_us.pop(msg_id, None)
        elif iv > 0:
            self._intervals_us[msg_id] = max(MIN_INTERVAL_US, iv)
            self._next_us.pop(msg_id, None)  # new rate starts now
        else:
            return mavlink2.MAV_RESULT_DENIED
        return mavlink2.MAV_RESULT_ACCEPTED

    def due(self, sim_us: int) -> list[int]:
        """Message ids due at ``sim_us``; a stream that fell behind skips, never bursts."""
        out: list[int] = []
        nxt = self._next_us
        for msg_id, period in self._intervals_us.items():
            t = nxt.get(msg_id)
            if t is None or sim_us >= t:
                out.append(msg_id)
                t = sim_us + period if t is None else t + period
                if t <= sim_us:
                    t = sim_us + period
                nxt[msg_id] = t
        return out

    def next_due_us(self, sim_us: int) -> int:
        """Sim time of the next due stream (``sim_us`` if one is due or never sent)."""
        best = sim_us + US_PER_S
        for msg_id in self._intervals_us:
            t = self._next_us.get(msg_id, sim_us)
            if t < best:
                best = t
        return max(best, sim_us)
