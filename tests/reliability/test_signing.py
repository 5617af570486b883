"""MAVLink 2 signing against the real vehicle process, pymavlink's signing on the client side.

The matrix (issue 11): a PARAM_SET and a COMMAND_LONG (REQUEST_MESSAGE) sent unsigned,
signed with a wrong key ("bad"), signed with the vehicle's key ("good") and the good
COMMAND_LONG's bytes again ("replay"), to a vehicle started with ``--signing-key``, with
MAV_SIGN_CFG 1 (required) and then 0 (off): which are executed.
Every frame the vehicle sends must verify with the key. SETUP_SIGNING from an unsigned link
installs a key while none is set, a restarted vehicle signs above the stored timestamp, and
after ``kill -9`` the stored timestamp is above every one the killed run used.
"""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from tests.integration.vehicle_process import VehicleProcess, start_vehicle

pytestmark = pytest.mark.integration

KEY = bytes(range(1, 33))
WRONG_KEY = bytes(range(201, 233))
GCS = (255, 190)
VEHICLE = (1, 1)
EPOCH_2015_S = 1_420_070_400
REQUEST_MESSAGE = 512
AUTOPILOT_VERSION = 148
PARAM = b"MIS_TAKEOFF_ALT"
WAIT_S = 0.6  # the vehicle answers within a tick or two at real time


def now_10us() -> int:
    return int((time.time() - EPOCH_2015_S) * 100_000)


def encoder(key: bytes | None) -> mavlink2.MAVLink:
    mav = mavlink2.MAVLink(None, *GCS)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = now_10us()
    return mav


def stamp(msg: mavlink2.MAVLink_message) -> int:
    return int.from_bytes(bytes(msg.get_msgbuf()[-12:-6]), "little")


class Station:
    """A ground station on the vehicle's API port: three encoders (unsigned, wrong key,
    right key) and a parser holding the key, which counts any frame that fails to verify."""

    def __init__(self, sock: socket.socket, verify: bool = True) -> None:
        self.sock = sock
        self.peer: tuple[str, int] | None = None
        self.rx = mavlink2.MAVLink(None)
        self.rx.robust_parsing = True
        self.frames = 0
        self.unverified = 0
        if verify:
            self.verify_from_now()
        self.enc = {"unsigned": encoder(None), "bad": encoder(WRONG_KEY), "good": encoder(KEY)}
        self.last_good = b""
        self.rows = 0

    def verify_from_now(self) -> None:
        """From now on every frame must verify with KEY (the counts restart)."""
        self.rx.signing.secret_key = KEY
        self.frames = self.unverified = 0

    def pump(
        self, seconds: float, until: Callable[[mavlink2.MAVLink_message], bool] | None = None
    ) -> list[mavlink2.MAVLink_message]:
        """What the vehicle sends for ``seconds``, or until a message matching ``until``."""
        out: list[mavlink2.MAVLink_message] = []
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.sock.settimeout(left)
            try:
                data, addr = self.sock.recvfrom(65536)
            except TimeoutError:
                break
            self.peer = addr
            for m in self.rx.parse_buffer(data) or []:
                self.frames += 1
                if isinstance(m, mavlink2.MAVLink_bad_data):
                    self.unverified += 1
                else:
                    out.append(m)
            if until is not None and any(until(m) for m in out):
                break
        return out

    def send(self, kind: str, msg: mavlink2.MAVLink_message) -> None:
        """Send ``msg`` unsigned, signed with the wrong key ("bad"), signed ("good"), or
        ("replay") the bytes of the last "good" frame again."""
        assert self.peer is not None, "no frame from the vehicle yet"
        if kind == "replay":
            frame = self.last_good
        else:
            frame = bytes(msg.pack(self.enc[kind]))
            if kind == "good":
                self.last_good = frame
        self.sock.sendto(frame, self.peer)

    def param(self, kind: str, name: bytes, value: float, ptype: int = 9) -> float | None:
        """PARAM_SET by ``kind``; the PARAM_VALUE answer, None if there was none."""
        self.send(kind, mavlink2.MAVLink_param_set_message(*VEHICLE, name, value, ptype))
        vals = [m.param_value for m in self.pump(WAIT_S, _param_value) if _param_value(m)]
        return vals[-1] if vals else None

    def stored(self) -> float:
        self.send("good", mavlink2.MAVLink_param_request_read_message(*VEHICLE, PARAM, -1))
        vals = [m.param_value for m in self.pump(WAIT_S, _param_value) if _param_value(m)]
        assert vals, "no PARAM_VALUE for a signed PARAM_REQUEST_READ"
        return float(vals[-1])

    def command_acked(self, kind: str) -> bool:
        self.send(kind, mavlink2.MAVLink_command_long_message(
            *VEHICLE, REQUEST_MESSAGE, 0, AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))  # fmt: skip
        return any(_ack(m) for m in self.pump(WAIT_S, _ack))

    def row(self) -> dict[str, tuple[bool, bool]]:
        """kind -> (PARAM_SET applied, COMMAND_LONG acknowledged) for the matrix."""
        executed: dict[str, tuple[bool, bool]] = {}
        for i, kind in enumerate(("unsigned", "bad", "good")):
            value = 11.0 + i + 10 * self.rows
            answer = self.param(kind, PARAM, value)
            applied = self.stored() == value
            assert (answer == value) == applied  # an answer only when it was applied
            executed[kind] = (applied, self.command_acked(kind))
        # the "good" COMMAND_LONG's bytes once more; PARAM_SET cannot show a replay
        executed["replay"] = (False, self.command_acked("replay"))
        self.rows += 1
        return executed


