"""The codec's own MAVLink 2 framing is byte for byte pymavlink's ``msg.pack()``.

Codec.encode frames the payload itself (speed); these tests hold it to pymavlink's output
for every message class of the common dialect, with field values decoded from random
payload bytes (so every field type, array and char field, and trailing-zero truncation are
exercised), and for the vehicle's own telemetry.
"""

from __future__ import annotations

import random
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import Codec, args_packer, payload_packer
from autopilot.mavlink.telemetry import VehicleTelemetry
from autopilot.sitl.telemetry_adapter import StackTelemetryView
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.bench import standard_mission

CLASSES = sorted(mavlink2.mavlink_map.values(), key=lambda c: c.id)


def _decoded(cls: type, payload: bytes) -> mavlink2.MAVLink_message:
    """A message of ``cls`` as pymavlink decodes it from ``payload`` (full length)."""
    hdr = struct.pack("<BBBBBBBHB", 253, len(payload), 0, 0, 0, 7, 8, cls.id & 0xFFFF, cls.id >> 16)
    crc = mavlink2.x25crc(hdr[1:] + payload)
    crc.accumulate(bytes((cls.crc_extra,)))
    frame = hdr + payload + struct.pack("<H", crc.crc)
    return mavlink2.MAVLink(None).decode(bytearray(frame))


def _both(msg: mavlink2.MAVLink_message, seq: int = 0) -> tuple[bytes, bytes]:
    ours = Codec(42, 190)
    ours._enc.seq = seq
    theirs = mavlink2.MAVLink(None, srcSystem=42, srcComponent=190)
    theirs.seq = seq
    return ours.encode(msg), bytes(msg.pack(theirs))


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.msgname)
def test_every_dialect_message_frames_like_pymavlink(cls: type) -> None:
    rng = random.Random(cls.id)
    size = cls.unpacker.size
    payloads = [bytes(size), bytes(rng.getrandbits(8) for _ in range(size))]
    # trailing zeros get trimmed: a payload that ends in zeros after a non-zero byte
    payloads.append(bytes([1]) + bytes(size - 1))
    for p in payloads:
        msg = _decoded(cls, p)
        ours, theirs = _both(msg, seq=rng.randrange(256))
        assert ours == theirs


def _constructor_args(msg: mavlink2.MAVLink_message) -> tuple[object, ...]:
    """What ``type(msg)(*args)`` is called with to build ``msg``: its fields in
    ``fieldnames`` order, a char field as the raw bytes ``__init__`` keeps."""
    cls = type(msg)
    types = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))
    return tuple(getattr(msg, f"_{n}_raw" if types[n] == "char" else n) for n in cls.fieldnames)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.msgname)
def test_every_dialect_message_packs_from_its_constructor_args(cls: type) -> None:
    # args_packer skips the message object: the frame around its payload must be what
    # pymavlink sends for cls(*args), for zero, random and zero-trailing payloads
    rng = random.Random(cls.id + 7)
    size = cls.unpacker.size
    pack = args_packer(cls)
    for p in (
        bytes(size),
        bytes(rng.getrandbits(8) for _ in range(size)),
        b"\x01" + bytes(size - 1),
    ):
        args = _constructor_args(_decoded(cls, p))
        theirs = mavlink2.MAVLink(None, srcSystem=42, srcComponent=190)
        ours = Codec(42, 190)
        frame = ours.encode_payload(cls.id, bytes((cls.crc_extra,)), pack(args))
        assert frame == bytes(cls(*args).pack(theirs))


def test_args_packer_refuses_a_short_argument_list() -> None:
    # a dropped extension field would shift the fields after it: refused, not packed
    pack = args_packer(mavlink2.MAVLink_sys_status_message)
    with pytest.raises(ValueError, match="takes 16 fields, got 13"):
        pack((0,) * 13)


def test_every_common_message_gets_the_fast_packer() -> None:
    # the common dialect has no single-char field, so nothing falls back to msg.pack()
    assert [c.msgname for c in CLASSES if payload_packer(c) is None] == []


def test_signing_goes_through_pymavlink() -> None:
    codec = Codec(1, 1)
    codec._enc.signing.secret_key = bytes(32)
    codec._enc.signing.sign_outgoing = True
    frame = codec.encode(mavlink2.MAVLink_heartbeat_message(13, 12, 81, 0, 4, 3))
    assert frame[2] & mavlink2.MAVLINK_IFLAG_SIGNED  # incompat flags: signed
    assert len(frame) == 10 + 9 + 2 + 13  # header, heartbeat payload, CRC, signature


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from([c for c in CLASSES if c.unpacker.size <= 64]),
    st.data(),
)
def test_random_payloads_frame_like_pymavlink(cls: type, data: st.DataObject) -> None:
    p = data.draw(st.binary(min_size=cls.unpacker.size, max_size=cls.unpacker.size))
    ours, theirs = _both(_decoded(cls, p), seq=data.draw(st.integers(0, 255)))
    assert ours == theirs


def test_sequence_numbers_roll_over_like_pymavlink() -> None:
    ours = Codec(1, 1)
    theirs = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = mavlink2.MAVLink_heartbeat_message(13, 12, 81, 0, 4, 3)
    for _ in range(300):  # 300 frames: seq wraps 255 -> 0
        a = ours.encode(msg)
        b = bytes(msg.pack(theirs))
        theirs.seq = (theirs.seq + 1) & 0xFF
        assert a == b


def test_vehicle_telemetry_frames_like_pymavlink() -> None:
    v = Vehicle(VehicleConfig(auto_start=True, links=1))
    tel = VehicleTelemetry(StackTelemetryView(v, v.vibration))
    v.run_for(3.0)  # armed, climbing: non-trivial values in every stream
    for msg_id in sorted(tel.supported()):
        msg = tel.build(msg_id, v.now_us)
        if msg is None:
            continue
        ours, theirs = _both(msg, seq=msg_id & 0xFF)
        assert ours == theirs, msg.get_type()


def test_telemetry_fast_payloads_frame_like_their_builders(tmp_path: Path) -> None:
    # the hot streams skip the message object: at every 50th tick of a mission (ground,
    # take-off, climb, cruise) each fast payload frames exactly as its builder's message
    v = Vehicle(VehicleConfig(auto_start=True, links=1))
    v.preload_plan(standard_mission(tmp_path / "m.plan"))
    tel = v.telemetry
    fast = tel.payload_builders()
    assert len(fast) >= 5
    checked = 0
    for k in range(5000):  # 20 s
        v.tick()
        if k % 50:
            continue
        for msg_id, (payload, crc_extra) in fast.items():
            a, b = Codec(1, 1), Codec(1, 1)
            msg = tel.build(msg_id, v.now_us)
            assert msg is not None
            assert a.encode_payload(msg_id, crc_extra, payload(v.now_us)) == b.encode(msg)
            checked += 1
    assert checked == 100 * len(fast)
