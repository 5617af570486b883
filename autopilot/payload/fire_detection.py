"""Where the vehicle believes the fires are: geolocation from its own estimate, and tracks.

Chain per hot spot of a :class:`~autopilot.msg.camera.CameraFrame`: pixel (u, v) -> camera
ray (the stack's own pinhole model, autopilot/payload/geolocation.py) -> rotated to NED with
the *estimated* heading plus the gimbal's reported angles (the gimbal stabilises pitch and
roll against the true horizon with its own IMU, so only the estimated yaw enters) ->
intersected with flat ground at the map's height under the estimated position -> NED ->
lat/lon/alt with the home origin.
Estimator error therefore moves the reported fire: a position error moves it one for one,
a heading error by (ground range x yaw error), a height error by (ground range / height x
height error); see docs/thermal_camera.md.

:class:`DetectionTracker` links detections of the same fire (single linkage: within a
radius of an earlier detection of the track) into tracks, emits a :class:`NewFireEvent`
when a track is confirmed and a :class:`FireMergedEvent` when announced tracks turn out to
be one fire, and keeps one :class:`DetectionRecord` per detection for
detections.csv (:func:`save_detections_csv`). The stack never sees truth: a record is keyed
by its frame time and hot-spot index, which the simulator's detections_truth.csv shares, and
scoring joins the two afterwards (autopilot/tools/detection_truth.py).
"""

from __future__ import annotations

import csv
import heapq
import math
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, fields, replace
from pathlib import Path

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.camera import CameraFrame, CameraInfo, HotSpot
from autopilot.msg.estimate import Estimate
from autopilot.payload.geolocation import estimated_camera_pose, geolocate

__all__ = [
    "CSV_COLUMNS",
    "DetectionRecord",
    "DetectionTracker",
    "FireMergedEvent",
    "FireTrack",
    "NewFireEvent",
    "estimated_camera_pose",
    "geolocate",
    "load_detections_csv",
    "save_detections_csv",
]

PointNE = tuple[float, float]

CSV_COLUMNS = (
    "time_s",
    "hot_spot",
    "reported_n_m",
    "reported_e_m",
    "reported_lat_deg",
    "reported_lon_deg",
    "reported_alt_m",
    "confidence",
    "temperature_k",
    "track_id",
)


@dataclass(frozen=True, slots=True)
class DetectionRecord:
    """One row of detections.csv (fields in :data:`CSV_COLUMNS` order): what the vehicle
    made of one hot spot, no truth."""

    time_s: float
    """The frame's time."""
    hot_spot: int
    """Index of the hot spot in its frame (with ``time_s``: the key of the truth log)."""
    reported_n_m: float
    reported_e_m: float
    reported_lat_deg: float
    reported_lon_deg: float
    reported_alt_m: float
    confidence: float
    temperature_k: float
    track_id: int


@dataclass(frozen=True, slots=True)
class FireTrack:
    """A fire as the vehicle knows it: linked detections (see :class:`DetectionTracker`)."""

    track_id: int
    count: int
    first_seen_s: float
    last_seen_s: float
    n_m: float
    """Mean reported position of all its detections: the centroid of the burning area as
    the camera saw it, over the whole flight."""
    e_m: float
    last_n_m: float
    """Position of the latest detection (a moving front is ahead of the mean)."""
    last_e_m: float
    lat_deg: float
    """Where the fire is now: the mean of the detections of the last ``recent_window_s``
    before ``last_seen_s`` (:attr:`recent_n_m`, :attr:`recent_e_m`), as lat/lon/alt."""
    lon_deg: float
    alt_m: float
    max_temperature_k: float
    max_confidence: float
    confirmed: bool
    recent_n_m: float = math.nan
    """Mean of the detections of the last ``recent_window_s`` (the reported position)."""
    recent_e_m: float = math.nan
    recent_spread_m: float = math.nan
    """RMS distance of the recent detections from their mean: how large the part of the
    fire behind the reported position is (with the vehicle's eph, the report's
    uncertainty)."""


@dataclass(frozen=True, slots=True)
class NewFireEvent:
    """A track was just confirmed: report it to the ground station."""

    time_s: float
    track: FireTrack


