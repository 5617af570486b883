"""HOME_POSITION goes out in the tick home is set, not at the next 0.5 Hz slot of its stream.

A client that connects before the vehicle has a home (MAVSDK listening while the SITL starts)
asked for HOME_POSITION too early to get one; its ``home_position_ok`` then waits for the
message. The vehicle announces a new or moved home to every link at once, as ArduPilot does.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from autopilot.sitl.vehicle import Vehicle, VehicleConfig

HOME_ID = mav.MAVLINK_MSG_ID_HOME_POSITION


def _fly(v: Vehicle, sim_s: float) -> list[tuple[int, mav.MAVLink_message]]:
    """Tick ``sim_s`` of sim time, taking the link's frames as the runner does; returns
    (sim_us, message) of every frame sent."""
    ep = v.links[0]
    parser = mav.MAVLink(None)
    out: list[tuple[int, mav.MAVLink_message]] = []
    end_us = v.now_us + round(sim_s * 1e6)
    while v.now_us < end_us:
        v.tick()
        if ep.wake_us <= v.now_us:
            for frame in ep.outgoing(v.now_us, 0):
                out.extend((v.now_us, m) for m in parser.parse_buffer(frame) or [])
    return out


def test_home_position_is_sent_in_the_outer_tick_home_is_set() -> None:
    v = Vehicle(VehicleConfig(links=1))
    sent: list[tuple[int, mav.MAVLink_message]] = []
    home_set_us = None
    while home_set_us is None and v.now_us < 30_000_000:
        sent += _fly(v, 0.02)
        if v.commander.home_valid:
            home_set_us = v.now_us
    assert home_set_us is not None, "no home within 30 s"
    homes = [t for t, m in sent if m.get_msgId() == HOME_ID]
    assert homes and home_set_us - 20_000 <= homes[0] <= home_set_us  # same 50 Hz tick
    first = next(m for _, m in sent if m.get_msgId() == HOME_ID)
    lat, lon, _ = v.commander.home_lat_deg, v.commander.home_lon_deg, v.commander.home_alt_m
    assert (first.latitude, first.longitude) == (round(lat * 1e7), round(lon * 1e7))


def test_an_unchanged_home_is_only_streamed_at_its_rate() -> None:
    v = Vehicle(VehicleConfig(links=1))
    while not v.commander.home_valid:
        _fly(v, 0.02)
    later = [t for t, m in _fly(v, 10.0) if m.get_msgId() == HOME_ID]
    assert 4 <= len(later) <= 6  # 0.5 Hz over 10 s: no announcement without a change
