"""MAVLink 2 framing for one link: encode with our ids and sequence, parse peer datagrams.

Wraps pymavlink's generated ``common`` dialect directly (explicit dialect, no environment
variables, no ``mavutil``). Parsing never raises: malformed frames, bad CRCs and stray bytes
are counted and dropped, because a peer's bad input must not reach the flight stack.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2
from pymavlink.dialects.v20.common import MAVLink_message as MAVLinkMessage

__all__ = ["Codec", "MAVLinkMessage"]


class Codec:
    """Encoder (our sysid/compid, rolling seq) and datagram parser for one link."""

    __slots__ = ("_enc", "_parser", "bad_frames", "frames_in", "frames_out", "unknown_frames")

    def __init__(self, sysid: int, compid: int) -> None:
        if not (1 <= sysid <= 255 and 0 <= compid <= 255):
            raise ValueError(f"bad MAVLink ids sysid={sysid} compid={compid}")
        self._enc = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._parser = self._new_parser()
        self.bad_frames = 0
        self.unknown_frames = 0
        self.frames_in = 0
        self.frames_out = 0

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
        buf = bytes(msg.pack(self._enc))
        self._enc.seq = (self._enc.seq + 1) & 0xFF
        self.frames_out += 1
        return buf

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
        else:
            self.frames_in += 1
            out.append(m)