@dataclass(frozen=True, slots=True)
class FireMergedEvent:
    """Announced tracks turned out to be one fire: ``merged_ids`` now belong to ``track``
    (the survivor, which keeps its id); the ground station must drop their rows."""

    time_s: float
    track: FireTrack
    merged_ids: tuple[int, ...]


class _Track:
    __slots__ = (
        "confirmed",
        "count",
        "e_sum",
        "first_s",
        "frame_times",
        "id",
        "last_e",
        "last_n",
        "last_s",
        "max_conf",
        "max_t",
        "merged_into",
        "n_sum",
        "recent",
        "recent_e",
        "recent_n",
        "rows",
    )

    def __init__(self, track_id: int, t_s: float, n: float, e: float, temp: float, conf: float):
        self.id = track_id
        self.count = 1
        self.confirmed = False
        self.first_s = self.last_s = t_s
        self.n_sum, self.e_sum = n, e
        self.last_n, self.last_e = n, e
        self.max_t, self.max_conf = temp, conf
        self.recent: deque[tuple[float, float, float]] = deque(((t_s, n, e),))
        self.recent_n, self.recent_e = n, e
        """Sums over ``recent``."""
        self.rows: list[int] = []
        """Indices of its detections in ``DetectionTracker.records``."""
        self.merged_into: _Track | None = None
        self.frame_times: set[float] | None = {t_s}
        """Distinct frame times of its detections until it is confirmed (then None)."""

    def mean(self) -> PointNE:
        return self.n_sum / self.count, self.e_sum / self.count

    def recent_mean(self) -> PointNE:
        k = len(self.recent)
        return self.recent_n / k, self.recent_e / k

    def trim(self, window_s: float) -> None:
        """Drop recent detections older than ``window_s`` before the last one."""
        old = self.last_s - window_s
        q = self.recent
        while q[0][0] < old:
            _, n, e = q.popleft()
            self.recent_n -= n
            self.recent_e -= e

    def absorb(self, other: _Track) -> None:
        """Take over ``other``'s detections (it is merged away)."""
        self.count += other.count
        self.confirmed = self.confirmed or other.confirmed
        self.first_s = min(self.first_s, other.first_s)
        if other.last_s > self.last_s:
            self.last_s, self.last_n, self.last_e = other.last_s, other.last_n, other.last_e
        self.n_sum += other.n_sum
        self.e_sum += other.e_sum
        self.max_t = max(self.max_t, other.max_t)
        self.max_conf = max(self.max_conf, other.max_conf)
        self.recent = deque(heapq.merge(self.recent, other.recent))
        self.recent_n = math.fsum(d[1] for d in self.recent)
        self.recent_e = math.fsum(d[2] for d in self.recent)
        self.rows.extend(other.rows)
        if self.frame_times is not None:
            if other.frame_times is None:
                self.frame_times = None
            else:
                self.frame_times |= other.frame_times
        other.merged_into = self
        other.rows = []


def _root(tr: _Track) -> _Track:
    """The live track a (possibly merged-away) track now belongs to."""
    while tr.merged_into is not None:
        tr = tr.merged_into
    return tr


