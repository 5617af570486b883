"""Mission, fence and rally transfer (MAVLink mission protocol) for one link.

Upload: MISSION_COUNT -> we request each seq with MISSION_REQUEST_INT and re-request on our
own wall-time timer (MAVSDK resends nothing once items flow) -> MISSION_ACK ACCEPTED after
the last item only. As PX4's mission manager, we speak the form the peer speaks: a peer
that sent MISSION_REQUEST or MISSION_ITEM (DroneKit, old ground stations) is asked with
legacy MISSION_REQUEST; while a peer's form is unknown, an unanswered request is retried in
the other form, and a MISSION_ACK UNSUPPORTED to a legacy request (MAVSDK's answer) switches
back to MISSION_REQUEST_INT instead of ending the upload. The shared :class:`MissionStore`
is replaced on that final ACK, so a failed upload leaves the old plan. Download:
MISSION_REQUEST_LIST -> MISSION_COUNT -> we answer each request (in its form) -> the client
ACKs. Retries run on wall time (a peer's round trip does
not speed up with the simulation).

One transfer at a time per vehicle, as PX4: the store's :class:`TransferLock` is held by
(this link, peer) from MISSION_COUNT (or MISSION_REQUEST_LIST) until the final ACK, the
last item served, a failure or the 5 s wall-time timeout; meanwhile any other peer, on
this link or another, gets MISSION_ACK ``BUSY_RESULT`` and a STATUSTEXT, and the first
transfer carries on untouched.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import MAVLinkMessage
from autopilot.mavlink.events import Event, MissionCleared, MissionSetCurrent, MissionStored
from autopilot.mavlink.mission_store import MISSION_TYPES, MissionStore
from autopilot.msg.mission_item import MissionItem

SendFn = Callable[[MAVLinkMessage], None]
NotifyFn = Callable[[int, str], None]
ItemValidator = Callable[[MissionItem], int]
PlanValidator = Callable[[int, tuple[MissionItem, ...]], tuple[int, str]]

ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
BUSY_RESULT = mavlink2.MAV_MISSION_DENIED
"""The answer to a second peer while a transfer runs ("not accepting mission commands from
this communication partner"; PX4 sends the generic MAV_MISSION_ERROR)."""
_SEV_WARNING = mavlink2.MAV_SEVERITY_WARNING
_SEV_INFO = mavlink2.MAV_SEVERITY_INFO

# Frames whose x/y are degE7 in MISSION_ITEM_INT and degrees in legacy MISSION_ITEM.
GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
# Local frames: x/y are metres * 1e4 in MISSION_ITEM_INT, metres in MISSION_ITEM.
LOCAL_FRAMES = frozenset({1, 4, 7, 8, 9, 12, 13, 20, 21})
# The INT variant a legacy frame maps to and back (the stored item keeps what was sent).
_TO_LEGACY_FRAME = {5: 0, 6: 3, 11: 10}
_INT32_MAX = 2**31 - 1


def _scaled_int(value: float, scale: float) -> int | None:
    """``round(value * scale)`` as int32, or None when not finite or out of range."""
    if not math.isfinite(value):
        return None
    v = round(value * scale)
    return v if -_INT32_MAX <= v <= _INT32_MAX else None


def item_from_int(m: MAVLinkMessage) -> MissionItem:
    return MissionItem(
        seq=m.seq,
        frame=m.frame,
        command=m.command,
        current=m.current,
        autocontinue=m.autocontinue,
        param1=m.param1,
        param2=m.param2,
        param3=m.param3,
        param4=m.param4,
        x=m.x,
        y=m.y,
        z=m.z,
        mission_type=m.mission_type,
    )


def item_from_legacy(m: MAVLinkMessage) -> MissionItem | int:
    """Legacy MISSION_ITEM (float x/y) as a MissionItem, or the MAV_MISSION_* error."""
    if m.frame in GLOBAL_FRAMES:
        scale = 1e7
    elif m.frame in LOCAL_FRAMES:
        scale = 1e4
    else:
        scale = 1.0
    positional = scale != 1.0
    x = _scaled_int(m.x, scale)
    y = _scaled_int(m.y, scale)
    if x is None:
        if positional:
            return mavlink2.MAV_MISSION_INVALID_PARAM5_X
        x = 0
    if y is None:
        if positional:
            return mavlink2.MAV_MISSION_INVALID_PARAM6_Y
        y = 0
    return MissionItem(
        seq=m.seq,
        frame=m.frame,
        command=m.command,
        current=m.current,
        autocontinue=m.autocontinue,
        param1=m.param1,
        param2=m.param2,
        param3=m.param3,
        param4=m.param4,
        x=x,
        y=y,
        z=m.z,
        mission_type=m.mission_type,
    )


def item_int_message(it: MissionItem, target: tuple[int, int]) -> MAVLinkMessage:
    return mavlink2.MAVLink_mission_item_int_message(
        target[0], target[1], it.seq, it.frame, it.command, it.current, it.autocontinue,
        it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type,
    )  # fmt: skip


def item_legacy_message(it: MissionItem, target: tuple[int, int]) -> MAVLinkMessage:
    if it.frame in GLOBAL_FRAMES:
        scale = 1e-7
    elif it.frame in LOCAL_FRAMES:
        scale = 1e-4
    else:
        scale = 1.0
    frame = _TO_LEGACY_FRAME.get(it.frame, it.frame)
    return mavlink2.MAVLink_mission_item_message(
        target[0], target[1], it.seq, frame, it.command, it.current, it.autocontinue,
        it.param1, it.param2, it.param3, it.param4, it.x * scale, it.y * scale, it.z,
        it.mission_type,
    )  # fmt: skip


@dataclass(slots=True)
class _Upload:
    mission_type: int
    count: int
    peer: tuple[int, int]
    items: list[MissionItem]
    last_request_us: int
    last_progress_us: int
    legacy: bool = False
    """Requests go out as legacy MISSION_REQUEST (else MISSION_REQUEST_INT)."""


@dataclass(slots=True)
class _Download:
    mission_type: int
    items: tuple[MissionItem, ...]
    peer: tuple[int, int]
    count_sent_us: int
    last_activity_us: int
    got_request: bool = False
    count_resends: int = 0
    served_all: bool = False
    """The last item went out: the transfer lock is free, only the client's ACK is awaited."""


@dataclass(frozen=True, slots=True)
class _Done:
    """The last upload that completed, to re-ACK a resent last item whose ACK was lost."""

    mission_type: int
    count: int
    peer: tuple[int, int]
    result: int
    done_us: int


class MissionTransfer:
    """Upload and download state machines of one link (one transfer each at a time)."""

    def __init__(
        self,
        store: MissionStore,
        validate_item: ItemValidator,
        validate_plan: PlanValidator,
        send: SendFn,
        notify: NotifyFn,
        *,
        max_items: int = 1000,
        retry_us: int = 250_000,
        timeout_us: int = 5_000_000,
        count_resends: int = 5,
        count_resend_us: int = 500_000,
    ) -> None:
        self._store = store
        self._validate_item = validate_item
        self._validate_plan = validate_plan
        self._send = send
        self._notify = notify
        self.max_items = max_items
        self.retry_us = retry_us
        self.timeout_us = timeout_us
        self.count_resends = count_resends
        self.count_resend_us = count_resend_us
        self._up: _Upload | None = None
        self._down: _Download | None = None
        self._done: _Done | None = None
        self._peer_int: dict[tuple[int, int], bool] = {}
        """What each peer was last heard to speak: True MISSION_*_INT, False legacy."""
        self.requests_resent = 0
        self.legacy_fallbacks = 0
        self.uploads_ok = 0
        self.uploads_failed = 0
        self.ignored = 0
        self.refused_busy = 0
        """Transfers refused because another peer's transfer was in progress."""
        self._lock = store.transfer_lock

    @property
    def uploading(self) -> bool:
        return self._up is not None

    @property
    def downloading(self) -> bool:
        return self._down is not None

    # ---- input ---------------------------------------------------------------------------

    def handle(self, msg: MAVLinkMessage, peer: tuple[int, int], wall_us: int) -> list[Event]:
        """Process one mission-protocol message from ``peer`` (already addressed to us)."""
        t = msg.get_type()
        if t == "MISSION_COUNT":
            return self._on_count(msg, peer, wall_us)
        if t == "MISSION_ITEM_INT":
            self._heard_form(peer, is_int=True)
            return self._on_item(item_from_int(msg), peer, wall_us)
        if t == "MISSION_ITEM":
            self._heard_form(peer, is_int=False)
            item = item_from_legacy(msg)
            if isinstance(item, int):
                return self._fail_upload_item(msg.seq, msg.mission_type, item, peer)
            return self._on_item(item, peer, wall_us)
        if t == "MISSION_REQUEST_LIST":
            self._on_request_list(msg.mission_type, peer, wall_us)
        elif t in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._heard_form(peer, is_int=t == "MISSION_REQUEST_INT")
            self._on_request(msg, peer, wall_us, legacy=t == "MISSION_REQUEST")
        elif t == "MISSION_ACK":
            self._on_ack(msg, peer)
        elif t == "MISSION_CLEAR_ALL":
            return self._on_clear(msg.mission_type, peer, wall_us)
        elif t == "MISSION_SET_CURRENT":
            n = len(self._store.get(mavlink2.MAV_MISSION_TYPE_MISSION))
            if 0 <= msg.seq < n:
                return [MissionSetCurrent(msg.seq)]
            self._notify(_SEV_WARNING, f"Set current item {msg.seq}: out of range (0..{n - 1})")
        return []

    def _claim(self, peer: tuple[int, int], wall_us: int, what: str, mission_type: int) -> bool:
        """Take the vehicle's transfer lock for ``peer`` on this link, or refuse it as busy."""
        if self._lock.acquire((self, peer), wall_us, self.timeout_us):
            return True
        self.refused_busy += 1
        self._ack(peer, BUSY_RESULT, mission_type)
        # <= 50 characters: one STATUSTEXT
        self._notify(_SEV_WARNING, f"Mission {what} by {peer[0]}/{peer[1]} refused: busy")
        return False

    def _release(self, peer: tuple[int, int]) -> None:
        """Free the lock unless ``peer`` still has an upload or download running here."""
        up, down = self._up, self._down
        if up is not None and up.peer == peer:
            return
        if down is not None and down.peer == peer and not down.served_all:
            return
        self._lock.release((self, peer))

    def _ack(self, peer: tuple[int, int], result: int, mission_type: int) -> None:
        self._send(mavlink2.MAVLink_mission_ack_message(peer[0], peer[1], result, mission_type))

    def _heard_form(self, peer: tuple[int, int], is_int: bool) -> None:
        """Remember the peer's form; an upload in progress with it switches at once."""
        self._peer_int[peer] = is_int
        up = self._up
        if up is not None and up.peer == peer:
            up.legacy = not is_int

    def _request(self, up: _Upload, seq: int, wall_us: int) -> None:
        make = (
            mavlink2.MAVLink_mission_request_message
            if up.legacy
            else mavlink2.MAVLink_mission_request_int_message
        )
        self._send(make(up.peer[0], up.peer[1], seq, up.mission_type))
        up.last_request_us = wall_us

    def _on_count(self, msg: MAVLinkMessage, peer: tuple[int, int], wall_us: int) -> list[Event]:
        mtype = msg.mission_type
        if mtype not in MISSION_TYPES:
            self._ack(peer, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)
            return []
        if not self._claim(peer, wall_us, "upload", mtype):
            return []
        self._up = None  # a new COUNT restarts the peer's own upload
        self._done = None
        if msg.count == 0:
            self._release(peer)
            self._store.clear(mtype)
            self._ack(peer, ACCEPTED, mtype)
            return [MissionCleared(mtype)]
        if msg.count > self.max_items:
            self._release(peer)
            self._ack(peer, mavlink2.MAV_MISSION_NO_SPACE, mtype)
            self._notify(_SEV_WARNING, f"Plan of {msg.count} items: at most {self.max_items}")
            return []
        legacy = self._peer_int.get(peer) is False
        self._up = _Upload(mtype, msg.count, peer, [], wall_us, wall_us, legacy)
        self._request(self._up, 0, wall_us)
        return []

    def _fail_upload_item(
        self, seq: int, mission_type: int, result: int, peer: tuple[int, int]
    ) -> list[Event]:
        up = self._up
        if up is None or up.peer != peer or mission_type != up.mission_type:
            self.ignored += 1
            return []
        if seq != len(up.items):
            return []
        self._ack(peer, result, mission_type)
        self._notify(_SEV_WARNING, f"Plan item {seq} rejected: {_result_name(result)}")
        self._up = None
        self._release(peer)
        self.uploads_failed += 1
        return []

    def _on_item(self, item: MissionItem, peer: tuple[int, int], wall_us: int) -> list[Event]:
        up = self._up
        if up is None or up.peer != peer or item.mission_type != up.mission_type:
            done = self._done
            if (
                done is not None
                and done.peer == peer
                and done.mission_type == item.mission_type
                and item.seq == done.count - 1
            ):
                self._ack(peer, done.result, done.mission_type)  # our final ACK was lost
            else:
                self.ignored += 1
            return []
        expected = len(up.items)
        if item.seq != expected:
            self.ignored += 1  # a duplicate; the retry timer asks again for ``expected``
            return []
        result = self._validate_item(item)
        if result != ACCEPTED:
            return self._fail_upload_item(item.seq, item.mission_type, result, peer)
        up.items.append(item)
        up.last_progress_us = wall_us
        self._lock.touch((self, peer), wall_us)
        if len(up.items) < up.count:
            self._request(up, len(up.items), wall_us)
            return []
        return self._finish_upload(up, wall_us)

    def _finish_upload(self, up: _Upload, wall_us: int) -> list[Event]:
        self._up = None
        if not self._lock.holds((self, up.peer)):
            # stale for the lock's timeout and taken over by another peer meanwhile
            self._ack(up.peer, mavlink2.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)
            self._notify(_SEV_WARNING, "Plan upload cancelled: timed out")
            self.uploads_failed += 1
            return []
        self._release(up.peer)
        items = tuple(up.items)
        result, text = self._validate_plan(up.mission_type, items)
        self._done = _Done(up.mission_type, up.count, up.peer, result, wall_us)
        if result != ACCEPTED:
            self._ack(up.peer, result, up.mission_type)
            self._notify(_SEV_WARNING, text or f"Plan rejected: {_result_name(result)}")
            self.uploads_failed += 1
            return []
        self._store.replace(up.mission_type, items)
        self._ack(up.peer, ACCEPTED, up.mission_type)
        self.uploads_ok += 1
        return [MissionStored(up.mission_type, items)]

    def _on_request_list(self, mission_type: int, peer: tuple[int, int], wall_us: int) -> None:
        if mission_type not in MISSION_TYPES:
            self._ack(peer, mavlink2.MAV_MISSION_UNSUPPORTED, mission_type)
            return
        if not self._claim(peer, wall_us, "download", mission_type):
            return
        items = self._store.get(mission_type)
        self._send(
            mavlink2.MAVLink_mission_count_message(peer[0], peer[1], len(items), mission_type)
        )
        # count 0: the client ACKs at once and nothing more is expected of us
        self._down = _Download(mission_type, items, peer, wall_us, wall_us) if items else None
        if not items:
            self._release(peer)

    def _on_request(
        self, msg: MAVLinkMessage, peer: tuple[int, int], wall_us: int, legacy: bool
    ) -> None:
        down = self._down
        if down is not None and down.peer == peer and down.mission_type == msg.mission_type:
            down.got_request = True
            down.last_activity_us = wall_us
            items = down.items
            if msg.seq == len(items) - 1:
                # the last item served ends the lock (PX4: a new list may start even if the
                # client's ACK is lost); ``_down`` still takes that ACK
                down.served_all = True
                self._release(peer)
            else:
                self._lock.touch((self, peer), wall_us)
        elif msg.mission_type in MISSION_TYPES:
            items = self._store.get(msg.mission_type)  # a request without a list: serve it
        else:
            self._ack(peer, mavlink2.MAV_MISSION_UNSUPPORTED, msg.mission_type)
            return
        if not 0 <= msg.seq < len(items):
            self._ack(peer, mavlink2.MAV_MISSION_INVALID_SEQUENCE, msg.mission_type)
            return
        it = items[msg.seq]
        self._send(item_legacy_message(it, peer) if legacy else item_int_message(it, peer))

    def _on_ack(self, msg: MAVLinkMessage, peer: tuple[int, int]) -> None:
        up = self._up
        if (
            up is not None
            and up.peer == peer
            and up.legacy
            and msg.type == mavlink2.MAV_MISSION_UNSUPPORTED
        ):
            # MAVSDK's answer to a legacy MISSION_REQUEST ("use the INT form"): ask again
            self._heard_form(peer, is_int=True)
            self._request(up, len(up.items), up.last_request_us)
            return
        if up is not None and up.peer == peer and up.mission_type == msg.mission_type:
            self._up = None  # the client cancelled its upload: the old plan stays
            self._release(peer)
            self.uploads_failed += 1
            return
        down = self._down
        if down is not None and down.peer == peer and down.mission_type == msg.mission_type:
            self._down = None
            self._release(peer)

    def _on_clear(self, mission_type: int, peer: tuple[int, int], wall_us: int) -> list[Event]:
        if not self._claim(peer, wall_us, "clear", mission_type):
            return []
        self._release(peer)
        if mission_type == mavlink2.MAV_MISSION_TYPE_ALL:
            for t in MISSION_TYPES:
                self._store.clear(t)
            self._ack(peer, ACCEPTED, mission_type)
            return [MissionCleared(t) for t in MISSION_TYPES]
        if mission_type not in MISSION_TYPES:
            self._ack(peer, mavlink2.MAV_MISSION_UNSUPPORTED, mission_type)
            return []
        self._store.clear(mission_type)
        self._ack(peer, ACCEPTED, mission_type)
        return [MissionCleared(mission_type)]

    # ---- timers --------------------------------------------------------------------------

    def next_timer_us(self) -> int | None:
        """Wall time of the next retry or timeout, None when idle."""
        times: list[int] = []
        up = self._up
        if up is not None:
            times.append(up.last_request_us + self.retry_us)
            times.append(up.last_progress_us + self.timeout_us)
        d = self._down
        if d is not None:
            if not d.got_request and d.count_resends < self.count_resends:
                times.append(d.count_sent_us + self.count_resend_us)
            times.append(d.last_activity_us + self.timeout_us)
        return min(times) if times else None

    def poll(self, wall_us: int) -> None:
        """Re-request a missing item, resend an unanswered COUNT, or give up.

        As PX4: re-request every ``retry_us`` and cancel after ``timeout_us`` without an
        accepted item. Re-requesting more often would not help MAVSDK, which counts every
        resend of an item against its own limit of 5 sends.
        """
        up = self._up
        if up is not None:
            if wall_us - up.last_progress_us >= self.timeout_us:
                self._up = None
                self._release(up.peer)
                self.uploads_failed += 1
                self._ack(up.peer, mavlink2.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)
                self._notify(_SEV_WARNING, f"Plan upload timed out at item {len(up.items)}")
            elif wall_us - up.last_request_us >= self.retry_us:
                self.requests_resent += 1
                if up.peer not in self._peer_int:  # form unknown: try the other one
                    up.legacy = not up.legacy
                    self.legacy_fallbacks += up.legacy
                self._request(up, len(up.items), wall_us)
        d = self._down
        if d is None:
            return
        if wall_us - d.last_activity_us >= self.timeout_us:
            self._down = None  # the client went away (or its final ACK was lost)
            self._release(d.peer)
        elif (
            not d.got_request
            and d.count_resends < self.count_resends
            and wall_us - d.count_sent_us >= self.count_resend_us
        ):
            # Only while nothing was requested yet: a COUNT after items flowed would make
            # MAVSDK restart its download and append the items twice.
            d.count_resends += 1
            d.count_sent_us = wall_us
            self._send(
                mavlink2.MAVLink_mission_count_message(
                    d.peer[0], d.peer[1], len(d.items), d.mission_type
                )
            )


def _result_name(result: int) -> str:
    entry = mavlink2.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name.removeprefix("MAV_MISSION_") if entry is not None else str(result)
