"""The signing key file of ``--signing-key FILE`` and the timestamp kept beside it.

``FILE`` holds the 32-byte secret key, either as 32 raw bytes or as 64 hexadecimal digits
(whitespace around them ignored; what ``secrets.token_hex(32)`` or
``head -c 32 /dev/urandom`` writes). A missing ``FILE`` in an existing directory means "no
key yet": the vehicle starts unsigned and the first SETUP_SIGNING writes its key there, as
PX4 writes ``mavlink/mavlink-sign.bin``. ``FILE.timestamp`` holds a signing timestamp
(decimal, 10 us units since 2015-01-01 UTC) at or above every one used: reserved 10 s
ahead while signing, the last one used at a clean exit. A restarted vehicle signs above it,
even after ``kill -9`` or a wall clock that stepped back.
"""

from __future__ import annotations

import os
import string
import sys
from pathlib import Path

from autopilot.lib.config_error import ConfigError
from autopilot.mavlink.signing import KEY_LEN, MessageSigning

_HEX = frozenset(string.hexdigits)


def parse_key(data: bytes, path: Path) -> bytes:
    """The key in a key file's content; ConfigError naming ``path`` if it is not one."""
    if len(data) == KEY_LEN:
        key = data
    else:
        text = data.strip()
        if len(text) != 2 * KEY_LEN or not all(chr(b) in _HEX for b in text):
            raise ConfigError(
                f"--signing-key: {path}: expected {KEY_LEN} raw bytes or {2 * KEY_LEN} hex "
                f"digits, got {len(data)} bytes"
            )
        key = bytes.fromhex(text.decode("ascii"))
    if not any(key):
        raise ConfigError(f"--signing-key: {path}: an all-zero key means 'no key'")
    return key


class SigningKeyFile:
    """Reads and writes one key file and its ``.timestamp`` companion."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.timestamp_path = path.with_name(path.name + ".timestamp")

    def load(self) -> tuple[bytes | None, int]:
        """(key or None when the file does not exist yet, stored timestamp or 0)."""
        p = self.path
        if p.exists() and not p.is_file():
            raise ConfigError(f"--signing-key: {p} is not a file")
        if not p.exists():
            if not p.parent.is_dir():
                raise ConfigError(f"--signing-key: {p}: no such file and no directory for it")
            return None, self._load_timestamp()
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise ConfigError(f"--signing-key: {p}: {exc.strerror}") from None
        return parse_key(data, p), self._load_timestamp()

    def _load_timestamp(self) -> int:
        tp = self.timestamp_path
        if not tp.exists():
            return 0
        try:
            text = tp.read_text().strip()
            value = int(text)
        except (OSError, ValueError, UnicodeDecodeError):
            raise ConfigError(f"--signing-key: {tp}: not a decimal timestamp") from None
        if not 0 <= value < 1 << 48:
            raise ConfigError(f"--signing-key: {tp}: timestamp {value} out of range 0..2^48-1")
        return value

    def save_key(self, key: bytes | None, timestamp: int) -> None:
        """Store ``key`` (hex, owner-only) or remove the file when the key was cleared."""
        if key is None:
            self.path.unlink(missing_ok=True)
        else:
            _write_private(self.path, key.hex() + "\n")
        self.save_timestamp(timestamp)

    def save_timestamp(self, timestamp: int, sync: bool = True) -> None:
        _write_private(self.timestamp_path, f"{timestamp}\n", sync)


def _write_private(path: Path, text: str, sync: bool = True) -> None:
    """Replace ``path`` atomically with ``text``, readable by the owner only (``sync``:
    on the disk before returning, not only in the page cache)."""
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(text)
        if sync:
            f.flush()
            os.fsync(f.fileno())
    os.replace(tmp, path)


def attach_key_file(
    signing: MessageSigning, store: SigningKeyFile, key: bytes | None, stored: int
) -> None:
    """Give ``signing`` what ``store.load()`` read, and store every key SETUP_SIGNING
    installs in ``store``, and the timestamps it reserves while signing."""
    signing.restore(key, stored)
    path = store.path

    def persist(new_key: bytes | None, timestamp: int) -> None:
        try:
            store.save_key(new_key, timestamp)
        except OSError as exc:  # the key still works for this run; say why it will not persist
            print(f"hexsitl: warning: {path}: signing key not stored: {exc}", file=sys.stderr)

    def reserve(timestamp: int) -> None:
        try:
            store.save_timestamp(timestamp, sync=False)  # a process crash keeps the page cache
        except OSError as exc:
            print(f"hexsitl: warning: {path}: signing timestamp not stored: {exc}", file=sys.stderr)

    signing.on_key_change = persist
    signing.on_reserve = reserve


def save_timestamp_at_exit(signing: MessageSigning, path: Path) -> None:
    """Write the last timestamp used, so that the next run signs above it."""
    if signing.key is None:
        return
    try:
        SigningKeyFile(path).save_timestamp(signing.timestamp)
    except OSError as exc:
        print(f"hexsitl: warning: {path}: signing timestamp not stored: {exc}", file=sys.stderr)
