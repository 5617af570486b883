"""MAVLink 2 signing on one link, with pymavlink's own signing on the client side.

The client signs with pymavlink (``MAVLink.signing``); the vehicle's frames are checked by
a pymavlink parser holding the key, which raises on (and counts) any frame that does not
verify. Table of what a link accepts:

    key   MAV_SIGN_CFG   unsigned   bad signature   good   replay
    no    any            yes        yes             yes    yes
    yes   0              yes        yes (counted)   yes    yes (counted)
    yes   1 / 2          no         no              yes    no
"""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.endpoint import LinkEndpoint
from autopilot.mavlink.events import CommandRequest, PeerHeartbeat
from autopilot.mavlink.mission_store import MissionStore
from autopilot.mavlink.signing import (
    PARAMS,
    SIGNATURE_LEN,
    MessageSigning,
    Verdict,
    timestamp_10us,
)
from autopilot.navigation.mission_validation import validate_item, validate_plan
from autopilot.params.registry import ParamStore
from tests.protocol.fake_gcs import GCS, VEHICLE, FakeTelemetry, make_params

KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(101, 133))
ARM = 400
CLIENT_TS = 5_000_000_000  # 10 us units: ~14 h after 2015-01-01; any fixed value works


def params() -> ParamStore:
    base = make_params()
    return ParamStore([*PARAMS, *(base.definition(n) for n in base.names())])


def link(key: bytes | None = None, cfg: int = 0) -> tuple[LinkEndpoint, MessageSigning]:
    p = params()
    p.set("MAV_SIGN_CFG", cfg)
    ep = LinkEndpoint(1, 1, p, MissionStore(), FakeTelemetry(), validate_item, validate_plan)
    signing = MessageSigning(p, key)
    ep.set_signing(signing, link_id=2)
    return ep, signing


def client(key: bytes | None, ts: int = CLIENT_TS, link_id: int = 0) -> mavlink2.MAVLink:
    mav = mavlink2.MAVLink(None, *GCS)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = ts
        mav.signing.link_id = link_id
    return mav


def arm_frame(mav: mavlink2.MAVLink) -> bytes:
    return bytes(mav.command_long_encode(*VEHICLE, ARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav))


def commands(ep: LinkEndpoint, frame: bytes, wall_us: int = 0) -> list[int]:
    return [e.command for e in ep.receive(frame, 0, wall_us) if isinstance(e, CommandRequest)]


def verify(key: bytes, frames: list[bytes]) -> list[mavlink2.MAVLink_message]:
    """Parse the vehicle's frames as a key-holding pymavlink client; every one must verify."""
    rx = mavlink2.MAVLink(None)
    rx.signing.secret_key = key
    msgs = [m for f in frames for m in rx.parse_buffer(f) or []]
    assert rx.signing.goodsig_count == len(frames) == len(msgs)
    assert rx.signing.badsig_count == 0 and rx.signing.reject_count == 0
    return msgs


# ---- incoming -------------------------------------------------------------------------


@pytest.mark.parametrize("cfg", [0, 1, 2])
def test_without_a_key_everything_is_accepted(cfg: int) -> None:
    ep, signing = link(None, cfg)
    assert commands(ep, arm_frame(client(None))) == [ARM]
    assert commands(ep, arm_frame(client(OTHER_KEY))) == [ARM]  # cannot be verified: as PX4
    assert ep.signing_dropped == 0 and signing.counters.good == 0


@pytest.mark.parametrize(
    ("cfg", "unsigned", "bad", "good"),
    [(0, [ARM], [ARM], [ARM]), (1, [], [], [ARM]), (2, [], [], [ARM])],
)
def test_matrix_unsigned_bad_good(
    cfg: int, unsigned: list[int], bad: list[int], good: list[int]
) -> None:
    ep, signing = link(KEY, cfg)
    assert commands(ep, arm_frame(client(None))) == unsigned
    assert commands(ep, arm_frame(client(OTHER_KEY))) == bad
    assert commands(ep, arm_frame(client(KEY))) == good
    c = signing.counters
    assert (c.good, c.bad_signature) == (1, 1)
    assert (c.unsigned_dropped, c.unsigned_accepted) == ((1, 0) if cfg else (0, 1))
    assert ep.signing_dropped == (2 if cfg else 0)


def test_a_bogus_signature_on_a_valid_frame_is_dropped() -> None:
    """The case measured on main: a frame flagged signed whose signature bytes are junk."""
    ep, signing = link(KEY, 1)
    frame = bytearray(arm_frame(client(KEY)))
    frame[-1] ^= 0xFF  # the CRC does not cover the signature: the frame still parses
    assert commands(ep, bytes(frame)) == []
    assert signing.counters.bad_signature == 1


