"""PX4 mode numbers as ground stations decode them (HEARTBEAT custom_mode / base_mode)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.commander.px4_modes import (
    FlightMode,
    base_mode,
    custom_mode,
    decode_custom_mode,
    mode_from_base_mode,
    mode_from_main_sub,
)


@pytest.mark.parametrize(
    ("mode", "expected"),
    [
        (FlightMode.MISSION, 0x04040000),  # 4 << 16 | 4 << 24
        (FlightMode.LOITER, 0x03040000),  # 4 << 16 | 3 << 24
        (FlightMode.TAKEOFF, 0x02040000),  # 4 << 16 | 2 << 24
        (FlightMode.RTL, 0x05040000),  # 4 << 16 | 5 << 24
        (FlightMode.LAND, 0x06040000),  # 4 << 16 | 6 << 24
        (FlightMode.OFFBOARD, 0x00060000),  # 6 << 16
        (FlightMode.POSCTL, 0x00030000),  # 3 << 16
        (FlightMode.ORBIT, 0x01030000),  # 3 << 16 | 1 << 24
        (FlightMode.ALTCTL, 0x00020000),  # 2 << 16
        (FlightMode.MANUAL, 0x00010000),  # 1 << 16
        (FlightMode.STABILIZED, 0x00070000),  # 7 << 16
        (FlightMode.ACRO, 0x00050000),  # 5 << 16
    ],
)
def test_custom_mode_encoding(mode: FlightMode, expected: int) -> None:
    assert mode.custom_mode == expected
    assert decode_custom_mode(expected) == (mode.main, mode.sub)


@pytest.mark.parametrize(
    ("main", "sub", "expected"),
    [
        (4, 0, FlightMode.MISSION),  # PX4: AUTO without a sub mode is MISSION
        (4, 3, FlightMode.LOITER),
        (4, 7, None),  # reserved auto sub mode
        (4, 8, FlightMode.FOLLOW_TARGET),  # Follow Target (autopilot/payload/fire_tracking.py)
        (3, 0, FlightMode.POSCTL),
        (3, 1, FlightMode.ORBIT),
        (6, 0, FlightMode.OFFBOARD),
        (6, 9, FlightMode.OFFBOARD),  # other mains ignore the sub mode
        (8, 0, None),  # no such main mode
    ],
)
def test_mode_from_main_sub(main: int, sub: int, expected: FlightMode | None) -> None:
    assert mode_from_main_sub(main, sub) is expected


@pytest.mark.parametrize(
    ("flags", "expected"),
    [
        (4, FlightMode.MISSION),  # AUTO_ENABLED
        (64 | 8, FlightMode.POSCTL),  # MANUAL_INPUT + GUIDED
        (64 | 16, FlightMode.STABILIZED),  # MANUAL_INPUT + STABILIZE
        (64, FlightMode.MANUAL),
        (128, None),  # only the armed flag: no mode
    ],
)
def test_mode_from_standard_base_mode_flags(flags: int, expected: FlightMode | None) -> None:
    assert mode_from_base_mode(flags) is expected


def test_base_mode_has_custom_flag_always_and_armed_flag_only_when_armed() -> None:
    # AUTO modes: CUSTOM 1 | AUTO 4 | GUIDED 8 | STABILIZE 16 = 29; armed adds 128 = 157
    assert base_mode(FlightMode.MISSION, armed=False) == 29
    assert base_mode(FlightMode.MISSION, armed=True) == 157
    # MANUAL: CUSTOM 1 | MANUAL_INPUT 64 = 65
    assert base_mode(FlightMode.MANUAL, armed=False) == 65


@given(st.integers(0, 255), st.integers(0, 255))
def test_custom_mode_round_trips(main: int, sub: int) -> None:
    assert decode_custom_mode(custom_mode(main, sub)) == (main, sub)


def test_every_mode_decodes_back_to_itself() -> None:
    for mode in FlightMode:
        assert mode_from_main_sub(mode.main, mode.sub) is mode
