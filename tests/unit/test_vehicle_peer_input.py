"""Whatever a client sends, the vehicle answers and keeps flying (no exception escapes).

Drives the whole in-process vehicle (endpoint -> commander -> cascade) with random but
well-formed commands and setpoints, as a misbehaving ground station would send them.
"""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from autopilot.sitl.vehicle import Vehicle, VehicleConfig

COMMANDS = [16, 20, 21, 22, 34, 176, 178, 179, 185, 192, 193, 246, 300, 400, 410, 420,
            510, 511, 512, 520, 2000, 31000]  # fmt: skip
FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=32),
    st.sampled_from([0.0, 1.0, -1.0, 21196.0, 4.0, 6.0, 1e9, -1e9]),
)

_VEHICLE = Vehicle(VehicleConfig(links=1))
_VEHICLE.run_for(2.0)
_GCS = mav.MAVLink(None, srcSystem=255, srcComponent=190)


def _send(msg: mav.MAVLink_message) -> None:
    _VEHICLE.receive(0, bytes(msg.pack(_GCS)), wall_us=_VEHICLE.now_us)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    cmd=st.sampled_from(COMMANDS),
    params=st.lists(FLOATS, min_size=7, max_size=7),
    as_int=st.booleans(),
    frame=st.sampled_from([0, 1, 3, 5, 6, 8, 11, 99]),
)
def test_random_commands_are_answered_and_the_vehicle_keeps_running(
    cmd: int, params: list[float], as_int: bool, frame: int
) -> None:
    if as_int:
        x = int(max(-(2**31), min(2**31 - 1, params[4] if math.isfinite(params[4]) else 0)))
        y = int(max(-(2**31), min(2**31 - 1, params[5] if math.isfinite(params[5]) else 0)))
        _send(mav.MAVLink_command_int_message(1, 1, frame, cmd, 0, 0, *params[:4], x, y,
                                              params[6]))  # fmt: skip
    else:
        _send(mav.MAVLink_command_long_message(1, 1, cmd, 0, *params))
    out = _VEHICLE.outgoing(0, _VEHICLE.now_us)
    acks = [
        m for f in out for m in (mav.MAVLink(None).parse_buffer(f) or [])
        if m.get_type() == "COMMAND_ACK" and m.command == cmd
    ]  # fmt: skip
    assert acks, f"no COMMAND_ACK for {cmd}"
    _VEHICLE.run_for(0.1)
    s = _VEHICLE.plant
    assert all(math.isfinite(v) for v in (*s.pos_ned_m, *s.vel_ned_m_s, *s.quat_wxyz))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(["local", "global", "attitude", "manual"]),
    vals=st.lists(FLOATS, min_size=12, max_size=12),
    mask=st.integers(0, 0xFFFF),
    frame=st.sampled_from([1, 7, 8, 9, 5, 6, 11, 42]),
)
def test_random_setpoints_never_break_the_vehicle(
    kind: str, vals: list[float], mask: int, frame: int
) -> None:
    if kind == "local":
        msg: mav.MAVLink_message = mav.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, frame, mask, *vals[:11]
        )
    elif kind == "global":
        msg = mav.MAVLink_set_position_target_global_int_message(
            0, 1, 1, frame, mask, 473977420, 85455940, *vals[:9]
        )
    elif kind == "attitude":
        msg = mav.MAVLink_set_attitude_target_message(
            0, 1, 1, mask & 0xFF, vals[:4], vals[4], vals[5], vals[6], vals[7]
        )
    else:
        ints = [int(max(-1000, min(1000, v))) if math.isfinite(v) else 0 for v in vals[:4]]
        msg = mav.MAVLink_manual_control_message(1, *ints, 0)
    _send(msg)
    _VEHICLE.run_for(0.05)
    s = _VEHICLE.plant
    assert all(math.isfinite(v) for v in (*s.pos_ned_m, *s.vel_ned_m_s, *s.quat_wxyz))