def test_replayed_frame_and_older_timestamp_are_dropped() -> None:
    ep, signing = link(KEY, 1)
    mav = client(KEY)
    first = arm_frame(mav)
    second = arm_frame(mav)
    assert commands(ep, second) == [ARM]
    assert commands(ep, second) == []  # the same frame again: timestamp not newer
    assert commands(ep, first) == []  # signed correctly, but older than the last one
    assert signing.counters.replayed == 2
    assert commands(ep, arm_frame(mav)) == [ARM]  # the stream goes on


def test_streams_are_per_sysid_compid_and_link_id() -> None:
    ep, _ = link(KEY, 1)
    assert commands(ep, arm_frame(client(KEY, ts=CLIENT_TS, link_id=0))) == [ARM]
    # the same timestamp on another link id of the same peer is another stream
    assert commands(ep, arm_frame(client(KEY, ts=CLIENT_TS, link_id=1))) == [ARM]
    other = mavlink2.MAVLink(None, 246, 190)
    other.signing.secret_key, other.signing.sign_outgoing = KEY, True
    other.signing.timestamp = CLIENT_TS
    assert commands(ep, arm_frame(other)) == [ARM]


def test_new_stream_more_than_a_minute_behind_is_a_replay() -> None:
    ep, signing = link(KEY, 1)
    signing.restore(KEY, CLIENT_TS + 6_000_001)  # ours: 60.00001 s ahead of the client's
    assert commands(ep, arm_frame(client(KEY, ts=CLIENT_TS - 1))) == []
    assert signing.counters.replayed == 1
    # 59 s behind is accepted (6_000_000 units of 10 us = 60 s)
    assert commands(ep, arm_frame(client(KEY, ts=CLIENT_TS + 100_001))) == [ARM]


def test_forged_frame_does_not_advance_the_stream() -> None:
    """A wrong signature with a huge timestamp must not lock the real client out."""
    ep, _ = link(KEY, 1)
    assert commands(ep, arm_frame(client(OTHER_KEY, ts=CLIENT_TS + 10**9))) == []
    assert commands(ep, arm_frame(client(KEY))) == [ARM]


@pytest.mark.parametrize(("msg_id", "verdict"), [
    (0, Verdict.ACCEPT),  # HEARTBEAT and RADIO_STATUS: PX4's allowlist on every link
    (109, Verdict.ACCEPT),
    (246, Verdict.DROP_UNSIGNED),  # ADSB_VEHICLE, COLLISION: PX4 only on traffic links
    (247, Verdict.DROP_UNSIGNED),
])  # fmt: skip
def test_px4_exemptions_when_required(msg_id: int, verdict: Verdict) -> None:
    p = params()
    p.set("MAV_SIGN_CFG", 1)
    signing = MessageSigning(p, KEY)
    mav = client(None)
    msgs = {
        0: mav.heartbeat_encode(6, 8, 0, 0, 0),
        109: mav.radio_status_encode(200, 190, 50, 40, 30, 0, 0),
        246: mav.adsb_vehicle_encode(1, 0, 0, 0, 0, 0, 0, 0, b"X", 0, 0, 0, 0),
        247: mav.collision_encode(0, 1, 0, 0, 0.0, 0.0, 0.0),
    }
    assert signing.check(bytes(msgs[msg_id].pack(mav)), msg_id, 0) == verdict


@pytest.mark.parametrize(("cfg", "key", "acted_on"), [
    (1, None, True),  # nothing to verify yet
    (0, OTHER_KEY, True),  # not required
    (1, OTHER_KEY, False),  # required, wrong key: dropped
    (1, KEY, True),  # required, signed
])  # fmt: skip
def test_gcs_heartbeat_counts_only_when_it_may(cfg: int, key: bytes | None, acted_on: bool) -> None:
    """A HEARTBEAT from the GCS resets the data-link-loss timer: when signing is required an
    unsigned one passes (PX4's allowlist, not counted as dropped) but nothing acts on it."""
    ep, signing = link(KEY if key is not None else None, cfg)
    mav = client(key)
    events = ep.receive(bytes(mav.heartbeat_encode(6, 8, 0, 0, 4).pack(mav)), 0, 0)
    assert any(isinstance(e, PeerHeartbeat) for e in events) == acted_on
    plain = client(None)
    events = ep.receive(bytes(plain.heartbeat_encode(6, 8, 0, 0, 4).pack(plain)), 0, 0)
    assert any(isinstance(e, PeerHeartbeat) for e in events) == (not signing.required)
    assert ep.signing_dropped == (0 if acted_on else 1)  # the unsigned one is never dropped


