"""Framing: encode with our ids and seq; parsing counts and drops every kind of garbage."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import Codec


def hb() -> mavlink2.MAVLink_heartbeat_message:
    return mavlink2.MAVLink_heartbeat_message(13, 12, 1, 0, 3, 3)


def test_encode_uses_ids_and_rolling_seq() -> None:
    c = Codec(7, 1)
    frames = [c.encode(hb()) for _ in range(257)]
    rx = Codec(255, 190)
    msgs = [rx.feed(f)[0] for f in frames]
    assert {(m.get_srcSystem(), m.get_srcComponent()) for m in msgs} == {(7, 1)}
    assert [m.get_seq() for m in msgs[:3]] == [0, 1, 2]
    assert msgs[256].get_seq() == 0  # 256 mod 256
    assert frames[0][0] == 0xFD  # MAVLink 2 magic
    assert c.frames_out == 257 and rx.frames_in == 257


def test_bad_crc_is_counted_and_dropped() -> None:
    f = bytearray(Codec(1, 1).encode(hb()))
    f[-1] ^= 0xFF
    rx = Codec(255, 190)
    assert rx.feed(bytes(f)) == []
    assert rx.bad_frames == 1


def test_good_frames_around_garbage_still_decode() -> None:
    tx = Codec(1, 1)
    data = b"\x00\x11garbage" + tx.encode(hb()) + b"\x42\x43" + tx.encode(hb())
    rx = Codec(255, 190)
    assert [m.get_type() for m in rx.feed(data)] == ["HEARTBEAT", "HEARTBEAT"]
    assert rx.bad_frames == 2  # one run of junk before each frame


def test_truncated_frame_does_not_swallow_next_datagram() -> None:
    tx = Codec(1, 1)
    rx = Codec(255, 190)
    assert rx.feed(tx.encode(hb())[:7]) == []
    assert rx.bad_frames == 1
    assert [m.get_type() for m in rx.feed(tx.encode(hb()))] == ["HEARTBEAT"]


def test_unknown_message_id_is_counted_separately() -> None:
    # a valid MAVLink 2 header with msg id 0xFFFFFF, which no dialect defines
    frame = bytes([0xFD, 0, 0, 0, 0, 1, 1, 0xFF, 0xFF, 0xFF, 0, 0])
    rx = Codec(255, 190)
    assert rx.feed(frame) == []
    assert rx.unknown_frames == 1


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600))
def test_random_bytes_never_raise(data: bytes) -> None:
    rx = Codec(255, 190)
    msgs = rx.feed(data)
    assert rx.frames_in == len(msgs)
    if data:  # every non-empty datagram is accounted for by some counter
        assert rx.bad_frames + rx.unknown_frames + rx.frames_in >= 1
    # the parser is still usable afterwards
    assert [m.get_type() for m in rx.feed(Codec(1, 1).encode(hb()))] == ["HEARTBEAT"]


@settings(max_examples=300, deadline=None)
@given(st.integers(min_value=0, max_value=40), st.integers(min_value=0, max_value=255))
def test_any_single_byte_corruption_is_dropped_or_decoded(pos: int, value: int) -> None:
    good = Codec(1, 1).encode(mavlink2.MAVLink_statustext_message(6, b"hello", 0, 0))
    f = bytearray(good)
    f[pos % len(f)] = value
    rx = Codec(255, 190)
    msgs = rx.feed(bytes(f))
    if bytes(f) == good:  # the same byte written back
        assert [m.get_type() for m in msgs] == ["STATUSTEXT"]
    else:  # every header and payload byte is covered by the CRC (or breaks framing)
        assert msgs == []
        assert rx.bad_frames + rx.unknown_frames >= 1
