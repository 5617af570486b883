"""A streaming ULog encoder (PX4's log format, https://docs.px4.io/main/en/dev_log/ulog_file_format.html).

pyulog reads ULog but only writes it back from a whole file held in memory; a flight is
logged as it flies, so this writer appends messages to a buffered file and the caller
flushes it (the runner, once a wall second): after a crash the file is readable up to the
last flush, because ULog has no footer and every message carries its own length.

Layout written: the 16-byte header, the flag bits, then the definitions (formats, info,
initial parameters), then the data section (subscriptions, data, logged strings). Data
are packed little-endian without padding, in the order of the format's fields.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import BinaryIO, Final

ULOG_MAGIC: Final = b"ULog\x01\x12\x35"
ULOG_VERSION: Final = 1
_MSG_HEADER: Final = struct.Struct("<HB")

TYPE_CODES: Final[dict[str, str]] = {
    "int8_t": "b",
    "uint8_t": "B",
    "int16_t": "h",
    "uint16_t": "H",
    "int32_t": "i",
    "uint32_t": "I",
    "int64_t": "q",
    "uint64_t": "Q",
    "float": "f",
    "double": "d",
    "bool": "?",
    "char": "c",
}
"""ULog's field types and their struct codes."""

LOG_LEVEL_INFO: Final = ord("6")
"""ULog logged-string levels are the ASCII digits of syslog's levels ('6' = info)."""


def _field_code(field_type: str) -> str:
    """struct code of one field: ``float`` -> ``f``, ``float[4]`` -> ``4f``."""
    if field_type.endswith("]"):
        base, _, count = field_type[:-1].partition("[")
        return f"{int(count)}{TYPE_CODES[base]}"
    return TYPE_CODES[field_type]


class UlogTopic:
    """One logged topic: its format, its message id and the packer of its data."""

    __slots__ = ("_body_size", "_packer", "fields", "msg_id", "name")

    def __init__(self, name: str, fields: Sequence[tuple[str, str]], msg_id: int) -> None:
        if not fields or fields[0] != ("uint64_t", "timestamp"):
            raise ValueError(f"ULog topic {name}: the first field must be uint64_t timestamp")
        self.name = name
        self.fields = tuple(fields)
        self.msg_id = msg_id
        codes = "".join(_field_code(t) for t, _ in fields)
        # one packer for the whole message: header (fixed size, 'D'), msg id, fields
        self._packer = struct.Struct("<HBH" + codes)
        self._body_size = self._packer.size - _MSG_HEADER.size

    def format_text(self) -> bytes:
        return (self.name + ":" + "".join(f"{t} {n};" for t, n in self.fields)).encode()

    def pack(self, values: Sequence[object]) -> bytes:
        """The whole 'D' message (header included) for ``values`` in field order, arrays
        flattened."""
        return self._packer.pack(self._body_size, 0x44, self.msg_id, *values)


class UlogWriter:
    """Appends a ULog to ``path``; definitions first (``define``/``info``/``param``), then
    ``begin_data`` once, then ``write``/``log`` as the flight goes."""

    def __init__(self, path: Path, start_us: int) -> None:
        self.path = path
        self._file: BinaryIO | None = path.open("wb")
        self._write: Callable[[bytes], object] = self._file.write
        self._topics: list[UlogTopic] = []
        self._data_started = False
        self._write_raw(ULOG_MAGIC + bytes([ULOG_VERSION]) + struct.pack("<Q", start_us))
        # flag bits: no compat/incompat flags, no appended data
        self._message("B", bytes(16) + struct.pack("<3Q", 0, 0, 0))

    def define(self, name: str, fields: Sequence[tuple[str, str]]) -> UlogTopic:
        """Declare a topic (its format) before the data section starts."""
        self._require_definitions(f"topic {name}")
        topic = UlogTopic(name, fields, len(self._topics))
        self._topics.append(topic)
        self._message("F", topic.format_text())
        return topic

    def info(self, name: str, value: str) -> None:
        """An information message (``sys_name``, ``ver_sw``...), a string value."""
        self._require_definitions(f"info {name}")
        raw = value.encode()
        key = f"char[{len(raw)}] {name}".encode()
        self._message("I", bytes([len(key)]) + key + raw)

    def param(self, name: str, value: float, is_int: bool) -> None:
        """A parameter: int32_t or float as PX4 logs them (initial values, or later changes)."""
        key = f"{'int32_t' if is_int else 'float'} {name}".encode()
        raw = struct.pack("<i", int(value)) if is_int else struct.pack("<f", value)
        self._message("P", bytes([len(key)]) + key + raw)

    def begin_data(self) -> None:
        """End the definitions: subscribe every topic (multi id 0)."""
        self._require_definitions("the data section")
        self._data_started = True
        for t in self._topics:
            self._message("A", struct.pack("<BH", 0, t.msg_id) + t.name.encode())

    def write(self, topic: UlogTopic, values: Sequence[object]) -> None:
        """One sample of ``topic``; ``values[0]`` is its timestamp in microseconds."""
        self._write(topic.pack(values))

    def log(self, timestamp_us: int, text: str, level: int = LOG_LEVEL_INFO) -> None:
        """A logged string (PX4's console messages: what STATUSTEXT carries)."""
        self._message("L", struct.pack("<BQ", level, timestamp_us) + text.encode()[:1000])

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
            self._write = self._write_raw

    def _require_definitions(self, what: str) -> None:
        if self._data_started:
            raise RuntimeError(f"ULog {self.path}: {what} after the data section started")

    def _message(self, kind: str, body: bytes) -> None:
        self._write_raw(_MSG_HEADER.pack(len(body), ord(kind)) + body)

    def _write_raw(self, data: bytes) -> None:
        if self._file is None:
            raise RuntimeError(f"ULog {self.path} is closed")
        self._file.write(data)
