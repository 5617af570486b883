"""One MAVLink link, sans I/O: bytes and time in, events and frames out.

``receive`` decodes a datagram, drops what is not for us, answers the protocols it owns
(mission transfer, parameters, message intervals, PING, TIMESYNC) and returns the
:mod:`events` the vehicle acts on. ``outgoing`` returns the frames due now: queued
replies, paced parameter lists, mission retries and scheduled telemetry. Telemetry runs
on sim time; retries that wait on the peer run on wall time, so speed-ups cannot trip them.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Final, Protocol

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.codec import Codec, MAVLinkMessage
from autopilot.mavlink.events import (
    CommandRequest,
    Event,
    PeerHeartbeat,
    VehicleMessage,
)
from autopilot.mavlink.log_transfer import LOG_TYPES, LogStore, LogTransfer
from autopilot.mavlink.mission_store import MissionStore
from autopilot.mavlink.mission_transfer import ItemValidator, MissionTransfer, PlanValidator
from autopilot.mavlink.param_protocol import ParamProtocol
from autopilot.mavlink.signing import SETUP_SIGNING_ID, MessageSigning, Verdict
from autopilot.mavlink.telemetry_scheduler import US_PER_S, TelemetryScheduler, request_interval
from autopilot.params.registry import ParamStore

HEARTBEAT_ID = mavlink2.MAVLINK_MSG_ID_HEARTBEAT
PROTO_VER_PARAM: Final = "MAV_PROTO_VER"

STATUSTEXT_LEN: Final = 50

_MISSION_TYPES = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_ACK",
        "MISSION_CLEAR_ALL",
        "MISSION_SET_CURRENT",
    }
)
_PARAM_TYPES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})
_VEHICLE_TYPES = frozenset(
    {
        "SET_POSITION_TARGET_LOCAL_NED",
        "SET_POSITION_TARGET_GLOBAL_INT",
        "SET_ATTITUDE_TARGET",
        "MANUAL_CONTROL",
        "FOLLOW_TARGET",
        "GIMBAL_MANAGER_SET_ATTITUDE",  # to the gimbal manager (gimbal_manager.py)
        "GIMBAL_MANAGER_SET_PITCHYAW",
        "GIMBAL_MANAGER_SET_MANUAL_CONTROL",
    }
)

CMD_GET_MESSAGE_INTERVAL = mavlink2.MAV_CMD_GET_MESSAGE_INTERVAL  # 510
CMD_SET_MESSAGE_INTERVAL = mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL  # 511
CMD_REQUEST_MESSAGE = mavlink2.MAV_CMD_REQUEST_MESSAGE  # 512
CMD_REQUEST_AUTOPILOT_CAPABILITIES = mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES  # 520
CMD_GET_HOME_POSITION = mavlink2.MAV_CMD_GET_HOME_POSITION  # 410, legacy


# What packing a message can raise when a field's value does not fit (NaN in an int field,
# an int out of range): the message is dropped and counted, the link goes on.
_ENCODE_ERRORS = (struct.error, ValueError, OverflowError, TypeError)


class TelemetrySource(Protocol):
    def build(self, msg_id: int, sim_us: int) -> MAVLinkMessage | None:
        """Current content of a telemetry message, None if not available."""
        ...

    def supported(self) -> frozenset[int]:
        """The ids ``build`` knows: the streams a peer may set an interval for."""
        ...


PayloadBuilders = dict[int, tuple[Callable[[int], bytes], bytes]]
"""msg id -> (payload(sim_us), crc_extra byte): an optional fast path a telemetry source
offers through a ``payload_builders()`` method (see
autopilot.mavlink.telemetry.VehicleTelemetry.payload_builders)."""


_NEVER_US: Final = 1 << 62

ComponentHandler = Callable[[MAVLinkMessage, int], None]
"""(message, sim_us): another component of this vehicle (the camera) sharing the link."""


class _Scheduler(TelemetryScheduler):
    """TelemetryScheduler that remembers when its next stream is due between the calls
    that change it (``due``, ``set_interval``): the runner asks every fast tick, and the
    scan over all streams costs ~3 us. Answers exactly as the scan would."""

    __slots__ = ("_earliest_us",)

    def __init__(self) -> None:
        super().__init__()
        self._earliest_us: int | None = None
        """min over the streams' next due times; -1: a stream was never sent (due now)."""

    def set_interval(self, msg_id: int, interval_us: float) -> int:
        self._earliest_us = None
        return super().set_interval(msg_id, interval_us)

    def due(self, sim_us: int) -> list[int]:
        self._earliest_us = None
        return super().due(sim_us)

    def next_due_us(self, sim_us: int) -> int:
        t = self._earliest_us
        if t is None:
            nxt = self._next_us
            t = _NEVER_US
            for m in self._intervals_us:
                tm = nxt.get(m, -1)
                if tm < t:
                    t = tm
            self._earliest_us = t
        # as the scan: never later than 1 s from now, never before now
        if t > sim_us + US_PER_S:
            return sim_us + US_PER_S
        return t if t > sim_us else sim_us


