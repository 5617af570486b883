"""The fire-detection payload as the flight stack runs it: gimbal control, photo triggers,
the detector trigger and the on-board fire track list, in one object the vehicle ticks at
its outer rate.

The camera and the gimbal are devices (sim/thermal_camera.py and sim/gimbal.py in SITL):
the stack sends the gimbal its target (:attr:`FirePayload.gimbal`), hears its angles
(:meth:`FirePayload.on_gimbal_attitude`), triggers detector frames (:meth:`update`) and
receives :class:`~autopilot.msg.camera.CameraFrame` measurements (:meth:`on_frame`) with
no truth in them. The tracker places what the camera saw with the vehicle's *estimate*
(autopilot/payload/fire_detection.py), so GNSS error shows up in where fires are reported.
Everything the ground station should hear goes to :meth:`drain` as :class:`FireReported`
and :class:`PhotoTaken` (the MAVLink camera component turns them into messages).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.camera import CameraFrame, CameraInfo, GimbalAttitude
from autopilot.msg.estimate import Estimate
from autopilot.payload.fire_detection import (
    DetectionRecord,
    DetectionTracker,
    FireMergedEvent,
    FireTrack,
)
from autopilot.payload.gimbal_control import GimbalController

Vec3 = tuple[float, float, float]
TerrainMap = Callable[[float, float], float]
"""(n_m, e_m) -> ground height in metres up from home's ground: the a-priori map."""

CMD_DO_DIGICAM_CONTROL: Final = 203
CMD_DO_SET_ROI_LOCATION: Final = 195
CMD_DO_SET_ROI_NONE: Final = 197
CMD_DO_MOUNT_CONTROL: Final = 205
CMD_DO_SET_CAM_TRIGG_DIST: Final = 206
CMD_DO_SET_CAM_TRIGG_INTERVAL: Final = 214
CMD_DO_GIMBAL_MANAGER_PITCHYAW: Final = 1000
CMD_IMAGE_START_CAPTURE: Final = 2000
CMD_IMAGE_STOP_CAPTURE: Final = 2001
CMD_VIDEO_START_CAPTURE: Final = 2500
CMD_VIDEO_STOP_CAPTURE: Final = 2501
GIMBAL_COMMANDS = frozenset({CMD_DO_MOUNT_CONTROL, CMD_DO_GIMBAL_MANAGER_PITCHYAW})
ROI_COMMANDS = frozenset({CMD_DO_SET_ROI_LOCATION, CMD_DO_SET_ROI_NONE})
CAMERA_COMMANDS = frozenset({CMD_DO_DIGICAM_CONTROL, CMD_DO_SET_CAM_TRIGG_DIST,
                             CMD_DO_SET_CAM_TRIGG_INTERVAL, CMD_IMAGE_START_CAPTURE,
                             CMD_IMAGE_STOP_CAPTURE, CMD_VIDEO_START_CAPTURE,
                             CMD_VIDEO_STOP_CAPTURE})  # fmt: skip
PAYLOAD_COMMANDS = GIMBAL_COMMANDS | ROI_COMMANDS | CAMERA_COMMANDS
ROI_AIM_PERIOD_US: Final = 200_000
"""An ROI retargets the gimbal this often (5 Hz, as the follow task aims)."""
MIN_DETECTION_HEIGHT_M: Final = 10.0
"""Frames are evaluated from this height above ground (the vehicle's own estimate): lower,
the footprint is a few metres wide and the camera sees mostly the take-off pad, where
repeated false alarms in the same few pixels would confirm a fire at home."""
CONFIRM_FRAMES: Final = 3
CONFIRM_WINDOW_S: Final = 1.6
"""A track is reported once its detections come from CONFIRM_FRAMES detector frames within
CONFIRM_WINDOW_S (3 of 4 consecutive frames at 2 Hz): a fire in view is seen frame after frame,
a false alarm is a random hot pixel (0.02 per frame), which over the take-off pad, where
the footprint is a few metres wide, recurs within the link radius over a minute but not in
3 of 4 frames running. With 2 frames the same fire's far edge could be announced as a second
fire half a second before the next frame showed it to be one (docs/fire_reporting.md)."""
SAME_FIRE_RADIUS_M: Final = 50.0
"""Hot spots that would make a new track this close to a reported fire's detections are that
fire: its active cells are a ring around burnt-out ground, and the camera may see two parts
of the ring (in the demo ~20 m apart, beyond the 15 m link radius) before the cells between
(docs/fire_reporting.md). Two fires closer than this are reported as one."""


