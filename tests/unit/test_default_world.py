"""The defaults as PX4 SITL's (issue 10, part 1): MAVSDK-Python's own ``do_orbit.py`` flown
in-process on ``VehicleConfig()``'s world and receiver keeps a healthy multi-constellation
fix all through the orbit, and the closing return to launch is accepted.

The example orbits 10 m round (47.398036222362471, 8.5450146439425509), ~33 m north and
~44 m west of home (~55 m NW), at the vehicle's current AMSL altitude; before issue 10 the
orbit crossed the default world's 40 m tower, the GPS-only receiver dropped to 0 satellites
and the vehicle failed safe to LAND.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mav

from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from tests.unit.inproc_gcs import Gcs

ARM, TAKEOFF, RTL = 400, 22, 20
DO_ORBIT = 34
FRAME_GLOBAL_RELATIVE_ALT_INT = 3  # what MAVSDK's do_orbit leaves in COMMAND_INT.frame
ORBIT_CENTRE_DEG = (47.398036222362471, 8.5450146439425509)
MAV_RESULT_ACCEPTED = 0


def test_mavsdk_do_orbit_flies_on_the_defaults_with_16_or_more_satellites() -> None:
    v = Vehicle(VehicleConfig(links=1))
    assert v.world.scenario.obstacles == ()
    gcs = Gcs(v)
    gcs.param_set("MIS_TAKEOFF_ALT", 10.0)
    assert gcs.fly(30.0, until=lambda: v.commander.arming_refusal(v.estimate, v.now_us) is None)
    assert gcs.command(ARM, 1.0) == MAV_RESULT_ACCEPTED
    assert gcs.command(TAKEOFF) == MAV_RESULT_ACCEPTED
    assert gcs.fly(40.0, until=lambda: v.commander.mode.name == "LOITER")
    gcs.fly(3.0)
    home = v.config.home
    centre_ne = home.to_ned(*ORBIT_CENTRE_DEG, home.alt_m)[:2]
    assert 50.0 < math.hypot(*centre_ne) < 60.0 and centre_ne[0] > 0.0 > centre_ne[1]
    alt_amsl = home.alt_m - v.estimate.pos_ned_m[2]  # the example's "current altitude"
    lat, lon = ORBIT_CENTRE_DEG
    gcs.send(
        mav.MAVLink_command_int_message(
            1, 1, FRAME_GLOBAL_RELATIVE_ALT_INT, DO_ORBIT, 0, 1,
            10.0, 2.0, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), alt_amsl,
        )
    )  # fmt: skip
    acks = [m for m in gcs.read() if m.get_type() == "COMMAND_ACK" and m.command == DO_ORBIT]
    assert acks and acks[0].result == MAV_RESULT_ACCEPTED
    sats: list[int] = []
    radii: list[float] = []
    for _ in range(60 * 50):  # the example orbits for 60 s (the step is one outer tick)
        gcs.step()
        fix = v.gnss
        sats.append(fix.satellites if fix is not None and fix.fix_type >= 3 else 0)
        n, e, _ = v.plant.pos_ned_m
        radii.append(math.hypot(n - centre_ne[0], e - centre_ne[1]))
    assert gcs.failsafe_texts() == []
    assert v.commander.mode.name == "ORBIT"
    # four constellations in open sky: ~9 GPS + ~7 Galileo + ~7 GLONASS + ~7 BeiDou
    assert min(sats) >= 16, min(sats)
    late = radii[len(radii) // 2 :]  # after the approach
    assert max(abs(r - 10.0) for r in late) < 1.0
    assert gcs.command(RTL) == MAV_RESULT_ACCEPTED  # "no global position" before issue 10
    assert gcs.fly(120.0, until=lambda: not gcs.armed)
    n, e, _ = v.plant.pos_ned_m
    assert math.hypot(n, e) < 3.0