class DetectionTracker:
    """Links geolocated detections into fire tracks and keeps the detection records.

    Single linkage: a detection belongs to the track of any earlier detection within
    ``merge_radius_m`` of it, so a fire wider than the radius stays one track as long as
    its detections overlap. A detection within the radius of detections of several tracks
    joins them into one (:meth:`_merge`); a detection near none starts a track. Earlier
    detections are found in a spatial hash with cells of the merge radius (the 3 x 3
    cells around the detection), so the cost per detection depends on the local density
    of detections, not on the number of tracks or of detections so far.

    A track is confirmed (and a :class:`NewFireEvent` emitted, once per track) when it
    holds ``confirm_count`` detections from at least ``confirm_frames`` distinct frames
    within ``confirm_window_s``: a false alarm is a random hot pixel of one frame, a fire
    persists from frame to frame while it is in view (the payload asks for 3 frames within
    1.6 s: docs/fire_reporting.md). With ``same_fire_radius_m``, a track that would be
    confirmed within that distance of a confirmed track joins it instead: a fire's burning
    cells are a ring around cooled ground, and the camera can see two parts of the ring,
    more than the link radius apart, before the cells between. When one detection links
    confirmed tracks, the oldest keeps its id and a :class:`FireMergedEvent` names the
    others, so the ground station hears one fire. A track's reported position
    (``lat_deg``/``lon_deg``) is the mean of its detections of the last
    ``recent_window_s`` before its latest one: where the camera sees the fire now, not the
    centroid of everything that ever burned (kept
    as ``n_m``/``e_m``).
    """

    def __init__(
        self,
        origin: GeoOrigin,
        merge_radius_m: float = 15.0,
        confirm_count: int = 2,
        recent_window_s: float = 10.0,
        confirm_frames: int = 1,
        same_fire_radius_m: float | None = None,
        confirm_window_s: float = math.inf,
    ) -> None:
        if not (
            merge_radius_m > 0.0
            and confirm_count >= 1
            and recent_window_s >= 0.0
            and confirm_frames >= 1
            and (same_fire_radius_m is None or same_fire_radius_m >= merge_radius_m)
            and confirm_window_s >= 0.0
        ):
            raise ValueError(
                "merge_radius_m must be > 0, confirm_count >= 1, confirm_frames >= 1, "
                "recent_window_s >= 0, confirm_window_s >= 0 and "
                "same_fire_radius_m >= merge_radius_m"
            )
        self.origin = origin
        self.merge_radius_m = merge_radius_m
        self.confirm_count = confirm_count
        self.confirm_frames = confirm_frames
        self.confirm_window_s = confirm_window_s
        """The ``confirm_frames`` frames must lie within this span (s)."""
        self.same_fire_radius_m = same_fire_radius_m
        """A track that would be confirmed with a detection this close to a confirmed
        track's joins that track instead (None: off)."""
        self.joined = 0
        """Tracks that joined a confirmed track nearby instead of being announced."""
        self.recent_window_s = recent_window_s
        self.records: list[DetectionRecord] = []
        """One per detection; ``track_id`` is rewritten to the surviving id on a merge."""
        self.unlocated = 0
        """Detections whose ray missed the ground under the estimated pose."""
        self.merges = 0
        """Tracks merged away into an older one."""
        self.announced: list[tuple[float, int]] = []
        """(time s, id) of every :class:`NewFireEvent` :meth:`process_frame` returned: the
        "Fire N" the ground station heard (ids merged away later included)."""
        self.merge_log: list[tuple[float, int, tuple[int, ...]]] = []
        """(time s, survivor id, merged ids) of every :class:`FireMergedEvent` returned."""
        self._merged_now: list[tuple[_Track, list[int]]] = []
        """Merges of confirmed tracks since the last frame: (survivor, merged ids)."""
        self._tracks: dict[int, _Track] = {}
        """Live tracks by id, in creation order."""
        self._next_id = 1
        self._cells: dict[tuple[int, int], dict[_Track, list[PointNE]]] = {}
        """Spatial hash: cell -> track (maybe merged away: resolve with _root) -> points."""

    # --- input -----------------------------------------------------------------------------
    def process_frame(
        self,
        frame: CameraFrame,
        est: Estimate,
        camera: CameraInfo,
        ground_up_m: float,
    ) -> list[NewFireEvent | FireMergedEvent]:
        """Geolocate every hot spot of a frame with the estimate and the gimbal angles the
        frame carries, and track it.

        ``ground_up_m`` is the ground height the vehicle assumes under the scene (its
        terrain map at its estimated position, or 0 over flat land). New-fire events of
        tracks merged away later in the same frame are dropped (the ground station never
        hears those ids); merges of tracks announced in earlier frames come after the
        new-fire events, one per survivor, with the survivor as it is at the frame's end.
        """
        pose = estimated_camera_pose(est, frame.gimbal)
        events: list[NewFireEvent] = []
        self._merged_now = []
        t_s = frame.time_us * 1e-6
        for i, spot in enumerate(frame.hot_spots):
            g = geolocate(spot.u_px, spot.v_px, camera, pose, ground_up_m)
            if g is None:
                self.unlocated += 1
                continue
            ev = self.add(t_s, i, spot, g[0], g[1], ground_up_m)
            if ev is not None:
                events.append(ev)
        out: list[NewFireEvent | FireMergedEvent] = []
        for ev in events:
            if ev.track.track_id in self._tracks:
                out.append(ev)
                self.announced.append((t_s, ev.track.track_id))
        heard = {i for _, i in self.announced}
        merged: dict[_Track, list[int]] = {}
        for keep, ids in self._merged_now:
            merged.setdefault(_root(keep), []).extend(i for i in ids if i in heard)
        self._merged_now = []
        for keep, ids in merged.items():
            if ids:
                ev2 = FireMergedEvent(t_s, self._snapshot(keep, ground_up_m), tuple(sorted(ids)))
                out.append(ev2)
                self.merge_log.append((t_s, keep.id, ev2.merged_ids))
        return out

    def _linked(self, n_m: float, e_m: float, key: tuple[int, int]) -> list[_Track]:
        """Live tracks with a detection within the merge radius of (n, e)."""
        r2 = self.merge_radius_m**2
        found: list[_Track] = []
        ci, cj = key
        for i in (ci - 1, ci, ci + 1):
            for j in (cj - 1, cj, cj + 1):
                cell = self._cells.get((i, j))
                if cell is None:
                    continue
                for tr in list(cell):
                    live = _root(tr)
                    if live is not tr:  # merged away since it was stored: re-file its points
                        pts = cell.pop(tr)
                        if live in cell:
                            cell[live].extend(pts)
                        else:
                            cell[live] = pts
                    if live in found:
                        continue
                    for pn, pe in reversed(cell[live]):  # newest first: usually the nearest
                        if (pn - n_m) ** 2 + (pe - e_m) ** 2 <= r2:
                            found.append(live)
                            break
        return found

    def _merge(self, linked: list[_Track]) -> _Track:
        """Join tracks one detection links into the survivor: the oldest confirmed one if
        any is confirmed (an id the ground station heard stays), else the oldest. Its
        count, position sums and recent detections are the union; first seen the
        earliest, last seen / last position the latest; max temperature and confidence
        the maxima. Merged-away ids disappear from :attr:`tracks` and from the records."""
        confirmed = [t for t in linked if t.confirmed]
        keep = min(confirmed or linked, key=lambda t: t.id)
        gone = [t.id for t in confirmed if t is not keep]
        if gone:
            self._merged_now.append((keep, gone))
        for tr in sorted(linked, key=lambda t: t.id):
            if tr is keep:
                continue
            for row in tr.rows:
                self.records[row] = replace(self.records[row], track_id=keep.id)
            keep.absorb(tr)
            del self._tracks[tr.id]
            self.merges += 1
        return keep

    def add(
        self,
        time_s: float,
        hot_spot: int,
        det: HotSpot,
        n_m: float,
        e_m: float,
        ground_up_m: float,
    ) -> NewFireEvent | None:
        """Track one geolocated hot spot (index ``hot_spot`` in the frame at ``time_s``);
        returns the event if it confirms a track."""
        key = (math.floor(n_m / self.merge_radius_m), math.floor(e_m / self.merge_radius_m))
        linked = self._linked(n_m, e_m, key)
        if not linked:
            tr = _Track(self._next_id, time_s, n_m, e_m, det.temperature_k, det.confidence)
            self._tracks[tr.id] = tr
            self._next_id += 1
        else:
            tr = linked[0] if len(linked) == 1 else self._merge(linked)
            tr.count += 1
            tr.last_s = max(tr.last_s, time_s)
            tr.n_sum += n_m
            tr.e_sum += e_m
            tr.last_n, tr.last_e = n_m, e_m
            tr.max_t = max(tr.max_t, det.temperature_k)
            tr.max_conf = max(tr.max_conf, det.confidence)
            tr.recent.append((time_s, n_m, e_m))
            tr.recent_n += n_m
            tr.recent_e += e_m
            tr.trim(self.recent_window_s)
            if tr.frame_times is not None:
                tr.frame_times.add(time_s)
        cell = self._cells.setdefault(key, {})
        cell.setdefault(tr, []).append((n_m, e_m))
        tr.rows.append(len(self.records))
        lat, lon, alt = self.origin.to_geodetic(n_m, e_m, -ground_up_m)
        self.records.append(
            DetectionRecord(
                time_s,
                hot_spot,
                n_m,
                e_m,
                lat,
                lon,
                alt,
                det.confidence,
                det.temperature_k,
                tr.id,
            )
        )
        if (
            not tr.confirmed
            and tr.count >= self.confirm_count
            and tr.frame_times is not None
            and self._persistent(tr.frame_times)
        ):
            host = self._confirmed_near(tr)
            if host is not None:
                self._merge([host, tr])  # the host keeps its id; nothing new to announce
                self.joined += 1
                return None
            tr.confirmed = True
            tr.frame_times = None
            return NewFireEvent(time_s, self._snapshot(tr, ground_up_m))
        return None

    def _persistent(self, frame_times: set[float]) -> bool:
        """``confirm_frames`` distinct frames within ``confirm_window_s`` of each other."""
        k = self.confirm_frames
        if len(frame_times) < k:
            return False
        ts = sorted(frame_times)
        w = self.confirm_window_s + 1e-9
        return any(ts[i + k - 1] - ts[i] <= w for i in range(len(ts) - k + 1))

    def _confirmed_near(self, tr: _Track) -> _Track | None:
        """A confirmed track with a detection within ``same_fire_radius_m`` of one of
        ``tr``'s recent detections (None: none, or the rule is off). Runs once per track
        that is about to be confirmed."""
        radius = self.same_fire_radius_m
        if radius is None:
            return None
        r2 = radius * radius
        cell_m = self.merge_radius_m
        k = math.ceil(radius / cell_m)
        for _, n, e in tr.recent:
            ci, cj = math.floor(n / cell_m), math.floor(e / cell_m)
            for i in range(ci - k, ci + k + 1):
                for j in range(cj - k, cj + k + 1):
                    cell = self._cells.get((i, j))
                    if cell is None:
                        continue
                    for stored, pts in cell.items():
                        live = _root(stored)
                        if live is tr or not live.confirmed:
                            continue
                        if any((pn - n) ** 2 + (pe - e) ** 2 <= r2 for pn, pe in pts):
                            return live
        return None

    # --- output ----------------------------------------------------------------------------
    def _snapshot(self, tr: _Track, ground_up_m: float = 0.0) -> FireTrack:
        n, e = tr.mean()
        rn, re = tr.recent_mean()
        spread2 = math.fsum((d[1] - rn) ** 2 + (d[2] - re) ** 2 for d in tr.recent)
        lat, lon, alt = self.origin.to_geodetic(rn, re, -ground_up_m)
        return FireTrack(
            tr.id,
            tr.count,
            tr.first_s,
            tr.last_s,
            n,
            e,
            tr.last_n,
            tr.last_e,
            lat,
            lon,
            alt,
            tr.max_t,
            tr.max_conf,
            tr.confirmed,
            rn,
            re,
            math.sqrt(spread2 / len(tr.recent)),
        )

    @property
    def tracks(self) -> tuple[FireTrack, ...]:
        """The live tracks (confirmed or not), in creation order. Ids count 1, 2, ... as
        tracks are created; a merged-away id never comes back."""
        return tuple(self._snapshot(t) for t in self._tracks.values())

    @property
    def confirmed_tracks(self) -> tuple[FireTrack, ...]:
        return tuple(t for t in self.tracks if t.confirmed)


def _fmt(value: float | int) -> str:
    if isinstance(value, int):
        return str(value)
    return "nan" if math.isnan(value) else repr(float(value))


def save_detections_csv(path: Path | str, records: Iterable[DetectionRecord]) -> Path:
    """Write detections.csv: header :data:`CSV_COLUMNS`, one row per detection.

    Floats at full precision ('nan' when unknown), ``hot_spot`` and ``track_id`` as
    integers.
    """
    out = Path(path)
    names = [f.name for f in fields(DetectionRecord)]
    with out.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for rec in records:
            w.writerow([_fmt(getattr(rec, n)) for n in names])
    return out


def load_detections_csv(path: Path | str) -> list[DetectionRecord]:
    """Read back a file written by :func:`save_detections_csv`."""
    rows: list[DetectionRecord] = []
    with Path(path).open(newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            f = [float(row[c]) for c in CSV_COLUMNS[2:9]]
            rows.append(
                DetectionRecord(
                    float(row["time_s"]),
                    int(row["hot_spot"]),
                    f[0],
                    f[1],
                    f[2],
                    f[3],
                    f[4],
                    f[5],
                    f[6],
                    int(row["track_id"]),
                )
            )
    return rows
