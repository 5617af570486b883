"""MAVLink 2 message signing for the vehicle's links, sans I/O (mavlink.io "Message signing").

One :class:`MessageSigning` per vehicle holds the 32-byte secret key, the timestamp it signs
with and the last timestamp heard on every (sysid, compid, link id) stream. The links ask it
to :meth:`~MessageSigning.check` each incoming frame and to :meth:`~MessageSigning.sign` their
outgoing frames; with no key neither happens, so an unsigned vehicle pays nothing per frame.

Policy (PX4's ``mavlink_sign_control.cpp`` with the ``MAV_SIGN_CFG`` parameter):

- no key: every frame is accepted (nothing to verify against), nothing is signed, and a
  SETUP_SIGNING from any link installs a key;
- a key and ``MAV_SIGN_CFG`` = 0: outgoing frames are signed (as PX4 signs whenever a key
  is loaded), every incoming frame is accepted, bad signatures are only counted;
- a key and ``MAV_SIGN_CFG`` = 1 or 2 (PX4: required except on USB / on every link; this
  vehicle has only UDP links, so both mean every link): unsigned frames, bad signatures and
  stale or replayed timestamps are dropped and counted, except the messages PX4 accepts
  unsigned on every link (HEARTBEAT, RADIO_STATUS; PX4 takes ADSB_VEHICLE and COLLISION
  unsigned only on a traffic-receiver link, which this vehicle does not have). The links act
  on no unsigned HEARTBEAT then: it would keep the data-link-loss failsafe from firing;
- with a key, SETUP_SIGNING must itself be correctly signed with that key, whatever
  ``MAV_SIGN_CFG`` (as current PX4; releases with ``MAV_SIGN_CFG`` = 0 let any replace it).

Timestamps count 10 us since 2015-01-01 00:00 UTC. The wall clock reaches this module as an
argument (the runner's monotonic ``wall_us`` plus :meth:`set_unix_offset_us`); outgoing
timestamps never go back: each frame takes max(previous + 1, now) and a correctly signed
incoming frame pushes ours up to its own (as the spec says).
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import crc16
from autopilot.params.registry import ParamDef, ParamStore

__all__ = [
    "KEY_LEN",
    "PARAMS",
    "SIGNATURE_LEN",
    "UNSIGNED_ALLOWED",
    "MessageSigning",
    "SigningCounters",
    "Verdict",
    "timestamp_10us",
]

KEY_LEN = 32
SIGNATURE_LEN = 13  # link id (1) + timestamp (6) + signature (6)
IFLAG_SIGNED = 0x01
STX_V2 = 253
EPOCH_2015_UNIX_US = 1_420_070_400_000_000  # 2015-01-01T00:00:00Z
TIMESTAMP_RESERVE_10US = 1_000_000
"""Timestamps are reserved 10 s ahead (one small write per 10 s of signing), so that a
vehicle killed without a clean exit restarts above every timestamp it used."""
STALE_STREAM_10US = 6_000_000
"""A new stream whose first timestamp is more than 60 s behind ours is a replay (spec)."""
UNSIGNED_ALLOWED: frozenset[int] = frozenset(
    {
        mavlink2.MAVLINK_MSG_ID_HEARTBEAT,  # 0
        mavlink2.MAVLINK_MSG_ID_RADIO_STATUS,  # 109
    }
)
"""Accepted unsigned even when signing is required (PX4's ``unsigned_messages``, 2026)."""
SETUP_SIGNING_ID = mavlink2.MAVLINK_MSG_ID_SETUP_SIGNING  # 256

SIGN_CFG_OFF = 0
PARAMS: tuple[ParamDef, ...] = (
    ParamDef(
        "MAV_SIGN_CFG",
        SIGN_CFG_OFF,
        0,
        2,
        "",
        "MAVLink 2 signing: 0 off, 1 or 2 required on every link (PX4's 1 exempts USB: none here)",
        True,
    ),
)

_CRC = struct.Struct("<H")
_CRC_EXTRA: dict[int, bytes] = {
    msg_id: bytes((cls.crc_extra,)) for msg_id, cls in mavlink2.mavlink_map.items()
}
_TS48 = struct.Struct("<BQ")  # link id and timestamp; the timestamp's top 2 bytes are cut


def timestamp_10us(unix_us: int) -> int:
    """A signing timestamp (10 us units since 2015-01-01 UTC) for a Unix time in us."""
    return max(0, (unix_us - EPOCH_2015_UNIX_US) // 10)


class Verdict(IntEnum):
    """What :meth:`MessageSigning.check` decided for one frame (>= DROP_UNSIGNED: dropped)."""

    ACCEPT = 0  # no key, or not required: accepted without proof of the key
    ACCEPT_SIGNED = 1  # correctly signed with our key, fresh timestamp
    DROP_UNSIGNED = 2
    DROP_BAD_SIGNATURE = 3
    DROP_REPLAY = 4  # timestamp not newer than the stream's last, or a stale new stream


@dataclass(slots=True)
class SigningCounters:
    """What the verifier saw since start (all links of the vehicle)."""

    good: int = 0
    unsigned_accepted: int = 0  # not required, or an exempt message
    unsigned_dropped: int = 0
    bad_signature: int = 0  # dropped when required, accepted and counted when not
    replayed: int = 0  # likewise
    setup_accepted: int = 0
    setup_refused: int = 0


KeyListener = Callable[[bytes | None, int], None]
"""(key or None when cleared, timestamp_10us): persist a key that SETUP_SIGNING changed."""


class MessageSigning:
    """The vehicle's signing key, outgoing timestamp and per-stream replay guard."""

    def __init__(
        self,
        params: ParamStore,
        key: bytes | None = None,
        timestamp: int = 0,
        on_key_change: KeyListener | None = None,
    ) -> None:
        if key is not None and len(key) != KEY_LEN:
            raise ValueError(f"signing key must be {KEY_LEN} bytes, got {len(key)}")
        self._params = params
        self._key = key
        self._keyed = hashlib.sha256(key) if key is not None else None
        """SHA-256 with the key already fed: each signature copies it (saves a block)."""
        self._ts = timestamp
        self._unix_offset_us = 0
        self._streams: dict[tuple[int, int, int], int] = {}
        self.on_key_change = on_key_change
        """Called after SETUP_SIGNING (or ``install``) changed the key: persist it."""
        self.on_reserve: Callable[[int], None] | None = None
        """Called with a timestamp before any frame is signed above the last one it was
        given: persist it, and a restart (``restore``) signs above every frame sent."""
        self._reserved = 0
        self.counters = SigningCounters()

    @property
    def key(self) -> bytes | None:
        """The secret key, None while signing is not set up (``install``, ``restore``)."""
        return self._key

    # ---- time --------------------------------------------------------------------------

    def set_unix_offset_us(self, offset_us: int) -> None:
        """Unix time minus the ``wall_us`` the links are given (set once by the runner;
        until then timestamps only count up from the stored one, as in-process tests want)."""
        self._unix_offset_us = offset_us

    def now(self, wall_us: int) -> int:
        """Our current timestamp (10 us units since 2015): never before one already used."""
        t = timestamp_10us(wall_us + self._unix_offset_us)
        return t if t > self._ts else self._ts

    @property
    def timestamp(self) -> int:
        """The last timestamp signed with or heard (what to store across restarts)."""
        return self._ts

    @property
    def required(self) -> bool:
        """A key is set and MAV_SIGN_CFG asks for signed frames."""
        return self._key is not None and self._params.get_int("MAV_SIGN_CFG") != SIGN_CFG_OFF

    # ---- keys --------------------------------------------------------------------------

    def install(self, key: bytes | None, timestamp: int = 0) -> None:
        """Set (or with None clear) the key; the timestamp only moves forward."""
        self.restore(key, timestamp)
        if self.on_key_change is not None:
            self.on_key_change(key, self._ts)

    def restore(self, key: bytes | None, timestamp: int) -> None:
        """The key and last timestamp stored by a previous run (no ``on_key_change``):
        every frame from now on is signed with a timestamp above ``timestamp``."""
        if key is not None and len(key) != KEY_LEN:
            raise ValueError(f"signing key must be {KEY_LEN} bytes, got {len(key)}")
        self._key = key
        self._keyed = hashlib.sha256(key) if key is not None else None
        self._ts = max(self._ts, timestamp)
        self._reserved = 0
        self._streams.clear()  # streams proved the old key, not this one

    def setup_signing(self, msg: mavlink2.MAVLink_message, verdict: Verdict) -> tuple[bool, str]:
        """Handle SETUP_SIGNING: (accepted, text for a STATUSTEXT).

        Accepted from any link while no key is set, else only when the frame itself was
        signed with the current key. An all-zero key with timestamp 0 clears the key."""
        if self._key is not None and verdict != Verdict.ACCEPT_SIGNED:
            self.counters.setup_refused += 1
            return False, "SETUP_SIGNING refused: not signed with our key"
        raw = bytes(bytearray(msg.secret_key))
        initial = int(msg.initial_timestamp)
        self.counters.setup_accepted += 1
        if initial == 0 and not any(raw):
            self.install(None)
            return True, "Signing key cleared by SETUP_SIGNING"
        if len(raw) != KEY_LEN:  # pymavlink always decodes 32; guard a truncated field
            raw = raw.ljust(KEY_LEN, b"\0")[:KEY_LEN]
        self.install(raw, initial)
        return True, "Signing key installed by SETUP_SIGNING"

    # ---- frames ------------------------------------------------------------------------

    def check(self, frame: bytes, msg_id: int, wall_us: int) -> Verdict:
        """Judge one decoded incoming frame (its CRC already checked by the parser)."""
        keyed = self._keyed
        if keyed is None:
            return Verdict.ACCEPT
        required = self._params.get_int("MAV_SIGN_CFG") != SIGN_CFG_OFF
        c = self.counters
        signed = frame[0] == STX_V2 and len(frame) > 12 + SIGNATURE_LEN and frame[2] & IFLAG_SIGNED
        if not signed:
            if required and msg_id not in UNSIGNED_ALLOWED:
                c.unsigned_dropped += 1
                return Verdict.DROP_UNSIGNED
            c.unsigned_accepted += 1
            return Verdict.ACCEPT
        h = keyed.copy()
        h.update(frame[:-6])
        if h.digest()[:6] != frame[-6:]:
            c.bad_signature += 1
            return Verdict.DROP_BAD_SIGNATURE if required else Verdict.ACCEPT
        ts = int.from_bytes(frame[-12:-6], "little")
        stream = (frame[5], frame[6], frame[-SIGNATURE_LEN])  # sysid, compid, link id
        last = self._streams.get(stream)
        stale = ts <= last if last is not None else ts + STALE_STREAM_10US < self.now(wall_us)
        if stale:
            c.replayed += 1
            return Verdict.DROP_REPLAY if required else Verdict.ACCEPT
        self._streams[stream] = ts
        if ts > self._ts:
            self._ts = ts
        c.good += 1
        return Verdict.ACCEPT_SIGNED

    def sign(self, frames: list[bytes], link_id: int, wall_us: int) -> list[bytes]:
        """``frames`` (unsigned MAVLink 2, as the codecs encode them) signed for ``link_id``:
        the incompat flag set, the CRC redone over the new header, 13 signature bytes
        appended, each frame with a timestamp one above the last. Call with a key only."""
        keyed = self._keyed
        assert keyed is not None, "sign() without a key"
        ts = self.now(wall_us)
        if self.on_reserve is not None and ts + len(frames) > self._reserved:
            self._reserved = ts + len(frames) + TIMESTAMP_RESERVE_10US
            self.on_reserve(self._reserved)
        out: list[bytes] = []
        extras = _CRC_EXTRA
        crc_pack = _CRC.pack
        ts_pack = _TS48.pack
        link = link_id & 0xFF
        for f in frames:
            if f[0] != STX_V2 or f[2] & IFLAG_SIGNED:
                out.append(f)  # MAVLink 1 cannot be signed; an already signed frame stays
                continue
            extra = extras.get(f[7] | f[8] << 8 | f[9] << 16)
            if extra is None:
                out.append(f)
                continue
            ts += 1
            head = f[1:-2]  # from len to the payload's end: the CRC's input, flag set
            head = head[:1] + bytes((head[1] | IFLAG_SIGNED,)) + head[2:]
            body = b"\xfd" + head + crc_pack(crc16(head + extra)) + ts_pack(link, ts)[:7]
            h = keyed.copy()
            h.update(body)
            out.append(body + h.digest()[:6])
        self._ts = ts
        return out
