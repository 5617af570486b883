"""The ``--signing-key FILE`` format, its timestamp companion and the CLI's answer to a bad file."""

from __future__ import annotations

import stat
from pathlib import Path

import pytest

from autopilot.lib.config_error import ConfigError
from autopilot.mavlink.signing import PARAMS, MessageSigning
from autopilot.params.registry import ParamStore
from autopilot.sitl.cli import main
from autopilot.sitl.signing_store import SigningKeyFile, attach_key_file, save_timestamp_at_exit

KEY = bytes(range(1, 33))


def test_raw_and_hex_keys_load(tmp_path: Path) -> None:
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    hexed = tmp_path / "hex.key"
    hexed.write_text("  " + KEY.hex().upper() + "\n")
    assert SigningKeyFile(raw).load() == (KEY, 0)
    assert SigningKeyFile(hexed).load() == (KEY, 0)


def test_raw_key_of_32_whitespace_bytes_is_raw(tmp_path: Path) -> None:
    p = tmp_path / "k"
    p.write_bytes(b" " * 31 + b"\n")  # exactly 32 bytes: taken as raw, not stripped to hex
    assert SigningKeyFile(p).load()[0] == b" " * 31 + b"\n"


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b"abc", "expected 32 raw bytes or 64 hex digits, got 3 bytes"),
        (b"g" * 64, "expected 32 raw bytes or 64 hex digits, got 64 bytes"),
        (KEY.hex().encode() + b"00", "got 66 bytes"),
        (bytes(32), "an all-zero key means 'no key'"),
        (b"0" * 64, "an all-zero key means 'no key'"),
    ],
)
def test_bad_key_files_name_the_file(tmp_path: Path, content: bytes, why: str) -> None:
    p = tmp_path / "bad.key"
    p.write_bytes(content)
    with pytest.raises(ConfigError) as exc:
        SigningKeyFile(p).load()
    assert str(exc.value).startswith(f"--signing-key: {p}: ") and why in str(exc.value)


def test_missing_file_means_no_key_yet_but_its_directory_must_exist(tmp_path: Path) -> None:
    assert SigningKeyFile(tmp_path / "later.key").load() == (None, 0)
    with pytest.raises(ConfigError, match="no such file and no directory"):
        SigningKeyFile(tmp_path / "nodir" / "k").load()
    with pytest.raises(ConfigError, match="is not a file"):
        SigningKeyFile(tmp_path).load()


def test_bad_timestamp_file_names_it(tmp_path: Path) -> None:
    p = tmp_path / "k"
    p.write_bytes(KEY)
    (tmp_path / "k.timestamp").write_text("soon\n")
    with pytest.raises(ConfigError, match=r"k\.timestamp: not a decimal timestamp"):
        SigningKeyFile(p).load()
    (tmp_path / "k.timestamp").write_text(f"{1 << 48}\n")
    with pytest.raises(ConfigError, match="out of range"):
        SigningKeyFile(p).load()


def test_installed_key_and_exit_timestamp_persist_owner_only(tmp_path: Path) -> None:
    p = tmp_path / "k"
    store = SigningKeyFile(p)
    signing = MessageSigning(ParamStore(PARAMS))
    attach_key_file(signing, store, *store.load())
    signing.install(KEY, 123)  # what SETUP_SIGNING does
    assert p.read_text() == KEY.hex() + "\n"
    assert stat.S_IMODE(p.stat().st_mode) == 0o600
    assert store.load() == (KEY, 123)
    signing.restore(KEY, 456)  # frames signed since
    save_timestamp_at_exit(signing, p)
    assert store.load() == (KEY, 456)
    signing.install(None)  # SETUP_SIGNING with a zero key: no key file any more
    assert not p.exists() and store.load() == (None, 456)


def test_reserved_timestamps_reach_the_file(tmp_path: Path) -> None:
    p = tmp_path / "k"
    p.write_text(KEY.hex())
    store = SigningKeyFile(p)
    signing = MessageSigning(ParamStore(PARAMS))
    attach_key_file(signing, store, *store.load())
    frame = bytes.fromhex("fd0900000001010000000000000000000000000000") + b"\0\0"  # HEARTBEAT
    (signed,) = signing.sign([frame], 0, 0)
    used = int.from_bytes(signed[-12:-6], "little")
    assert used == 1 and store.load() == (KEY, 1 + 1_000_000)  # 10 s (in 10 us) above it


def test_cli_bad_key_file_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    p = tmp_path / "bad.key"
    p.write_text("not a key\n")
    assert main(["run", "--signing-key", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(p) in err and err.startswith("hexsitl: error:")
