"""Frames due together leave in as few datagrams as the size limit allows, in order."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import Codec
from autopilot.sitl.runner import MAX_DATAGRAM_BYTES, datagrams


def test_small_frames_share_one_datagram() -> None:
    assert datagrams([b"ab", b"cd", b"e"]) == [b"abcde"]
    assert datagrams([b"only"]) == [b"only"]
    assert datagrams([]) == []


def test_a_full_datagram_starts_the_next_one() -> None:
    # limit 5: "abc" + "de" = 5 fits, "f" does not
    assert datagrams([b"abc", b"de", b"f"], limit=5) == [b"abcde", b"f"]
    # a frame bigger than the limit still goes, alone (frames are never split)
    assert datagrams([b"a", b"toolong", b"b"], limit=3) == [b"a", b"toolong", b"b"]


@given(st.lists(st.binary(min_size=1, max_size=300), max_size=30))
def test_nothing_lost_reordered_or_oversized(frames: list[bytes]) -> None:
    out = datagrams(frames)
    assert b"".join(out) == b"".join(frames)
    assert all(len(d) <= MAX_DATAGRAM_BYTES for d in out if len(d) > 0) or any(
        len(f) > MAX_DATAGRAM_BYTES for f in frames
    )
    assert len(out) <= max(1, len(frames))


def test_a_mavlink_parser_reads_every_frame_of_a_datagram() -> None:
    codec = Codec(1, 1)
    frames = [
        codec.encode(mavlink2.MAVLink_heartbeat_message(13, 12, 81, 0, 4, 3)),
        codec.encode(mavlink2.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0)),
        codec.encode(mavlink2.MAVLink_system_time_message(0, 1)),
    ]
    (dgram,) = datagrams(frames)
    msgs = mavlink2.MAVLink(None).parse_buffer(dgram) or []
    assert [m.get_type() for m in msgs] == ["HEARTBEAT", "ATTITUDE", "SYSTEM_TIME"]
