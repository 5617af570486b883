"""MAVLink parameter protocol (v1) over the one registry, :class:`ParamStore`.

Floats go out as MAV_PARAM_TYPE_REAL32; integer params as MAV_PARAM_TYPE_INT32 with the
int32 bytes carried in the float field (PX4 style), which is what MAVSDK and QGC expect.
A full list is paced over ``outgoing`` calls so thousands of values do not leave in one
burst and overflow a client's socket buffer.

Known limit of the bytewise encoding in Python: an int32 whose bytes form a signalling NaN
(2139095041..2143289343 and -8388607..-4194305) is quietened on its way through a Python
float. No parameter range comes near those values.
"""

from __future__ import annotations

import struct
from collections import deque
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import MAVLinkMessage
from autopilot.mavlink.events import Event, ParamChanged
from autopilot.params.registry import ParamError, ParamStore

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT32 = mavlink2.MAV_PARAM_TYPE_INT32

_F32 = struct.Struct("<f")
_I32 = struct.Struct("<i")
_U32 = struct.Struct("<I")

# Integer wire types: (bits, signed). The value sits bytewise in the low bytes.
_INT_TYPES: dict[int, tuple[int, bool]] = {
    mavlink2.MAV_PARAM_TYPE_UINT8: (8, False),
    mavlink2.MAV_PARAM_TYPE_INT8: (8, True),
    mavlink2.MAV_PARAM_TYPE_UINT16: (16, False),
    mavlink2.MAV_PARAM_TYPE_INT16: (16, True),
    mavlink2.MAV_PARAM_TYPE_UINT32: (32, False),
    mavlink2.MAV_PARAM_TYPE_INT32: (32, True),
}

NotifyFn = Callable[[int, str], None]


def int_to_wire(value: int) -> float:
    """The float whose four bytes are ``value`` as int32 (PX4's bytewise encoding)."""
    return float(_F32.unpack(_I32.pack(int(value)))[0])


def wire_to_int(value: float, param_type: int = INT32) -> int:
    """Inverse of :func:`int_to_wire` for any integer MAV_PARAM_TYPE."""
    bits, signed = _INT_TYPES.get(param_type, (32, True))
    raw = _U32.unpack(_F32.pack(value))[0] & ((1 << bits) - 1)
    if signed and raw >= 1 << (bits - 1):
        raw -= 1 << bits
    return raw


def _fits_int32(v: float) -> bool:
    return -(2**31) <= v <= 2**31 - 1


class ParamProtocol:
    """Answers PARAM_REQUEST_LIST / _READ / PARAM_SET for one link."""

    def __init__(self, params: ParamStore, notify: NotifyFn, per_call: int = 50) -> None:
        if per_call < 1:
            raise ValueError("per_call must be >= 1")
        self._params = params
        self._notify = notify
        self.per_call = per_call
        self._list: deque[int] = deque()
        self._immediate: list[MAVLinkMessage] = []
        self.refused = 0

    @property
    def pending(self) -> bool:
        return bool(self._list or self._immediate)

    def value_message(self, name: str) -> MAVLinkMessage:
        p = self._params
        d = p.definition(name)
        v = p.get(name)
        wire_type = INT32 if d.is_int else REAL32
        wire = int_to_wire(round(v)) if d.is_int else v
        return mavlink2.MAVLink_param_value_message(
            name.encode("ascii"), wire, wire_type, len(p), p.index_of(name)
        )

    def handle(self, msg: MAVLinkMessage) -> list[Event]:
        t = msg.get_type()
        p = self._params
        if t == "PARAM_REQUEST_LIST":
            self._list = deque(range(len(p)))  # a new list request restarts the list
        elif t == "PARAM_REQUEST_READ":
            name = msg.param_id
            if msg.param_index >= 0:
                if msg.param_index < len(p):
                    self._immediate.append(self.value_message(p.name_at(msg.param_index)))
            elif name in p:
                self._immediate.append(self.value_message(name))
        elif t == "PARAM_SET":
            return self._on_set(msg)
        return []

    def _on_set(self, msg: MAVLinkMessage) -> list[Event]:
        p = self._params
        name = msg.param_id
        if name not in p:
            self.refused += 1
            self._notify(mavlink2.MAV_SEVERITY_WARNING, f"Unknown parameter {name}")
            return []
        d = p.definition(name)
        value: float = msg.param_value
        if d.is_int and msg.param_type in _INT_TYPES:
            value = float(wire_to_int(value, msg.param_type))
        old = p.get(name)
        try:
            if d.is_int and not _fits_int32(value):
                raise ParamError(f"{name}: value {value:g} is not an int32")
            stored = p.set(name, value)
        except ParamError as exc:
            self.refused += 1
            self._notify(mavlink2.MAV_SEVERITY_WARNING, f"Param refused: {exc}")
            stored = old
        self._immediate.append(self.value_message(name))
        return [ParamChanged(name, stored)] if stored != old else []

    def due(self) -> list[MAVLinkMessage]:
        """Answers to reads and sets, then up to ``per_call`` values of a running list."""
        out = self._immediate
        self._immediate = []
        names = self._params.names() if self._list else ()
        for _ in range(min(self.per_call, len(self._list))):
            out.append(self.value_message(names[self._list.popleft()]))
        return out