@dataclass(frozen=True, slots=True)
class FireReported:
    """A detection frame that confirmed a new fire track, moved one, or merged tracks into
    it (``merged``: the ids that are now this track)."""

    time_us: int
    track: FireTrack
    new: bool
    record: DetectionRecord | None
    """The detection that triggered the report (None for a merge)."""
    uncertainty_m: float = math.nan
    """hypot(the vehicle's eph, the track's recent spread): how far off the reported
    position may be; an update goes out once the position moves by more."""
    merged: tuple[int, ...] = ()


@dataclass(frozen=True, slots=True)
class PhotoTaken:
    """One photo of a capture sequence (interval, distance or single shot)."""

    time_us: int
    index: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    relative_alt_m: float
    quat_wxyz: tuple[float, float, float, float]
    """Camera attitude in NED (yaw and gimbal pitch)."""


PayloadReport = FireReported | PhotoTaken


def flat_ground(n_m: float, e_m: float) -> float:
    """The map with no terrain data: flat ground at home's ground level."""
    return 0.0


class FirePayload:
    """Gimbal control + detector trigger + tracker; ``update`` once per outer tick, then
    ``on_frame`` with the frame it triggered (if the camera delivers one)."""

    def __init__(
        self,
        origin: GeoOrigin,
        camera: CameraInfo | None = None,
        terrain: TerrainMap = flat_ground,
        report_every_s: float = 5.0,
    ) -> None:
        self.origin = origin
        self.camera = camera if camera is not None else CameraInfo()
        """The camera's description (its data sheet), for geolocation and CAMERA_INFORMATION."""
        self.terrain = terrain
        """The a-priori terrain map handed at start, read at the *estimated* position."""
        self.gimbal = GimbalController()
        self.tracker = DetectionTracker(
            origin,
            confirm_frames=CONFIRM_FRAMES,
            confirm_window_s=CONFIRM_WINDOW_S,
            same_fire_radius_m=SAME_FIRE_RADIUS_M,
        )
        self.report_every_s = report_every_s
        """A confirmed track is reported again at most this often, and only once its
        position moved by more than its uncertainty since the last report."""
        self.frames = 0
        self.photos = 0
        self.video_recording = False
        self._next_frame_us = 0
        self._next_aim_us = 0
        self._next_gimbal_us = 0
        self._last_report_s: dict[int, float] = {}
        self._last_report_ne: dict[int, tuple[float, float]] = {}
        self._photo_interval_s = 0.0
        self._photo_distance_m = 0.0
        self._photos_left = 0  # photos still to take; -1: until stopped; 0: not capturing
        self._next_photo_us = 0
        self._last_photo_ne: tuple[float, float] | None = None
        self._out: list[PayloadReport] = []

    # ---- commands -------------------------------------------------------------------------
    def handle(
        self,
        command: int,
        params: tuple[float, ...],
        est: Estimate,
        now_us: int,
        xy_deg_e7: bool = False,
    ) -> bool:
        """A camera/gimbal command or mission item; False if it is refused (bad params).

        ``xy_deg_e7``: params 5 and 6 are latitude/longitude in degE7 (COMMAND_INT, mission
        items), else degrees (COMMAND_LONG)."""
        p = (tuple(params) + (math.nan,) * 7)[:7]
        if command in GIMBAL_COMMANDS:
            return self.gimbal.command(command, p, est.yaw_rad)
        if command == CMD_DO_SET_ROI_NONE:
            self.gimbal.set_roi(None)
            return True
        if command == CMD_DO_SET_ROI_LOCATION:
            return self._set_roi(p, xy_deg_e7, est)
        if command == CMD_IMAGE_START_CAPTURE:
            interval, count = p[1], p[2]
            if math.isinf(interval) or math.isinf(count) or abs(count) >= 2**31:
                return False  # an infinite interval or count cannot be scheduled (NaN: unset)
            self._photo_interval_s = interval if interval > 0.0 else 0.0
            self._photos_left = int(count) if count > 0.0 else (1 if interval <= 0 else -1)
            self._photo_distance_m = 0.0
            self._next_photo_us = now_us
            return True
        if command == CMD_IMAGE_STOP_CAPTURE:
            self._stop_photos()
            return True
        if command == CMD_DO_SET_CAM_TRIGG_DIST:
            dist = p[0]
            if not (0.0 <= dist < math.inf):
                return False
            self._stop_photos()
            if dist > 0.0:  # a photo now (the first position), then every dist metres
                self._photo_distance_m = dist
                self._last_photo_ne = None
                self._photos_left = -1
            return True
        if command == CMD_DO_SET_CAM_TRIGG_INTERVAL:
            cycle_ms = p[0]
            if not (0.0 <= cycle_ms < math.inf):
                return False
            self._stop_photos()
            if cycle_ms > 0.0:
                self._photo_interval_s = cycle_ms / 1000.0
                self._photos_left = -1
                self._next_photo_us = now_us
            return True
        if command == CMD_DO_DIGICAM_CONTROL:
            if p[4] == 1.0:  # shoot command
                self._photos_left = 1
                self._photo_interval_s = 0.0
                self._next_photo_us = now_us
            return True
        if command == CMD_VIDEO_START_CAPTURE:
            self.video_recording = True
            return True
        if command == CMD_VIDEO_STOP_CAPTURE:
            self.video_recording = False
            return True
        return False

    def _set_roi(self, p: tuple[float, ...], xy_deg_e7: bool, est: Estimate) -> bool:
        """DO_SET_ROI_LOCATION: param5/6 lat/lon, param7 altitude above home (the frame the
        survey tool and QGC write); refused when not finite, (0, 0) or out of range."""
        scale = 1e-7 if xy_deg_e7 else 1.0
        lat, lon, alt = p[4] * scale, p[5] * scale, p[6]
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0) or (lat == 0.0 and lon == 0.0):
            return False  # NaN fails the range checks too
        alt = alt if math.isfinite(alt) else 0.0
        self.gimbal.set_roi(self.origin.to_ned(lat, lon, self.origin.alt_m + alt))
        self.gimbal.aim(est.pos_ned_m)
        self._next_aim_us = 0
        return True

    def _stop_photos(self) -> None:
        self._photo_interval_s = 0.0
        self._photo_distance_m = 0.0
        self._photos_left = 0

    # ---- per tick -------------------------------------------------------------------------
    def on_gimbal_attitude(self, attitude: GimbalAttitude) -> None:
        """The gimbal device reported its angles (photos and geolocation use them)."""
        self.gimbal.on_attitude(attitude)

    def update(self, now_us: int, est: Estimate, airborne: bool) -> bool:
        """Take photos when due; True when a detector frame is due (the caller triggers
        the camera and hands the frame to :meth:`on_frame`): in the air, at the camera's
        frame rate, from :data:`MIN_DETECTION_HEIGHT_M` above the mapped ground."""
        if self.gimbal.roi_ned_m is not None and now_us >= self._next_aim_us:
            self.gimbal.aim(est.pos_ned_m)
            self._next_aim_us = now_us + ROI_AIM_PERIOD_US
        self._photo_due(now_us, est)
        if not airborne or now_us < self._next_frame_us:
            return False
        if -est.pos_ned_m[2] - self._ground_up_m(est) < MIN_DETECTION_HEIGHT_M:
            return False
        self._next_frame_us = now_us + self.camera.frame_interval_us
        return True

    def _ground_up_m(self, est: Estimate) -> float:
        n, e, _ = est.pos_ned_m
        return self.terrain(n, e)

    def on_frame(self, frame: CameraFrame, est: Estimate) -> None:
        """Geolocate and track a frame's hot spots; queue the reports of confirmed fires."""
        self.frames += 1
        if not frame.hot_spots:
            return
        now_us = frame.time_us
        t_s = now_us * 1e-6
        ground_up_m = self._ground_up_m(est)
        n_before = len(self.tracker.records)
        events = self.tracker.process_frame(frame, est, self.camera, ground_up_m)
        new_ids = {ev.track.track_id for ev in events if not isinstance(ev, FireMergedEvent)}
        tracks = {t.track_id: t for t in self.tracker.tracks}
        for rec in self.tracker.records[n_before:]:
            tr = tracks.get(rec.track_id)
            if tr is None or not tr.confirmed:
                continue
            tid = rec.track_id
            unc = math.hypot(est.eph_m, tr.recent_spread_m)
            new = tid in new_ids
            if not new:
                if t_s - self._last_report_s.get(tid, -math.inf) < self.report_every_s:
                    continue
                ln, le = self._last_report_ne.get(tid, (math.nan, math.nan))
                if not math.hypot(tr.recent_n_m - ln, tr.recent_e_m - le) > unc:
                    continue
            self._last_report_s[tid] = t_s
            self._last_report_ne[tid] = (tr.recent_n_m, tr.recent_e_m)
            new_ids.discard(tid)
            self._out.append(FireReported(now_us, tr, new, rec, unc))
        for ev in events:
            if isinstance(ev, FireMergedEvent):
                tr = ev.track
                unc = math.hypot(est.eph_m, tr.recent_spread_m)
                for gone in ev.merged_ids:
                    self._last_report_s.pop(gone, None)
                    self._last_report_ne.pop(gone, None)
                self._last_report_s[tr.track_id] = t_s
                self._last_report_ne[tr.track_id] = (tr.recent_n_m, tr.recent_e_m)
                self._out.append(FireReported(now_us, tr, False, None, unc, ev.merged_ids))

    def _photo_due(self, now_us: int, est: Estimate) -> None:
        if self._photos_left == 0:
            return
        take = False
        if self._photo_distance_m > 0.0:
            n, e, _ = est.pos_ned_m
            last = self._last_photo_ne
            if last is None or math.hypot(n - last[0], e - last[1]) >= self._photo_distance_m:
                take = True
                self._last_photo_ne = (n, e)
        elif now_us >= self._next_photo_us:
            take = True
            self._next_photo_us = now_us + round(self._photo_interval_s * 1e6)
        if not take:
            return
        self.photos += 1
        n, e, d = est.pos_ned_m
        lat, lon, alt = self.origin.to_geodetic(n, e, d)
        g = self.gimbal.attitude
        yaw = est.yaw_rad + g.yaw_rad
        pitch = g.pitch_rad
        cy, sy, cp, sp = (
            math.cos(yaw / 2),
            math.sin(yaw / 2),
            math.cos(pitch / 2),
            math.sin(pitch / 2),
        )
        q = (cy * cp, -sy * sp, cy * sp, sy * cp)  # yaw then pitch (ZY, no roll)
        self._out.append(PhotoTaken(now_us, self.photos, lat, lon, alt, -d, q))
        if self._photos_left > 0:
            self._photos_left -= 1

    def drain(self) -> list[PayloadReport]:
        out, self._out = self._out, []
        return out

    @property
    def photo_interval_s(self) -> float:
        """Interval of a running interval capture (0: none), for CAMERA_CAPTURE_STATUS."""
        return self._photo_interval_s if self._photos_left != 0 else 0.0

    @property
    def confirmed_tracks(self) -> tuple[FireTrack, ...]:
        return self.tracker.confirmed_tracks
