"""The .tlog written by TlogWriter is read back by pymavlink and mavlogdump."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import Codec
from autopilot.mavlink.tlog import TlogWriter

T0_US = 1_700_000_000_000_000  # 2023-11-14 22:13:20 UTC


def write_sample(path: Path) -> list[bytes]:
    c = Codec(1, 1)
    frames = [
        c.encode(mavlink2.MAVLink_heartbeat_message(13, 12, 1, 0, 3, 3)),
        c.encode(mavlink2.MAVLink_statustext_message(6, b"takeoff", 0, 0)),
        c.encode(mavlink2.MAVLink_attitude_message(1000, 0.1, -0.2, 0.3, 0, 0, 0)),
    ]
    with TlogWriter(path) as w:
        for i, f in enumerate(frames):
            w.write(T0_US + i * 250_000, f)
    return frames


def test_layout_is_big_endian_stamp_then_frame(tmp_path: Path) -> None:
    p = tmp_path / "a.tlog"
    frames = write_sample(p)
    data = p.read_bytes()
    assert data[:8] == struct.pack(">Q", T0_US)
    assert data[8 : 8 + len(frames[0])] == frames[0]
    assert len(data) == sum(8 + len(f) for f in frames)


def test_mavutil_reads_frames_and_timestamps(tmp_path: Path) -> None:
    p = tmp_path / "b.tlog"
    write_sample(p)
    log = mavutil.mavlink_connection(str(p), dialect="common")
    got = []
    while (m := log.recv_match()) is not None:
        got.append((m.get_type(), round(m._timestamp, 2)))
    log.close()
    t0 = T0_US / 1e6
    assert got == [
        ("HEARTBEAT", round(t0, 2)),
        ("STATUSTEXT", round(t0 + 0.25, 2)),
        ("ATTITUDE", round(t0 + 0.5, 2)),
    ]


def test_mavlogdump_prints_them(tmp_path: Path) -> None:
    p = tmp_path / "c.tlog"
    write_sample(p)
    script = Path(sys.executable).parent / "mavlogdump.py"
    out = subprocess.run(
        [sys.executable, str(script), "--dialect", "common", str(p)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    ).stdout
    assert "HEARTBEAT" in out and "ATTITUDE" in out
    assert "takeoff" in out
