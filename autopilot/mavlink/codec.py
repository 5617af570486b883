"""MAVLink 2 framing for one link: encode with our ids and sequence, parse peer datagrams.

Wraps pymavlink's generated ``common`` dialect directly (explicit dialect, no environment
variables, no ``mavutil``). Parsing never raises: malformed frames, bad CRCs and stray bytes
are counted and dropped, because a peer's bad input must not reach the flight stack.

Encoding does pymavlink's MAVLink 2 framing itself (header, trailing-zero truncation,
CRC with crc_extra) around the payload that the message's own ``unpacker`` packs: byte for
byte what ``msg.pack()`` returns (tests/protocol/test_codec_fast.py checks every message of
the dialect), at ~1.5 us instead of ~8 us, because ~140 telemetry frames per simulated second
and link are encoded at up to a few hundred times real time. Frames are encoded unsigned;
when a signing key is set the link signs them afterwards (:mod:`autopilot.mavlink.signing`),
so a vehicle without a key does no signing work per frame.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from operator import attrgetter
from typing import Any, Final

from pymavlink.dialects.v20 import common as mavlink2
from pymavlink.dialects.v20.common import MAVLink_message as MAVLinkMessage

__all__ = ["ArgsPacker", "Codec", "MAVLinkMessage", "args_packer", "crc16", "payload_packer"]

# STX, len, incompat, compat, seq, sys, comp, id lo16, hi8
_HEADER: Final = struct.Struct("<BBBBBBBHB")
_CRC: Final = struct.Struct("<H")
_STX_V2: Final = 253
_STX_V1: Final = 254
_mcrf4xx: Final[Callable[[bytes, int], int] | None] = getattr(mavlink2, "mcrf4xx", None)

PayloadPacker = Callable[[MAVLinkMessage], bytes]
_Entry = tuple[PayloadPacker, int, bytes]
_PACKERS: dict[type, _Entry | None] = {}  # None: a class that goes through msg.pack()


def _crc16(data: bytes) -> int:
    """CRC-16/MCRF4XX as pymavlink computes it (fastcrc when installed)."""
    if _mcrf4xx is not None:
        return _mcrf4xx(data, 0xFFFF)
    return int(mavlink2.x25crc(data).crc)


crc16 = _crc16
"""The frame CRC (over header after STX, payload and crc_extra), for re-framing (signing)."""


def payload_packer(cls: type) -> PayloadPacker | None:
    """The payload half of ``cls.pack``: the fields in wire order (``ordered_fieldnames``,
    char arrays as their raw bytes, numeric arrays expanded) through ``cls.unpacker``.
    None for a class this cannot mirror (a single ``char`` field)."""
    names = list(cls.ordered_fieldnames)  # type: ignore[attr-defined]
    lengths = list(cls.array_lengths)  # type: ignore[attr-defined]
    types = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))  # type: ignore[attr-defined]
    unpacker: struct.Struct = cls.unpacker  # type: ignore[attr-defined]
    attrs: list[str] = []
    expand: list[int] = []
    for name, n in zip(names, lengths, strict=True):
        if types[name] == "char":
            if n == 0:
                return None
            attrs.append(f"_{name}_raw")
            expand.append(0)
        else:
            attrs.append(name)
            expand.append(n)
    if not attrs:
        return None
    # one name gives the value, several a tuple: typed Any, or compiled code checks for a tuple
    get: Callable[[MAVLinkMessage], Any] = attrgetter(*attrs)
    pack = unpacker.pack
    if len(attrs) == 1:
        n0 = expand[0]
        if n0:
            return lambda m: pack(*get(m)[:n0])
        return lambda m: pack(get(m))
    if not any(expand):
        return lambda m: pack(*get(m))
    plan = tuple(expand)

    def pack_with_arrays(m: MAVLinkMessage) -> bytes:
        flat: list[object] = []
        for v, n in zip(get(m), plan, strict=True):
            if n:
                flat.extend(v[:n])
            else:
                flat.append(v)
        return pack(*flat)

    return pack_with_arrays


ArgsPacker = Callable[[tuple[Any, ...]], bytes]


def args_packer(cls: type) -> ArgsPacker:
    """The payload of ``cls(*args)`` straight from the constructor's arguments (in
    ``fieldnames`` order, extensions included): what ``payload_packer`` gives for that
    message, without building it (a pymavlink ``__init__`` is ~2-3 us of interpreted code
    per frame). The arguments are put in wire order (``ordered_fieldnames``), numeric arrays
    expanded, a char array packed as the raw value ``__init__`` keeps; ValueError for a class
    ``payload_packer`` cannot mirror (a single ``char`` field)."""
    if payload_packer(cls) is None:
        raise ValueError(f"{cls.__name__}: no payload fast path")
    order: list[str] = list(cls.fieldnames)  # type: ignore[attr-defined]
    wire: list[str] = list(cls.ordered_fieldnames)  # type: ignore[attr-defined]
    types = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))  # type: ignore[attr-defined]
    lengths = dict(zip(wire, cls.array_lengths, strict=True))  # type: ignore[attr-defined]
    index = tuple(order.index(name) for name in wire)
    plan = tuple(0 if types[name] == "char" else lengths[name] for name in wire)
    pack = cls.unpacker.pack  # type: ignore[attr-defined]
    n_args = len(order)

    def check(args: tuple[Any, ...]) -> None:
        if len(args) != n_args:  # a missing extension would shift every field after it
            raise ValueError(f"{cls.__name__} takes {n_args} fields, got {len(args)}")

    if index == tuple(range(n_args)) and not any(plan):

        def pack_in_order(args: tuple[Any, ...]) -> bytes:
            check(args)
            return bytes(pack(*args))

        return pack_in_order
    if not any(plan):

        def pack_reordered(args: tuple[Any, ...]) -> bytes:
            check(args)
            return bytes(pack(*[args[i] for i in index]))

        return pack_reordered
    steps = tuple(zip(index, plan, strict=True))

    def pack_with_arrays(args: tuple[Any, ...]) -> bytes:
        check(args)
        flat: list[object] = []
        for i, n in steps:
            if n:
                flat.extend(args[i][:n])
            else:
                flat.append(args[i])
        return bytes(pack(*flat))

    return pack_with_arrays


def _packer_for(cls: type) -> _Entry | None:
    if cls in _PACKERS:
        return _PACKERS[cls]
    p = payload_packer(cls) if hasattr(cls, "unpacker") else None
    entry = None if p is None else (p, int(cls.id), bytes((cls.crc_extra,)))  # type: ignore[attr-defined]
    _PACKERS[cls] = entry
    return entry


class Codec:
    """Encoder (our sysid/compid, rolling seq) and datagram parser for one link."""

    __slots__ = (
        "_enc",
        "_parser",
        "accept_v1",
        "bad_frames",
        "frames_in",
        "frames_out",
        "unknown_frames",
        "v1_frames",
    )

    def __init__(self, sysid: int, compid: int) -> None:
        if not (1 <= sysid <= 255 and 0 <= compid <= 255):
            raise ValueError(f"bad MAVLink ids sysid={sysid} compid={compid}")
        self._enc = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._parser = self._new_parser()
        self.bad_frames = 0
        self.unknown_frames = 0
        self.frames_in = 0
        self.frames_out = 0
        self.accept_v1 = False
        """Hand MAVLink 1 frames on like v2 ones (MAV_PROTO_VER 0); else count and drop."""
        self.v1_frames = 0
        """Valid (CRC-checked) MAVLink 1 frames dropped because ``accept_v1`` is off."""

    @property
    def valid_frames(self) -> int:
        """Frames that passed the CRC check so far, dropped MAVLink 1 frames included:
        what proves a sender speaks MAVLink (see autopilot.sitl.transport.PeerGate).
        Frames of unknown ids are not among them: without crc_extra their CRC is unchecked."""
        return self.frames_in + self.v1_frames

    @property
    def sysid(self) -> int:
        return int(self._enc.srcSystem)

    @property
    def compid(self) -> int:
        return int(self._enc.srcComponent)

    @staticmethod
    def _new_parser() -> mavlink2.MAVLink:
        p = mavlink2.MAVLink(None)
        p.robust_parsing = True  # errors come back as MAVLink_bad_data, not exceptions
        return p

    def encode(self, msg: MAVLinkMessage) -> bytes:
        """One MAVLink 2 frame for ``msg`` with our ids and the next sequence number."""
        enc = self._enc
        try:
            entry = _PACKERS[type(msg)]
        except KeyError:
            entry = _packer_for(type(msg))
        if entry is None or enc.signing.sign_outgoing:
            buf = bytes(msg.pack(enc))
            enc.seq = (enc.seq + 1) & 0xFF
            self.frames_out += 1
            return buf
        pack, msg_id, crc_extra = entry
        return self.encode_payload(msg_id, crc_extra, pack(msg))

    def encode_payload(self, msg_id: int, crc_extra: bytes, payload: bytes) -> bytes:
        """One frame around a payload packed with the message class's ``unpacker`` (the
        telemetry fast path): what ``encode`` gives for that message. ``crc_extra`` is the
        class's crc_extra as one byte. Not for signed links."""
        enc = self._enc
        body = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 trims trailing zeros
        seq = enc.seq
        hdr = _HEADER.pack(
            _STX_V2, len(body), 0, 0, seq, enc.srcSystem, enc.srcComponent,
            msg_id & 0xFFFF, msg_id >> 16,
        )  # fmt: skip
        body = hdr + body
        enc.seq = (seq + 1) & 0xFF
        self.frames_out += 1
        return body + _CRC.pack(_crc16(body[1:] + crc_extra))

    @property
    def signing(self) -> bool:
        """True when outgoing frames are signed (then only ``encode`` may be used)."""
        return bool(self._enc.signing.sign_outgoing)

    def feed(self, data: bytes) -> list[MAVLinkMessage]:
        """Decode one datagram into messages; errors are counted in ``bad_frames``.

        A UDP datagram carries whole frames, so a partial frame left at its end is garbage:
        it is counted and the parser restarts, instead of swallowing the next datagram.
        """
        out: list[MAVLinkMessage] = []
        p = self._parser
        try:
            m = p.parse_char(data)
            while m is not None:
                self._take(m, out)
                m = p.parse_char(b"")
            if p.buf_len() > 0:
                self.bad_frames += 1
                self._parser = self._new_parser()
        except Exception:  # peer bytes must never raise out of the link
            self.bad_frames += 1
            self._parser = self._new_parser()
        return out

    def _take(self, m: MAVLinkMessage, out: list[MAVLinkMessage]) -> None:
        if isinstance(m, mavlink2.MAVLink_bad_data):
            self.bad_frames += 1
        elif isinstance(m, mavlink2.MAVLink_unknown):
            self.unknown_frames += 1
        elif not self.accept_v1 and m.get_msgbuf()[0] == _STX_V1:
            self.v1_frames += 1
        else:
            self.frames_in += 1
            out.append(m)