def _param_value(m: mavlink2.MAVLink_message) -> bool:
    return bool(m.get_type() == "PARAM_VALUE")


def _ack(m: mavlink2.MAVLink_message) -> bool:
    return bool(m.get_type() == "COMMAND_ACK" and m.command == REQUEST_MESSAGE)


def as_int32(value: int) -> float:
    """An INT32 parameter's value as PARAM_SET carries it: its bytes in the float (PX4)."""
    return float(struct.unpack("<f", struct.pack("<i", value))[0])


def run_vehicle(
    tmp: Path, key_file: Path, cfg: int | None = None
) -> tuple[VehicleProcess, socket.socket]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    extra = ["--signing-key", str(key_file)]
    if cfg is not None:
        pfile = tmp / f"sign{cfg}.params"
        pfile.write_text(f"MAV_SIGN_CFG {cfg}\n")
        extra += ["--params", str(pfile)]
    vp = start_vehicle(tmp, client_port=sock.getsockname()[1], speedup="1", log_dir=None,
                       extra=tuple(extra))  # fmt: skip
    return vp, sock


def stop(vp: VehicleProcess, sock: socket.socket) -> None:
    sock.close()
    assert vp.stop() == 0, vp.console()


@pytest.mark.timeout(60)
def test_signing_matrix(tmp_path: Path) -> None:
    """Started with MAV_SIGN_CFG 1 from --params, then switched to 0 by a signed PARAM_SET."""
    key_file = tmp_path / "key.hex"
    key_file.write_text(KEY.hex() + "\n")
    vp, sock = run_vehicle(tmp_path, key_file, cfg=1)
    try:
        st = Station(sock)
        st.pump(0.5)  # heartbeats: learn the vehicle's address
        assert st.peer is not None and st.frames > 0
        required = st.row()
        assert st.param("good", b"MAV_SIGN_CFG", as_int32(0), 6) == as_int32(0)
        off = st.row()
        st.pump(0.3)
        frames, unverified = st.frames, st.unverified
    finally:
        stop(vp, sock)
    print("\n(PARAM_SET applied, COMMAND_LONG acked) by frame kind")
    print(f"MAV_SIGN_CFG=1 (required): {required}\nMAV_SIGN_CFG=0 (off):      {off}")
    print(f"vehicle frames {frames}, not verifying with the key: {unverified}")
    assert required == {
        "unsigned": (False, False),
        "bad": (False, False),
        "good": (True, True),
        "replay": (False, False),
    }
    assert off == {
        "unsigned": (True, True),
        "bad": (True, True),
        "good": (True, True),
        "replay": (False, True),
    }
    assert unverified == 0 and frames > 20  # every outgoing frame signed with the key
    # counted at exit: dropped while required 2 unsigned + 2 bad + 1 replay; counted while
    # off too: bad signatures 2 + 2, replays 1 + 1
    assert "dropped 5 (unsigned 2); bad signatures 4, replays 2," in vp.console()


@pytest.mark.timeout(90)
def test_setup_signing_installs_a_key_and_restarts_sign_above_the_stored_timestamp(
    tmp_path: Path,
) -> None:
    key_file = tmp_path / "state" / "key.hex"
    key_file.parent.mkdir()
    vp, sock = run_vehicle(tmp_path, key_file)  # no key yet: the file does not exist
    try:
        st = Station(sock, verify=False)
        msgs = st.pump(0.5)
        assert msgs and all(m.get_msgbuf()[2] & 1 == 0 for m in msgs)  # no key: unsigned
        assert st.command_acked("bad")  # no key: a bogus signature cannot be judged (PX4)
        st.send("unsigned", mavlink2.MAVLink_setup_signing_message(
            *VEHICLE, list(KEY), now_10us()))  # fmt: skip
        after = st.pump(2.0, lambda m: m.get_type() == "STATUSTEXT")
        texts = [m.text for m in after if m.get_type() == "STATUSTEXT"]
        assert "Signing key installed by SETUP_SIGNING" in texts
        assert after[-1].get_msgbuf()[2] & 1  # signed from then on
        assert key_file.read_text().strip() == KEY.hex()
        st.verify_from_now()
        assert st.param("good", b"MAV_SIGN_CFG", as_int32(1), 6) == as_int32(1)
        assert not st.command_acked("unsigned") and st.command_acked("good")
        last = max(stamp(m) for m in st.pump(0.5))
        frames, unverified = st.frames, st.unverified
    finally:
        stop(vp, sock)
    assert frames > 0 and unverified == 0
    stored = int((key_file.parent / "key.hex.timestamp").read_text())
    assert stored >= last
    # a stored timestamp one hour ahead of the wall clock: the next run must sign above it
    ahead = now_10us() + 3600 * 100_000
    (key_file.parent / "key.hex.timestamp").write_text(f"{ahead}\n")
    vp, sock = run_vehicle(tmp_path, key_file)
    try:
        st = Station(sock)
        first = st.pump(0.5)
        assert first and st.unverified == 0  # the stored key signs the new run
        assert min(stamp(m) for m in first) > ahead > last
        vp.kill()  # SIGKILL: no clean exit writes the timestamp
        killed_last = max(stamp(m) for m in first + st.pump(0.2))
    finally:
        sock.close()
        vp.stop()
    # what was reserved while signing is above everything the killed run sent
    assert int((key_file.parent / "key.hex.timestamp").read_text()) > killed_last
