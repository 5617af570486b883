"""The thermal camera as its own MAVLink component (MAV_COMP_ID_CAMERA = 100), sans I/O.

Ground stations find cameras by component: MAVSDK's Camera plugin (and QGC's camera
manager) takes every HEARTBEAT source of the system as a potential camera, asks it for
CAMERA_INFORMATION and lists it once that arrives (no definition file needed when
``cam_definition_uri`` is empty). ``capture_info`` then yields each CAMERA_IMAGE_CAPTURED
from that component whose ``image_index`` is higher than the last one seen, and MAVSDK
asks again for skipped indices (MAV_CMD_REQUEST_MESSAGE 263 with param2 NaN, then the
legacy MAV_CMD_REQUEST_CAMERA_IMAGE_CAPTURE with param1 = index), so every capture is
kept and re-sent on request. Photos and fire detections share that one index sequence
(MAVSDK drops an index it has passed); ``file_url`` says which is which.

The component never reads the clock or a socket: messages come in through
:meth:`CameraComponent.receive`, time through :meth:`update`, payload reports through
:meth:`report`, and encoded frames go out through the ``emit(link_index, frame)``
callback (the vehicle queues them on that link's endpoint, which also logs them).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Sequence

from pymavlink.dialects.v20 import common as mav

from autopilot.mavlink.codec import Codec, MAVLinkMessage
from autopilot.msg.camera import CameraInfo
from autopilot.payload.payload import CAMERA_COMMANDS, FireReported, PayloadReport, PhotoTaken

MAV_COMP_ID_CAMERA = mav.MAV_COMP_ID_CAMERA  # 100
HEARTBEAT_PERIOD_US = 1_000_000
PIXEL_PITCH_M = 17e-6
"""FLIR Vue Pro R 640: 17 um pixels (sensor 10.88 x 8.70 mm)."""
VENDOR_NAME = "hexsitl"
MODEL_NAME = "Vue Pro R 640-class thermal"
FIRMWARE_VERSION = 1 << 8  # 0.1.0: (dev << 24) | (patch << 16) | (minor << 8) | major
CAPABILITY_FLAGS = (
    mav.CAMERA_CAP_FLAGS_CAPTURE_VIDEO
    | mav.CAMERA_CAP_FLAGS_CAPTURE_IMAGE
    | mav.CAMERA_CAP_FLAGS_HAS_MODES
    | mav.CAMERA_CAP_FLAGS_CAN_CAPTURE_IMAGE_IN_VIDEO_MODE
    | mav.CAMERA_CAP_FLAGS_CAN_CAPTURE_VIDEO_IN_IMAGE_MODE
)
STORAGE_TOTAL_MIB = 32_768.0  # a 32 GiB microSD card
IMAGE_SIZE_MIB = 0.5
"""Storage used per capture (a 640 x 512 radiometric JPEG)."""
MAX_HISTORY = 4096
"""Captures kept for re-requests (older ones are answered DENIED)."""
FILE_URL_LEN = 205

CMD_REQUEST_MESSAGE = mav.MAV_CMD_REQUEST_MESSAGE  # 512
CMD_REQUEST_CAMERA_INFORMATION = mav.MAV_CMD_REQUEST_CAMERA_INFORMATION  # 521
CMD_REQUEST_CAMERA_SETTINGS = mav.MAV_CMD_REQUEST_CAMERA_SETTINGS  # 522
CMD_REQUEST_STORAGE_INFORMATION = mav.MAV_CMD_REQUEST_STORAGE_INFORMATION  # 525
CMD_REQUEST_CAMERA_CAPTURE_STATUS = mav.MAV_CMD_REQUEST_CAMERA_CAPTURE_STATUS  # 527
CMD_SET_CAMERA_MODE = mav.MAV_CMD_SET_CAMERA_MODE  # 530
CMD_REQUEST_CAMERA_IMAGE_CAPTURE = mav.MAV_CMD_REQUEST_CAMERA_IMAGE_CAPTURE  # 2002
CMD_IMAGE_START_CAPTURE = mav.MAV_CMD_IMAGE_START_CAPTURE  # 2000
CMD_VIDEO_START_CAPTURE = mav.MAV_CMD_VIDEO_START_CAPTURE  # 2500

MSG_CAMERA_INFORMATION = mav.MAVLINK_MSG_ID_CAMERA_INFORMATION  # 259
MSG_CAMERA_SETTINGS = mav.MAVLINK_MSG_ID_CAMERA_SETTINGS  # 260
MSG_STORAGE_INFORMATION = mav.MAVLINK_MSG_ID_STORAGE_INFORMATION  # 261
MSG_CAMERA_CAPTURE_STATUS = mav.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS  # 262
MSG_CAMERA_IMAGE_CAPTURED = mav.MAVLINK_MSG_ID_CAMERA_IMAGE_CAPTURED  # 263
CAMERA_MESSAGES = frozenset(
    {
        MSG_CAMERA_INFORMATION,
        MSG_CAMERA_SETTINGS,
        MSG_STORAGE_INFORMATION,
        MSG_CAMERA_CAPTURE_STATUS,
        MSG_CAMERA_IMAGE_CAPTURED,
    }
)
_LEGACY_REQUESTS = {
    CMD_REQUEST_CAMERA_INFORMATION: MSG_CAMERA_INFORMATION,
    CMD_REQUEST_CAMERA_SETTINGS: MSG_CAMERA_SETTINGS,
    CMD_REQUEST_STORAGE_INFORMATION: MSG_STORAGE_INFORMATION,
    CMD_REQUEST_CAMERA_CAPTURE_STATUS: MSG_CAMERA_CAPTURE_STATUS,
}
_CAMERA_MODES = frozenset(
    {mav.CAMERA_MODE_IMAGE, mav.CAMERA_MODE_VIDEO, mav.CAMERA_MODE_IMAGE_SURVEY}
)
_ENCODE_ERRORS = (struct.error, ValueError, OverflowError, TypeError)

CommandHandler = Callable[[int, tuple[float, ...]], bool]
"""(command, params) -> accepted: the payload acting on a camera command."""
CaptureState = Callable[[], tuple[float, bool]]
"""() -> (photo interval s, 0 when none; video recording)."""
Emit = Callable[[int, bytes], None]
"""(link index, encoded frame)."""


def camera_quat_wxyz(yaw_rad: float, pitch_rad: float) -> tuple[float, float, float, float]:
    """Earth-frame camera attitude on the roll-stabilised gimbal: Rz(yaw) Ry(pitch)."""
    cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
    cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
    return (cy * cp, -sy * sp, cy * sp, sy * cp)


def fire_file_url(rep: FireReported) -> str:
    """``hexsitl://fire/<id>?conf=..&temp_k=..&new=0|1&n=..&t_s=..&unc_m=..[&merged=a,b]``
    (docs/fire_reporting.md): ``merged`` lists ids that are now this fire."""
    t = rep.track
    url = (
        f"hexsitl://fire/{t.track_id}?conf={t.max_confidence:.2f}&temp_k={t.max_temperature_k:.1f}"
        f"&new={int(rep.new)}&n={t.count}&t_s={rep.time_us / 1e6:.1f}"
    )
    if math.isfinite(rep.uncertainty_m):
        url += f"&unc_m={rep.uncertainty_m:.1f}"
    if rep.merged:
        url += "&merged=" + ",".join(str(i) for i in rep.merged)
    return url


def photo_file_url(rep: PhotoTaken) -> str:
    return f"hexsitl://photo/{rep.index}"


def _int_param(x: float, lo: int, hi: int) -> int | None:
    """An integral command parameter in [lo, hi], None for NaN, inf, fractions or outside."""
    if not math.isfinite(x) or x != math.floor(x) or not lo <= x <= hi:
        return None
    return int(x)


def _name(text: str, n: int = 32) -> list[int]:
    return list(text.encode("ascii")[:n].ljust(n, b"\0"))


class CameraComponent:
    """Camera protocol server of the vehicle's thermal camera, on every link."""

    def __init__(
        self,
        sysid: int,
        links: int,
        handle_command: CommandHandler,
        capture_state: CaptureState,
        emit: Emit,
        home_alt_m: float,
        camera: CameraInfo | None = None,
    ) -> None:
        self.sysid = sysid
        self.compid = MAV_COMP_ID_CAMERA
        self._codecs = [Codec(sysid, MAV_COMP_ID_CAMERA) for _ in range(links)]
        self._handle_command = handle_command
        self._capture_state = capture_state
        self._emit = emit
        self.home_alt_m = home_alt_m
        self.camera = camera if camera is not None else CameraInfo()
        self.mode = mav.CAMERA_MODE_IMAGE
        self.captures: list[MAVLinkMessage] = []
        """Every CAMERA_IMAGE_CAPTURED sent (the last MAX_HISTORY), by image_index."""
        self.image_count = 0
        """Captures so far: the next image_index and CAMERA_CAPTURE_STATUS.image_count."""
        self.bad_requests = 0
        """Commands with parameters out of range, NaN where a number is needed, etc."""
        self.ignored = 0
        """Messages for the camera it does not serve (neither a command nor known)."""
        self.encode_errors = 0
        self._next_heartbeat_us = 0
        self._last_capture_seq = 0
        self._video_since_us: int | None = None

    # ---- time and payload ----------------------------------------------------------------
    def update(self, sim_us: int) -> None:
        """Heartbeat at 1 Hz on every link, on the camera's own timer: for a camera whose
        links do not carry an autopilot heartbeat to follow (see :meth:`heartbeat_frame`)."""
        if sim_us < self._next_heartbeat_us:
            return
        self._next_heartbeat_us = sim_us + HEARTBEAT_PERIOD_US
        self._broadcast(_heartbeat())

    def heartbeat_frame(self, link: int) -> bytes:
        """The camera's HEARTBEAT for ``link``, sent by the link between two of the
        autopilot's own (LinkEndpoint.add_heartbeat_follower): a client that starts
        listening always meets the autopilot first, and the last beat of each datagram is
        the autopilot's. mavsdk_server (as in mavsdk-grpc 4.0) waits for the first system
        it discovers to have an autopilot and, when the camera's beat came first, never
        started its gRPC server; pymavlink's ``set_mode`` (DroneKit) takes the mode path of
        the last HEARTBEAT it received and crashed on the camera's."""
        return self._codecs[link].encode(_heartbeat())

    def report(
        self, rep: PayloadReport, sim_us: int, camera_yaw_rad: float, camera_pitch_rad: float
    ) -> MAVLinkMessage:
        """CAMERA_IMAGE_CAPTURED on every link for a photo or a fire report, then the
        capture status. Fires: the geolocated fire position, the camera attitude given."""
        if isinstance(rep, PhotoTaken):
            lat, lon = rep.lat_deg, rep.lon_deg
            alt, rel = rep.alt_amsl_m, rep.relative_alt_m
            q: Sequence[float] = rep.quat_wxyz
            url = photo_file_url(rep)
        else:
            t = rep.track
            lat, lon, alt = t.lat_deg, t.lon_deg, t.alt_m
            rel = alt - self.home_alt_m
            q = camera_quat_wxyz(camera_yaw_rad, camera_pitch_rad)
            url = fire_file_url(rep)
        msg = mav.MAVLink_camera_image_captured_message(
            (rep.time_us // 1000) & 0xFFFFFFFF,
            0,  # time_utc unknown: the sim has no UTC (SYSTEM_TIME says 0 as well)
            0,  # camera_id: deprecated
            round(lat * 1e7),
            round(lon * 1e7),
            round(alt * 1000.0),
            round(rel * 1000.0),
            [float(c) for c in q],
            self.image_count,
            1,
            url.encode("ascii")[:FILE_URL_LEN],
        )
        self.image_count += 1
        self.captures.append(msg)
        if len(self.captures) > MAX_HISTORY:
            del self.captures[0]
        self._broadcast(msg)
        self._broadcast(self.capture_status(sim_us))
        return msg

    # ---- input ---------------------------------------------------------------------------
    def receive(self, link: int, msg: MAVLinkMessage, sim_us: int) -> None:
        """A message for the camera (or a broadcast command) from link ``link``; never raises."""
        t = msg.get_type()
        if t == "COMMAND_LONG":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6)
            params = (*p, msg.param7)
        elif t == "COMMAND_INT":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y))
            params = (*p, msg.z)
        else:
            self.ignored += 1
            return
        broadcast = msg.target_component == 0
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        try:
            self._command(link, msg.command, params, peer, broadcast, sim_us)
        except _ENCODE_ERRORS:  # a safety net: replies are built from checked values
            self.bad_requests += 1

    def _command(
        self,
        link: int,
        cmd: int,
        p: tuple[float, ...],
        peer: tuple[int, int],
        broadcast: bool,
        sim_us: int,
    ) -> None:
        if cmd == CMD_REQUEST_MESSAGE:
            msg_id = _int_param(p[0], 0, 0xFFFFFF)
            if broadcast and msg_id not in CAMERA_MESSAGES:
                return  # someone else's message: the autopilot answers
            if msg_id is None:
                self.bad_requests += 1
                self._ack(link, cmd, mav.MAV_RESULT_DENIED, peer)
            elif msg_id == MSG_CAMERA_IMAGE_CAPTURED:
                self._resend_captures(link, cmd, p[1], p[2], peer)
            elif msg_id in CAMERA_MESSAGES:
                self._answer(link, cmd, msg_id, p, peer, sim_us)
            elif msg_id in mav.mavlink_map:
                self._ack(link, cmd, mav.MAV_RESULT_DENIED, peer)  # not a camera's message
            else:
                self._ack(link, cmd, mav.MAV_RESULT_UNSUPPORTED, peer)
            return
        if cmd in _LEGACY_REQUESTS:
            # "0: no action": param1 of each legacy request, param2 of the storage one
            if (p[1] if cmd == CMD_REQUEST_STORAGE_INFORMATION else p[0]) == 0.0:
                self._ack(link, cmd, mav.MAV_RESULT_ACCEPTED, peer)
                return
            self._answer(link, cmd, _LEGACY_REQUESTS[cmd], p, peer, sim_us)
            return
        if cmd == CMD_REQUEST_CAMERA_IMAGE_CAPTURE:
            self._resend_captures(link, cmd, p[0], 0.0, peer)
            return
        if cmd == CMD_SET_CAMERA_MODE:
            mode = _int_param(p[1], 0, 255)
            if mode is None or mode not in _CAMERA_MODES:
                self.bad_requests += 1
                self._ack(link, cmd, mav.MAV_RESULT_DENIED, peer)
                return
            self.mode = mode
            self._ack(link, cmd, mav.MAV_RESULT_ACCEPTED, peer)
            self._broadcast(self.settings(sim_us))
            return
        if cmd in CAMERA_COMMANDS:
            if broadcast:
                return  # the autopilot hands broadcast camera commands to the payload itself
            self._payload_command(link, cmd, p, peer, sim_us)
            return
        if not broadcast:
            self._ack(link, cmd, mav.MAV_RESULT_UNSUPPORTED, peer)

    def _payload_command(
        self, link: int, cmd: int, p: tuple[float, ...], peer: tuple[int, int], sim_us: int
    ) -> None:
        if cmd == CMD_IMAGE_START_CAPTURE and p[2] == 1.0:
            # a single shot carries a capture sequence number (>= 1) so that a resent
            # command does not take a second photo; MAVSDK's first one is 0 (unchecked)
            seq = _int_param(p[3], 1, 2**24)
            if seq is not None and seq == self._last_capture_seq:
                self._ack(link, cmd, mav.MAV_RESULT_ACCEPTED, peer)
                return
            if seq is not None:
                self._last_capture_seq = seq
        ok = self._handle_command(cmd, p)
        if not ok:
            self.bad_requests += 1
        elif cmd == CMD_VIDEO_START_CAPTURE:
            self._video_since_us = sim_us
        self._ack(link, cmd, mav.MAV_RESULT_ACCEPTED if ok else mav.MAV_RESULT_DENIED, peer)

    def _answer(
        self,
        link: int,
        cmd: int,
        msg_id: int,
        p: tuple[float, ...],
        peer: tuple[int, int],
        sim_us: int,
    ) -> None:
        """ACK first, then the message (the order MAVSDK's camera server keeps)."""
        if msg_id == MSG_STORAGE_INFORMATION:
            # storage id (0: all, 1: the first and only; NaN: unset): REQUEST_MESSAGE's
            # param2, REQUEST_STORAGE_INFORMATION's param1
            sid = p[1] if cmd == CMD_REQUEST_MESSAGE else p[0]
            if not (math.isnan(sid) or _int_param(sid, 0, 1) is not None):
                self.bad_requests += 1
                self._ack(link, cmd, mav.MAV_RESULT_DENIED, peer)
                return
        self._ack(link, cmd, mav.MAV_RESULT_ACCEPTED, peer)
        self._send(link, self.build(msg_id, sim_us))

    def _resend_captures(
        self, link: int, cmd: int, first: float, last: float, peer: tuple[int, int]
    ) -> None:
        """Re-send CAMERA_IMAGE_CAPTURED ``first`` (-1: all), to ``last`` (0: just first,
        -1: to the newest). MAVSDK's REQUEST_MESSAGE carries no index (param2 NaN): DENIED,
        and it asks again at once with REQUEST_CAMERA_IMAGE_CAPTURE and the index."""
        n = self.image_count
        if math.isnan(first):
            self._ack(link, cmd, mav.MAV_RESULT_DENIED, peer)
            return
        lo = _int_param(first, -1, 2**31 - 1)
        hi = 0 if math.isnan(last) else _int_param(last, -1, 2**31 - 1)
        if lo is None or hi is None:
            self.bad_requests += 1
            self._ack(link, cmd, mav.MAV_RESULT_DENIED, peer)
            return
        if lo == -1:
            lo, hi = 0, n - 1
        elif hi == 0:
            hi = lo
        elif hi == -1:
            hi = n - 1
        oldest = n - len(self.captures)
        hi = min(hi, n - 1)
        if lo < oldest or lo > hi:
            self._ack(link, cmd, mav.MAV_RESULT_DENIED, peer)  # not taken (yet) or forgotten
            return
        self._ack(link, cmd, mav.MAV_RESULT_ACCEPTED, peer)
        for i in range(lo, hi + 1):
            self._send(link, self.captures[i - oldest])

    # ---- messages ------------------------------------------------------------------------
    def build(self, msg_id: int, sim_us: int) -> MAVLinkMessage:
        """CAMERA_INFORMATION, _SETTINGS, STORAGE_INFORMATION or CAMERA_CAPTURE_STATUS."""
        if msg_id == MSG_CAMERA_INFORMATION:
            return self.information(sim_us)
        if msg_id == MSG_CAMERA_SETTINGS:
            return self.settings(sim_us)
        if msg_id == MSG_STORAGE_INFORMATION:
            return self.storage(sim_us)
        if msg_id == MSG_CAMERA_CAPTURE_STATUS:
            return self.capture_status(sim_us)
        raise ValueError(f"camera does not build message {msg_id}")

    def information(self, sim_us: int) -> MAVLinkMessage:
        """Specs from the CameraInfo: focal length from the FOV and the pixel pitch."""
        c = self.camera
        sensor_h_mm = c.width_px * PIXEL_PITCH_M * 1e3
        sensor_v_mm = c.height_px * PIXEL_PITCH_M * 1e3
        focal_mm = 0.5 * sensor_h_mm / math.tan(0.5 * c.hfov_rad)
        return mav.MAVLink_camera_information_message(
            _ms(sim_us), _name(VENDOR_NAME), _name(MODEL_NAME), FIRMWARE_VERSION, focal_mm,
            sensor_h_mm, sensor_v_mm, c.width_px, c.height_px, 0, CAPABILITY_FLAGS, 0, b"",
            0, 0,
        )  # fmt: skip

    def settings(self, sim_us: int) -> MAVLinkMessage:
        nan = math.nan  # no zoom or focus control
        return mav.MAVLink_camera_settings_message(_ms(sim_us), self.mode, nan, nan, 0)

    def storage(self, sim_us: int) -> MAVLinkMessage:
        used = min(STORAGE_TOTAL_MIB, self.image_count * IMAGE_SIZE_MIB)
        return mav.MAVLink_storage_information_message(
            _ms(sim_us), 1, 1, mav.STORAGE_STATUS_READY, STORAGE_TOTAL_MIB, used,
            STORAGE_TOTAL_MIB - used, 90.0, 60.0, mav.STORAGE_TYPE_MICROSD, b"microSD",
            mav.STORAGE_USAGE_FLAG_SET | mav.STORAGE_USAGE_FLAG_PHOTO,
        )  # fmt: skip

    def capture_status(self, sim_us: int) -> MAVLinkMessage:
        interval_s, video = self._capture_state()
        if not video:
            self._video_since_us = None
        elif self._video_since_us is None:
            self._video_since_us = sim_us  # started by a mission item: seen from now
        rec_ms = 0 if self._video_since_us is None else (sim_us - self._video_since_us) // 1000
        used = min(STORAGE_TOTAL_MIB, self.image_count * IMAGE_SIZE_MIB)
        return mav.MAVLink_camera_capture_status_message(
            _ms(sim_us), 2 if interval_s > 0.0 else 0, 1 if video else 0,
            interval_s if interval_s > 0.0 else 0.0, rec_ms & 0xFFFFFFFF,
            STORAGE_TOTAL_MIB - used, self.image_count, 0,
        )  # fmt: skip

    # ---- output --------------------------------------------------------------------------
    def _ack(self, link: int, cmd: int, result: int, peer: tuple[int, int]) -> None:
        self._send(link, mav.MAVLink_command_ack_message(cmd, result, 0, 0, peer[0], peer[1]))

    def _send(self, link: int, msg: MAVLinkMessage) -> None:
        try:
            frame = self._codecs[link].encode(msg)
        except _ENCODE_ERRORS:
            self.encode_errors += 1
            return
        self._emit(link, frame)

    def _broadcast(self, msg: MAVLinkMessage) -> None:
        for link in range(len(self._codecs)):
            self._send(link, msg)


def _heartbeat() -> MAVLinkMessage:
    # autopilot INVALID and base_mode 0: MAVSDK takes mode and armed state from any
    # heartbeat with CUSTOM_MODE_ENABLED, and the autopilot type from any non-INVALID one
    return mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_CAMERA, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3
    )


def _ms(sim_us: int) -> int:
    return (sim_us // 1000) & 0xFFFFFFFF