def test_radio_status_passes_on_the_link_when_required() -> None:
    ep, signing = link(KEY, 1)
    mav = client(None)
    ep.receive(bytes(mav.radio_status_encode(200, 190, 50, 40, 30, 0, 0).pack(mav)), 0, 0)
    assert ep.signing_dropped == 0 and signing.counters.unsigned_accepted == 1


# ---- outgoing -------------------------------------------------------------------------


def test_no_key_no_signature() -> None:
    ep, _ = link(None, 1)
    ep.scheduler.set_interval(mavlink2.MAVLINK_MSG_ID_HEARTBEAT, 1e6)
    frames = ep.outgoing(0, 0)
    assert frames
    for f in frames:  # header (10) + payload + CRC (2), no signature block
        assert f[2] & 1 == 0 and len(f) == 10 + f[1] + 2


@pytest.mark.parametrize("cfg", [0, 1])
def test_outgoing_frames_are_signed_and_verify(cfg: int) -> None:
    """Signed whenever a key is set (as PX4), whatever MAV_SIGN_CFG says."""
    ep, _ = link(KEY, cfg)
    for msg_id in (0, 30, 242, 148):
        ep.scheduler.set_interval(msg_id, 1e6)
    ep.statustext(6, "x" * 120)  # three chunks, through the pymavlink encoder
    frames = ep.outgoing(0, 0)
    msgs = verify(KEY, frames)
    assert {m.get_type() for m in msgs} >= {"HEARTBEAT", "ATTITUDE", "STATUSTEXT"}
    assert {f[-SIGNATURE_LEN] for f in frames} == {2}  # our link id
    stamps = [int.from_bytes(f[-12:-6], "little") for f in frames]
    assert stamps == sorted(set(stamps))  # strictly increasing


def test_outgoing_timestamp_follows_the_wall_clock_and_never_goes_back() -> None:
    ep, signing = link(KEY, 1)
    unix_us = 1_766_000_000_000_000  # 2025-12-17
    signing.set_unix_offset_us(unix_us)  # wall_us 0 <-> that Unix time
    batch = ep.outgoing(0, 0)
    t1 = int.from_bytes(batch[0][-12:-6], "little")
    t_last = int.from_bytes(batch[-1][-12:-6], "little")
    # (1_766_000_000 s - 1_420_070_400 s) * 100_000 units per second, + 1 for the frame
    assert t1 == (unix_us - 1_420_070_400_000_000) // 10 + 1 == timestamp_10us(unix_us) + 1
    signing.set_unix_offset_us(unix_us - 3_600_000_000)  # the clock steps back one hour
    f2 = ep.outgoing(1_000_000, 1_000_000)[0]
    assert int.from_bytes(f2[-12:-6], "little") == t_last + 1


def test_restored_timestamp_is_a_floor() -> None:
    ep, signing = link(None, 1)
    signing.restore(KEY, 9_000_000_000_000)  # stored by a previous run, ahead of this clock
    f = ep.outgoing(0, 0)[0]
    assert int.from_bytes(f[-12:-6], "little") == 9_000_000_000_001
    verify(KEY, [f])


def test_received_timestamp_pushes_ours_forward() -> None:
    ep, signing = link(KEY, 1)
    commands(ep, arm_frame(client(KEY, ts=CLIENT_TS)))  # pymavlink stamps CLIENT_TS, then +1
    assert signing.timestamp == CLIENT_TS


def test_camera_frames_on_the_link_are_signed_too() -> None:
    ep, _ = link(KEY, 1)
    cam = mavlink2.MAVLink(None, 1, 100)
    ep.send_frame(bytes(cam.heartbeat_encode(30, 8, 0, 0, 4).pack(cam)))
    msgs = verify(KEY, ep.outgoing(0, 0))
    assert [m.get_type() for m in msgs if m.get_srcComponent() == 100] == ["HEARTBEAT"]


# ---- SETUP_SIGNING --------------------------------------------------------------------


def setup(mav: mavlink2.MAVLink, key: bytes, ts: int) -> bytes:
    return bytes(mav.setup_signing_encode(*VEHICLE, list(key), ts).pack(mav))


def texts(ep: LinkEndpoint, key: bytes | None) -> list[str]:
    frames = ep.outgoing(0, 0)
    rx = mavlink2.MAVLink(None)
    if key is not None:
        rx.signing.secret_key = key
    return [
        m.text for f in frames for m in rx.parse_buffer(f) or [] if m.get_type() == "STATUSTEXT"
    ]


