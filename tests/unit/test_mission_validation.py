"""Upload validation: per-item MAV_MISSION_RESULT and whole-plan checks with a reason."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.msg.mission_item import (
    MISSION_TYPE_FENCE,
    MISSION_TYPE_MISSION,
    MISSION_TYPE_RALLY,
    MissionItem,
)
from autopilot.navigation.mission_validation import validate_item, validate_plan

NAN = math.nan
LAT, LON = 473977420, 85455940
OK = mavlink2.MAV_MISSION_ACCEPTED
R = mavlink2  # for the result names below


def mi(
    cmd: int,
    frame: int = 6,
    p1: float = 0.0,
    p2: float = 0.0,
    p4: float = NAN,
    x: int = LAT,
    y: int = LON,
    z: float = 10.0,
    seq: int = 0,
    mission_type: int = MISSION_TYPE_MISSION,
) -> MissionItem:
    return MissionItem(seq, frame, cmd, 0, 1, p1, p2, 0.0, p4, x, y, z, mission_type)


@pytest.mark.parametrize(
    ("item", "expected"),
    [
        (mi(16), OK),
        (mi(16, frame=0), OK),  # AMSL
        (mi(16, frame=3), OK),
        (mi(16, frame=5), OK),
        (mi(16, frame=1), R.MAV_MISSION_UNSUPPORTED_FRAME),  # local NED
        (mi(16, frame=10), R.MAV_MISSION_UNSUPPORTED_FRAME),  # terrain: no terrain model
        (mi(16, p1=-1.0), R.MAV_MISSION_INVALID_PARAM1),  # negative hold time
        (mi(16, p2=-3.0), R.MAV_MISSION_INVALID_PARAM2),  # negative acceptance radius
        (mi(16, p4=math.inf), R.MAV_MISSION_INVALID_PARAM4),
        (mi(16, x=900_000_001), R.MAV_MISSION_INVALID_PARAM5_X),  # latitude > 90 deg
        (mi(16, y=-1_800_000_001), R.MAV_MISSION_INVALID_PARAM6_Y),  # longitude < -180 deg
        (mi(16, z=NAN), R.MAV_MISSION_INVALID_PARAM7),
        (mi(22, x=0, y=0), OK),  # takeoff where the vehicle stands
        (mi(21, x=0, y=0, z=NAN), OK),  # land here, no altitude
        (mi(20, frame=2, x=0, y=0, z=0.0), OK),  # RTL
        (mi(19, p1=5.0), OK),
        (mi(19, p1=-5.0), R.MAV_MISSION_INVALID_PARAM1),
        (mi(17), OK),
        (mi(93, frame=2, p1=3.0), OK),
        (mi(93, frame=2, p1=-1.0), R.MAV_MISSION_UNSUPPORTED),  # time-of-day delay
        (mi(177, frame=2, p1=0, p2=-1), OK),  # jump for ever
        (mi(177, frame=2, p1=1.5, p2=1), R.MAV_MISSION_INVALID_PARAM1),
        (mi(177, frame=2, p1=0, p2=-2), R.MAV_MISSION_INVALID_PARAM2),
        (mi(178, frame=2, p1=1, p2=8.0), OK),
        (mi(178, frame=2, p1=1, p2=-1.0), OK),  # no change
        (mi(178, frame=2, p1=1, p2=0.0), R.MAV_MISSION_INVALID_PARAM2),
        (mi(178, frame=1, p1=1, p2=5.0), R.MAV_MISSION_UNSUPPORTED_FRAME),
        (mi(179, frame=2, p1=1), OK),
        (mi(2000, frame=2), OK),  # camera and gimbal: accepted, no payload
        (mi(2001, frame=2), OK),
        (mi(2500, frame=2), OK),
        (mi(2501, frame=2), OK),
        (mi(206, frame=2), OK),
        (mi(530, frame=2), OK),
        (mi(203, frame=2), OK),
        (mi(1000, frame=2), OK),
        (mi(1001, frame=2), OK),
        (mi(18), R.MAV_MISSION_UNSUPPORTED),  # loiter turns: not flown
        (mi(84), R.MAV_MISSION_UNSUPPORTED),  # VTOL takeoff
        (mi(5001), R.MAV_MISSION_UNSUPPORTED),  # fence item in a mission plan
    ],
)
def test_mission_items(item: MissionItem, expected: int) -> None:
    assert validate_item(item) == expected


def fence(cmd: int, p1: float, seq: int = 0, frame: int = 5) -> MissionItem:
    return mi(cmd, frame=frame, p1=p1, seq=seq, z=0.0, mission_type=MISSION_TYPE_FENCE)


@pytest.mark.parametrize(
    ("item", "expected"),
    [
        (fence(5001, 4), OK),
        (fence(5002, 3), OK),
        (fence(5001, 2), R.MAV_MISSION_INVALID_PARAM1),  # fewer than 3 vertices
        (fence(5001, 3.5), R.MAV_MISSION_INVALID_PARAM1),
        (fence(5003, 50.0), OK),
        (fence(5004, 0.0), OK),  # degenerate circle: accepted
        (fence(5003, -1.0), R.MAV_MISSION_INVALID_PARAM1),
        (fence(5003, NAN), R.MAV_MISSION_INVALID_PARAM1),
        (fence(5001, 4, frame=2), R.MAV_MISSION_UNSUPPORTED_FRAME),
        (fence(16, 0), R.MAV_MISSION_UNSUPPORTED),
        (mi(5100, mission_type=MISSION_TYPE_RALLY), OK),
        (mi(16, mission_type=MISSION_TYPE_RALLY), R.MAV_MISSION_UNSUPPORTED),
        (mi(5100, x=-900_000_001, mission_type=MISSION_TYPE_RALLY), R.MAV_MISSION_INVALID_PARAM5_X),
        (mi(16, mission_type=7), R.MAV_MISSION_UNSUPPORTED),
    ],
)
def test_fence_and_rally_items(item: MissionItem, expected: int) -> None:
    assert validate_item(item) == expected


def test_valid_plans_are_accepted_with_no_text() -> None:
    plan = (mi(22, seq=0), mi(16, seq=1), mi(177, frame=2, p1=1, p2=2, seq=2), mi(21, seq=3))
    assert validate_plan(MISSION_TYPE_MISSION, plan) == (OK, "")
    poly = (*tuple(fence(5001, 3, seq=i) for i in range(3)), fence(5004, 20.0, seq=3))
    assert validate_plan(MISSION_TYPE_FENCE, poly) == (OK, "")
    assert validate_plan(MISSION_TYPE_MISSION, ()) == (OK, "")


@pytest.mark.parametrize(
    ("mission_type", "plan", "result", "text"),
    [
        (MISSION_TYPE_MISSION, (mi(16, seq=0), mi(177, frame=2, p1=5, p2=1, seq=1)),
         R.MAV_MISSION_INVALID_PARAM1, "Mission item 1: DO_JUMP target 5 outside 0..1"),
        (MISSION_TYPE_MISSION, (mi(16, seq=0), mi(177, frame=2, p1=1, p2=1, seq=1)),
         R.MAV_MISSION_INVALID_PARAM1, "Mission item 1: DO_JUMP jumps to itself"),
        (MISSION_TYPE_MISSION, (mi(16, seq=0), mi(16, seq=2)),
         R.MAV_MISSION_INVALID_SEQUENCE, "Mission item 1: has sequence number 2"),
        (MISSION_TYPE_MISSION, (mi(16, seq=0), mi(16, x=950_000_000, seq=1)),
         R.MAV_MISSION_INVALID_PARAM5_X,
         "Mission item 1: NAV_WAYPOINT refused (INVALID_PARAM5_X)"),
        (MISSION_TYPE_FENCE, (fence(5001, 4, seq=0), fence(5001, 4, seq=1),
                              fence(5001, 4, seq=2)),
         R.MAV_MISSION_INVALID_PARAM1, "Fence item 0: polygon announces 4 vertices, 3 follow"),
        (MISSION_TYPE_FENCE, (fence(5001, 3, seq=0), fence(5002, 3, seq=1),
                              fence(5002, 3, seq=2)),
         R.MAV_MISSION_INVALID_PARAM1, "Fence item 0: polygon announces 3 vertices, 1 follow"),
        (MISSION_TYPE_RALLY, (mi(5100, seq=0),),
         R.MAV_MISSION_INVALID, "Rally item 0: belongs to mission type 0"),
    ],
)  # fmt: skip
def test_bad_plans_name_the_item(
    mission_type: int, plan: tuple[MissionItem, ...], result: int, text: str
) -> None:
    assert validate_plan(mission_type, plan) == (result, text)