def _as_int(x: float) -> int | None:
    return int(x) if math.isfinite(x) and abs(x) < 2**31 else None


class LinkEndpoint:
    """Protocol state of one link (one peer address) of the vehicle."""

    def __init__(
        self,
        sysid: int,
        compid: int,
        params: ParamStore,
        missions: MissionStore,
        telemetry: TelemetrySource,
        validate_item: ItemValidator,
        validate_plan: PlanValidator,
        frame_sink: Callable[[bytes], None] | None = None,
    ) -> None:
        self.sysid = sysid
        self.compid = compid
        self.codec = Codec(sysid, compid)
        self._telemetry = telemetry
        self._sink = frame_sink
        self._queue: list[MAVLinkMessage] = []
        self._sim_us = 0
        self.scheduler: TelemetryScheduler = _Scheduler()
        self.params = ParamProtocol(params, self.statustext)
        self.missions = MissionTransfer(
            missions, validate_item, validate_plan, self.send, self.statustext
        )
        self.logs = LogTransfer()
        """Onboard log download; serves nothing until ``set_log_store``."""
        self._statustext_id = 0
        self.dropped = 0
        self.encode_errors = 0
        get_fast = getattr(telemetry, "payload_builders", None)
        self._fast: PayloadBuilders = get_fast() if get_fast is not None else {}
        self._frames: list[bytes] = []
        self._component: ComponentHandler | None = None
        self._component_id = -1
        self._beat_followers: list[Callable[[], bytes]] = []
        self._signing: MessageSigning | None = None
        self._link_id = 0
        self.signing_dropped = 0
        self.peer_frames = 0
        """Frames that may make their sender this link's peer: every CRC-checked frame
        (a dropped MAVLink 1 frame too) while signing is not required; only frames with a
        good signature while it is, so a sender without the key cannot redirect telemetry."""
        """Frames this link dropped for a missing, bad or replayed signature."""
        self.wake_us = 0
        """Sim time before which ``outgoing`` has nothing to send: a hint the runner polls
        every tick instead of :meth:`next_timer_us` (kept by ``send``, ``receive`` and
        ``outgoing``; a change made on ``scheduler`` directly shows at the next outgoing)."""
        if PROTO_VER_PARAM in params:
            self._apply_proto_ver(params.get(PROTO_VER_PARAM))
            params.on_change(self._on_param_change)

    def _on_param_change(self, name: str, value: float) -> None:
        if name == PROTO_VER_PARAM:
            self._apply_proto_ver(value)

    def _apply_proto_ver(self, value: float) -> None:
        """MAV_PROTO_VER 2 (default): MAVLink 2 only, v1 frames counted and dropped;
        0 or 1: v1 frames are executed too (the vehicle still sends MAVLink 2)."""
        self.codec.accept_v1 = round(value) != 2

    def set_frame_sink(self, sink: Callable[[bytes], None] | None) -> None:
        """Route every raw frame in and out to ``sink`` (the runner's .tlog)."""
        self._sink = sink

    def set_signing(self, signing: MessageSigning | None, link_id: int = 0) -> None:
        """Verify incoming and sign outgoing frames with ``signing``'s key (when it has one),
        stamping ``link_id`` in our signatures; SETUP_SIGNING goes to it too."""
        self._signing = signing
        self._link_id = link_id

    def set_log_store(self, store: LogStore | None) -> None:
        """Serve ``store``'s files over the log protocol (None: an empty list)."""
        self.logs.set_store(store)

    def set_component_handler(self, compid: int, handler: ComponentHandler | None) -> None:
        """Hand messages targeted at ``compid`` of this system, and broadcast commands,
        to ``handler``: one decode per datagram serves every component on the link."""
        self._component_id = compid if handler is not None else -1
        self._component = handler

    def add_heartbeat_follower(self, frame: Callable[[], bytes]) -> None:
        """Another component of this system (the camera) whose HEARTBEAT frame goes out
        between two autopilot HEARTBEATs in the same datagram: clients that wait for an
        autopilot in the first system they discover (mavsdk_server 4.0) never meet a
        system without one, and clients that read the last HEARTBEAT of the system
        (pymavlink's ``set_mode``) read the autopilot's."""
        self._beat_followers.append(frame)

    # ---- counters ------------------------------------------------------------------------

    @property
    def bad_frames(self) -> int:
        return self.codec.bad_frames

    @property
    def unknown_frames(self) -> int:
        return self.codec.unknown_frames

    @property
    def frames_in(self) -> int:
        return self.codec.frames_in

    @property
    def frames_out(self) -> int:
        return self.codec.frames_out

    # ---- input ---------------------------------------------------------------------------

    def receive(self, data: bytes, sim_us: int, wall_us: int) -> list[Event]:
        """Handle one datagram; never raises on peer input."""
        self._sim_us = sim_us
        events: list[Event] = []
        signing = self._signing
        required = signing is not None and signing.key is not None and signing.required
        valid_before = self.codec.valid_frames
        signed_ok = 0
        for msg in self.codec.feed(data):
            if self._sink is not None:
                self._sink(bytes(msg.get_msgbuf()))
            verdict = Verdict.ACCEPT
            if signing is not None and signing.key is not None:
                verdict = signing.check(bytes(msg.get_msgbuf()), msg.get_msgId(), wall_us)
                if verdict >= Verdict.DROP_UNSIGNED:
                    self.signing_dropped += 1
                    continue
                if verdict == Verdict.ACCEPT and signing.required:
                    continue  # an exempt message (HEARTBEAT, RADIO_STATUS): nothing acts on it
                signed_ok += 1
            if not self._for_us(msg):
                if self._component is not None and self._for_component(msg):
                    self._component(msg, sim_us)
                else:
                    self.dropped += 1
                continue
            if signing is not None and msg.get_msgId() == SETUP_SIGNING_ID:
                ok, text = signing.setup_signing(msg, verdict)
                sev = mavlink2.MAV_SEVERITY_INFO if ok else mavlink2.MAV_SEVERITY_WARNING
                self.statustext(sev, text)
                continue
            events.extend(self._dispatch(msg, sim_us, wall_us))
        self.peer_frames += signed_ok if required else self.codec.valid_frames - valid_before
        self.wake_us = 0  # replies, parameter values or new stream rates: look at once
        return events

    def _for_us(self, msg: MAVLinkMessage) -> bool:
        if msg.get_srcSystem() == self.sysid and msg.get_srcComponent() in (
            self.compid,
            self._component_id,
        ):
            return False  # our own frame (or our camera's) looped back
        ts = getattr(msg, "target_system", None)
        if ts is None:
            ts = getattr(msg, "target", 0)  # MANUAL_CONTROL
        if ts not in (0, self.sysid):
            return False
        tc = getattr(msg, "target_component", 0)
        return tc in (0, self.compid)

    def _for_component(self, msg: MAVLinkMessage) -> bool:
        """Targeted at the attached component of this system (``_for_us`` said no)."""
        if msg.get_srcSystem() == self.sysid and msg.get_srcComponent() == self._component_id:
            return False
        tc = getattr(msg, "target_component", None)
        return tc == self._component_id and getattr(msg, "target_system", 0) in (0, self.sysid)

    def _dispatch(self, msg: MAVLinkMessage, sim_us: int, wall_us: int) -> list[Event]:
        t = msg.get_type()
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if t == "HEARTBEAT":
            return [PeerHeartbeat(peer[0], peer[1], msg.type)]
        if t in _VEHICLE_TYPES:
            return [VehicleMessage(msg)]
        if t in _MISSION_TYPES:
            return self.missions.handle(msg, peer, wall_us)
        if t in _PARAM_TYPES:
            return self.params.handle(msg)
        if t in LOG_TYPES:
            self.logs.handle(msg)
            return []
        if t == "COMMAND_LONG":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6)
            req = CommandRequest(
                msg.command, (*p, msg.param7), False, 0, peer[0], peer[1], msg.confirmation
            )
            if msg.target_component == 0 and self._component is not None:
                self._component(msg, sim_us)  # broadcast: the camera may answer too
            return self._command(req, sim_us)
        if t == "COMMAND_INT":
            params = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x))
            req = CommandRequest(
                msg.command, (*params, float(msg.y), msg.z), True, msg.frame, *peer, 0
            )
            if msg.target_component == 0 and self._component is not None:
                self._component(msg, sim_us)
            return self._command(req, sim_us)
        if t == "PING":
            if msg.target_system == 0:  # a request, not an answer to one of ours
                self.send(mavlink2.MAVLink_ping_message(msg.time_usec, msg.seq, *peer))
        elif t == "TIMESYNC" and msg.tc1 == 0:
            self.send(mavlink2.MAVLink_timesync_message(sim_us * 1000, msg.ts1))
        return []

    # ---- commands the link answers itself ------------------------------------------------

    def _command(self, req: CommandRequest, sim_us: int) -> list[Event]:
        cmd = req.command
        p = req.params
        if cmd == CMD_SET_MESSAGE_INTERVAL:
            msg_id = _as_int(p[0])
            result = mavlink2.MAV_RESULT_DENIED
            if msg_id is not None and math.isfinite(p[1]):
                result = request_interval(self.scheduler, msg_id, p[1], self._telemetry.supported())
            self.ack_command(req, result)
        elif cmd == CMD_GET_MESSAGE_INTERVAL:
            msg_id = _as_int(p[0])
            if msg_id is None:
                self.ack_command(req, mavlink2.MAV_RESULT_DENIED)
            else:
                self.ack_command(req, mavlink2.MAV_RESULT_ACCEPTED)
                self.send(self._interval_message(msg_id))
        elif cmd == CMD_REQUEST_MESSAGE:
            msg_id = _as_int(p[0])
            if msg_id == mavlink2.MAVLINK_MSG_ID_MESSAGE_INTERVAL:
                asked = _as_int(p[1])
                reply = self._interval_message(asked) if asked is not None else None
            else:
                reply = self._build(msg_id, sim_us) if msg_id is not None else None
            self._ack_then(req, reply, msg_id)
        elif cmd == CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            msg_id = mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION
            self._ack_then(req, self._build(msg_id, sim_us), msg_id)
        elif cmd == CMD_GET_HOME_POSITION:
            msg_id = mavlink2.MAVLINK_MSG_ID_HOME_POSITION
            self._ack_then(req, self._build(msg_id, sim_us), msg_id)
        else:
            return [req]
        return []

    def _build(self, msg_id: int, sim_us: int) -> MAVLinkMessage | None:
        if msg_id not in mavlink2.mavlink_map:
            return None
        return self._telemetry.build(msg_id, sim_us)

    def _ack_then(
        self, req: CommandRequest, reply: MAVLinkMessage | None, msg_id: int | None
    ) -> None:
        if reply is None:
            known = msg_id is not None and msg_id in mavlink2.mavlink_map
            self.ack_command(
                req, mavlink2.MAV_RESULT_DENIED if known else mavlink2.MAV_RESULT_UNSUPPORTED
            )
            return
        self.ack_command(req, mavlink2.MAV_RESULT_ACCEPTED)
        self.send(reply)

    def _interval_message(self, msg_id: int) -> MAVLinkMessage:
        iv = self.scheduler.interval_us(msg_id) if msg_id in mavlink2.mavlink_map else 0
        return mavlink2.MAVLink_message_interval_message(msg_id & 0xFFFF, iv)

    # ---- output --------------------------------------------------------------------------

    def send(self, msg: MAVLinkMessage) -> None:
        """Queue any message (e.g. MISSION_ITEM_REACHED) for the next ``outgoing``."""
        self._queue.append(msg)
        self.wake_us = 0

    def send_frame(self, frame: bytes) -> None:
        """Queue a frame another component of this vehicle encoded (the camera's own ids
        and sequence) for the next ``outgoing``; the frame sink sees it there."""
        self._frames.append(frame)
        self.wake_us = 0

    def statustext(self, severity: int, text: str) -> None:
        """Queue STATUSTEXT, split into 50-char chunks with a shared id when longer."""
        raw = text.encode("ascii", errors="replace")
        if len(raw) <= STATUSTEXT_LEN:
            self.send(mavlink2.MAVLink_statustext_message(severity, raw, 0, 0))
            return
        self._statustext_id = self._statustext_id % 0xFFFF + 1
        chunks = [raw[i : i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)]
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")  # a chunk shorter than 50 marks the end
        for seq, chunk in enumerate(chunks):
            self.send(
                mavlink2.MAVLink_statustext_message(severity, chunk, self._statustext_id, seq)
            )

    def ack_command(
        self, req: CommandRequest, result: int, progress: int = 0, result_param2: int = 0
    ) -> None:
        """COMMAND_ACK to whoever sent ``req``."""
        self.send(
            mavlink2.MAVLink_command_ack_message(
                req.command, result, progress, result_param2, req.source_system,
                req.source_component,
            )
        )  # fmt: skip

    def outgoing(self, sim_us: int, wall_us: int) -> list[bytes]:
        """Frames due now, in order: replies, parameter values, telemetry."""
        self._sim_us = sim_us
        self.missions.poll(wall_us)
        codec = self.codec
        enc = codec.encode
        msgs = self._queue
        self._queue = []
        params = self.params
        if params.pending:
            msgs.extend(params.due())
        logs = self.logs
        if logs.pending:
            msgs.extend(logs.due(wall_us))
        frames: list[bytes] = []
        for m in msgs:
            try:
                frames.append(enc(m))
            except _ENCODE_ERRORS:
                self.encode_errors += 1  # a value that does not fit its field: drop it
        if self._frames:  # the camera's, after what the autopilot queued before them
            frames.extend(self._frames)
            self._frames = []
        build = self._telemetry.build
        fast = self._fast if not codec.signing else {}
        for msg_id in self.scheduler.due(sim_us):
            f = fast.get(msg_id)
            try:
                if f is not None:
                    frames.append(codec.encode_payload(msg_id, f[1], f[0](sim_us)))
                else:
                    m = build(msg_id, sim_us)
                    if m is not None:
                        frames.append(enc(m))
            except _ENCODE_ERRORS:
                self.encode_errors += 1
            if msg_id == HEARTBEAT_ID and self._beat_followers:
                frames.extend(follow() for follow in self._beat_followers)
                self._close_heartbeat_pair(frames, sim_us, fast)
        signing = self._signing
        if signing is not None and signing.key is not None and frames:
            frames = signing.sign(frames, self._link_id, wall_us)
        if self._sink is not None:
            for fr in frames:
                self._sink(fr)
        self.wake_us = (
            sim_us
            if self._queue or params.pending or logs.pending
            else self.scheduler.next_due_us(sim_us)
        )
        return frames

    def _close_heartbeat_pair(
        self, frames: list[bytes], sim_us: int, fast: PayloadBuilders
    ) -> None:
        """The autopilot's HEARTBEAT once more after its followers' (1 Hz, off the hot path).

        pymavlink's ``set_mode`` (DroneKit's ``vehicle.mode = ...``) reads the *last*
        HEARTBEAT of the system, whatever its component: ending the datagram on the
        camera's (MAV_AUTOPILOT_INVALID) sends it down the ArduPilot path, which crashes.
        The autopilot's beat first (mavsdk_server) and last (pymavlink) serves both."""
        try:
            f = fast.get(HEARTBEAT_ID)
            if f is not None:
                frames.append(self.codec.encode_payload(HEARTBEAT_ID, f[1], f[0](sim_us)))
                return
            m = self._telemetry.build(HEARTBEAT_ID, sim_us)
            if m is not None:
                frames.append(self.codec.encode(m))
        except _ENCODE_ERRORS:
            self.encode_errors += 1

    def next_timer_us(self, sim_us: int) -> int:
        """Sim time at which ``outgoing`` next has something to send."""
        if self._queue or self._frames or self.params.pending or self.logs.pending:
            return sim_us
        return self.scheduler.next_due_us(sim_us)

    def next_wall_timer_us(self) -> int | None:
        """Wall time of the next protocol retry (mission transfer), None when idle."""
        return self.missions.next_timer_us()