def test_setup_signing_without_a_key_installs_it_from_an_unsigned_link() -> None:
    ep, signing = link(None, 1)
    stored: list[tuple[bytes | None, int]] = []
    signing.on_key_change = lambda k, t: stored.append((k, t))
    ep.receive(setup(client(None), KEY, CLIENT_TS), 0, 0)
    assert signing.key == KEY and stored == [(KEY, CLIENT_TS)]
    assert texts(ep, KEY) == ["Signing key installed by SETUP_SIGNING"]  # signed: verifies
    assert commands(ep, arm_frame(client(None))) == []  # required from now on
    assert commands(ep, arm_frame(client(KEY, ts=CLIENT_TS + 1))) == [ARM]


@pytest.mark.parametrize("cfg", [0, 1])
def test_setup_signing_with_a_key_needs_a_signed_frame(cfg: int) -> None:
    ep, signing = link(KEY, cfg)
    ep.receive(setup(client(None), OTHER_KEY, 0), 0, 0)  # unsigned
    ep.receive(setup(client(OTHER_KEY), OTHER_KEY, 0), 0, 0)  # signed with the wrong key
    assert signing.key == KEY
    if cfg == 0:  # accepted frames, but not proof of the key: refused with a reason
        assert signing.counters.setup_refused == 2
        assert texts(ep, KEY) == ["SETUP_SIGNING refused: not signed with our key"] * 2
    else:  # required: both frames are dropped before anything reads them
        assert signing.counters.setup_refused == 0 and ep.signing_dropped == 2
        assert texts(ep, KEY) == []
    ep.receive(setup(client(KEY), OTHER_KEY, CLIENT_TS + 10), 0, 0)
    assert signing.key == OTHER_KEY
    assert commands(ep, arm_frame(client(OTHER_KEY, ts=CLIENT_TS + 20))) == [ARM]


def test_setup_signing_zero_key_and_timestamp_clears() -> None:
    ep, signing = link(KEY, 1)
    ep.receive(setup(client(KEY), bytes(32), 0), 0, 0)
    assert signing.key is None and not signing.required
    assert commands(ep, arm_frame(client(None))) == [ARM]


def test_setup_signing_for_another_system_is_not_ours() -> None:
    ep, signing = link(None, 1)
    mav = client(None)
    ep.receive(bytes(mav.setup_signing_encode(7, 1, list(KEY), 0).pack(mav)), 0, 0)
    assert signing.key is None and ep.dropped == 1


def test_wrong_key_length_is_refused_by_the_api() -> None:
    with pytest.raises(ValueError, match="32 bytes"):
        MessageSigning(params(), b"short")


def test_timestamps_are_reserved_ahead_before_they_are_used() -> None:
    """A crash loses nothing: every timestamp sent is at or below one handed to on_reserve
    before the frame left, and that happens once per 10 s of timestamps, not per frame."""
    ep, signing = link(KEY, 1)
    signing.set_unix_offset_us(1_420_070_400_000_000)  # wall_us 0 = 2015-01-01: ts = wall/10
    reserved: list[int] = []
    signing.on_reserve = reserved.append
    sent: list[int] = []
    for i in range(50):  # 50 outgoing calls, 20 ms of wall time apart: 1 s in all
        frames = ep.outgoing(i * 20_000, i * 20_000)
        sent += [int.from_bytes(f[-12:-6], "little") for f in frames]
        assert max(sent) <= reserved[-1]
    assert len(reserved) == 1  # 1 s of signing fits in one 10 s reservation
    ep.outgoing(11_000_000, 11_000_000)  # 11 s later: beyond it, reserved again first
    assert len(reserved) == 2 and reserved[1] >= signing.timestamp
    # first at ~0 + 1_000_000, then at 11 s = 1_100_000 units + 1_000_000
    assert reserved[1] - reserved[0] >= 1_100_000 - 100


def test_only_frames_signed_with_our_key_count_as_peer_evidence_when_required() -> None:
    """The link takes a new peer only on ``peer_frames`` (runner): while signing is required
    an unsigned, wrongly signed or MAVLink 1 frame must not redirect the telemetry."""
    ep, _ = link(KEY, cfg=1)
    v1 = mavlink2.MAVLink(None, *GCS)
    hb = mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    for frame in (
        arm_frame(client(None)),
        arm_frame(client(bytes(32))),
        bytes(hb.pack(client(None))),  # exempt from the drop, but no proof of the key
        bytes(mavlink2.MAVLink_command_long_message(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0).pack(
            v1, force_mavlink1=True)),
    ):  # fmt: skip
        ep.receive(frame, 0, 0)
    assert ep.peer_frames == 0
    ep.receive(arm_frame(client(KEY)), 0, 0)
    assert ep.peer_frames == 1


def test_every_valid_frame_is_peer_evidence_while_signing_is_off() -> None:
    ep, _ = link(KEY, cfg=0)
    ep.receive(arm_frame(client(None)), 0, 0)
    ep.receive(arm_frame(client(bytes(32))), 0, 0)
    assert ep.peer_frames == 2
