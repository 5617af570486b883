"""The lockstep runner sends exactly what the endpoint has due at each tick.

``Runner._run_lockstep`` looks at the sockets only every LOCKSTEP_LOOK_NS of wall time and
hands ``outgoing`` the wall time of the last look, not a fresh reading: neither may change
what goes out. A real headless run (UDP to a socket of this test, a .tlog) is compared with
a second vehicle of the same seed and plan stepped by hand, tick by tick, with
``ep.outgoing`` whenever its ``wake_us`` is due: the same frames in the same order. The
runner packs each look's frames into shared datagrams, so those are compared as a byte
stream, and each datagram must hold whole frames within MAX_DATAGRAM_BYTES.
"""

from __future__ import annotations

import asyncio
import socket
import struct
from pathlib import Path

from autopilot.sitl.runner import MAX_DATAGRAM_BYTES, Runner, RunOptions, datagrams
from autopilot.sitl.vehicle import Vehicle, VehicleConfig
from autopilot.tools.bench import standard_mission

SIM_S = 4.0  # on the ground, arming, take-off: heartbeats, STATUSTEXTs and every stream


def _vehicle(plan: Path) -> Vehicle:
    v = Vehicle(VehicleConfig(auto_start=True, links=1, seed=3))
    v.preload_plan(plan)
    return v


def _tlog_frames(path: Path) -> list[bytes]:
    """The frames of a .tlog: each an 8-byte big-endian unix-us stamp, then the frame
    (MAVLink 2: 10 header bytes + payload length + 2 CRC)."""
    data = path.read_bytes()
    out: list[bytes] = []
    i = 0
    while i < len(data):
        i += 8
        n = 10 + data[i + 1] + 2
        out.append(data[i : i + n])
        i += n
    return out


def _received(sock: socket.socket) -> list[bytes]:
    out: list[bytes] = []
    sock.setblocking(False)
    while True:
        try:
            out.append(sock.recv(65536))
        except BlockingIOError:
            return out


def test_lockstep_run_sends_the_frames_of_a_plain_tick_loop(tmp_path: Path) -> None:
    plan = standard_mission(tmp_path / "m.plan")
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    rx.bind(("127.0.0.1", 0))
    try:
        options = RunOptions(
            speedup=None, exit_after_s=SIM_S, log_dir=tmp_path / "log", gcs_link=False,
            quiet=True, api_local_port=0, api_remote_port=rx.getsockname()[1],
        )  # fmt: skip
        ran = _vehicle(plan)
        asyncio.run(Runner(ran, options).run())
        sent = _received(rx)
    finally:
        rx.close()

    ref = _vehicle(plan)
    ep = ref.links[0]
    expected = datagrams(ep.outgoing(ref.now_us, 0))  # the runner's first look, before a tick
    while ref.now_us < ran.now_us:
        ref.tick()
        if ep.wake_us <= ref.now_us:
            expected.extend(datagrams(ep.outgoing(ref.now_us, 0)))

    assert ran.now_us >= SIM_S * 1e6
    assert len(expected) > 4 * SIM_S  # > 4 datagrams per second: the vehicle really spoke
    assert b"".join(sent) == b"".join(expected)
    for d in sent:  # whole MAVLink 2 frames, back to back, within the MTU-safe size
        assert len(d) <= MAX_DATAGRAM_BYTES
        i = 0
        while i < len(d):
            assert d[i] == 253
            i += 10 + d[i + 1] + 2
        assert i == len(d)
    assert len(sent) < len(expected)  # a look's frames share datagrams
    frames = _tlog_frames(tmp_path / "log" / "flight.tlog")
    assert b"".join(frames) == b"".join(expected)
    # the tlog holds whole frames only: every one starts with MAVLink 2's STX
    assert {f[0] for f in frames} == {253}
    assert struct.unpack(">Q", (tmp_path / "log" / "flight.tlog").read_bytes()[:8])[0] > 0
