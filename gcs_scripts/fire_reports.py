"""Fire reports as a ground station hears them, parsed once for every script.

The vehicle tells the ground about a fire in two standard ways (docs/mavlink.md):

* a STATUSTEXT (severity WARNING) the first time track N is confirmed,
  ``"Fire N at LAT, LON (CONF%)"`` — every MAVLink client shows it — and when announced
  tracks turn out to be one fire, ``"Fire 8 is Fire 4 at LAT, LON"``;
* a CAMERA_IMAGE_CAPTURED from its camera component (compid 100) for each fire report,
  geotagged with the geolocated fire position and ``file_url``
  ``hexsitl://fire/<track>?conf=<c>&temp_k=<T>&new=<0|1>&n=<count>&unc_m=<u>[&merged=8]``;
  photos carry ``hexsitl://photo/<index>`` and the vehicle's position.

:class:`DetectionLog` merges both into one row per track id, so fire_survey, fire_track and
monitor print the same table: an update moves the row, a merge replaces the merged ids'
rows by the survivor's. Parsers return None for anything else: peer text never raises.
Like monitor, this module imports nothing from the vehicle (a client over the wire).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

URL_SCHEME = "hexsitl"
WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3
_NUM = r"[-+]?\d+(?:\.\d+)?"
FIRE_TEXT_RE = re.compile(
    rf"^\s*Fire\s+(?P<track>\d+)\s+at\s+(?P<lat>{_NUM})\s*,\s*(?P<lon>{_NUM})"
    rf"\s*\(\s*(?P<conf>{_NUM})\s*%\s*\)"
)
MERGE_TEXT_RE = re.compile(
    rf"^\s*Fire\s+(?P<gone>\d+(?:\s*,\s*\d+)*)\s+is\s+Fire\s+(?P<track>\d+)\s+at\s+"
    rf"(?P<lat>{_NUM})\s*,\s*(?P<lon>{_NUM})"
)


@dataclass(frozen=True, slots=True)
class FireText:
    """A parsed fire STATUSTEXT; ``confidence`` is a fraction (0..1)."""

    track_id: int
    lat_deg: float
    lon_deg: float
    confidence: float


@dataclass(frozen=True, slots=True)
class MergeText:
    """A parsed merge STATUSTEXT: ``merged_ids`` are now ``track_id``, at (lat, lon)."""

    track_id: int
    merged_ids: tuple[int, ...]
    lat_deg: float
    lon_deg: float


@dataclass(frozen=True, slots=True)
class FireUrl:
    """The query of a fire report's ``file_url``; NaN / 0 where a field is missing."""

    track_id: int
    confidence: float
    temperature_k: float
    new: bool
    count: int
    uncertainty_m: float = math.nan
    merged_ids: tuple[int, ...] = ()
    """Ids the vehicle merged into this track (their rows go)."""


def _latlon_ok(lat: float, lon: float) -> bool:
    return math.isfinite(lat) and math.isfinite(lon) and abs(lat) <= 90.0 and abs(lon) <= 180.0


def parse_fire_text(text: str) -> FireText | None:
    """``"Fire 3 at 47.399541, 8.541626 (87%)"`` -> FireText(3, 47.399541, 8.541626, 0.87)."""
    m = FIRE_TEXT_RE.match(text)
    if m is None:
        return None
    lat, lon, conf = float(m["lat"]), float(m["lon"]), float(m["conf"])
    if not _latlon_ok(lat, lon):
        return None
    return FireText(int(m["track"]), lat, lon, conf / 100.0)


def _ids(text: str) -> tuple[int, ...]:
    """``"6, 8"`` -> (6, 8); () unless every item is a number."""
    items = [x.strip() for x in text.split(",")]
    return tuple(int(x) for x in items) if all(x.isdigit() for x in items) else ()


def parse_merge_text(text: str) -> MergeText | None:
    """``"Fire 8 is Fire 4 at 47.399541, 8.541626"`` -> MergeText(4, (8,), 47.3995.., 8.5416..)."""
    m = MERGE_TEXT_RE.match(text)
    if m is None:
        return None
    lat, lon = float(m["lat"]), float(m["lon"])
    gone = _ids(m["gone"])
    if not _latlon_ok(lat, lon) or not gone:
        return None
    return MergeText(int(m["track"]), gone, lat, lon)


def _fraction(v: float) -> float:
    """A confidence given as a fraction, or as a percentage when above 1."""
    return v / 100.0 if v > 1.0 else v


def _query_float(q: dict[str, list[str]], key: str) -> float:
    try:
        v = float(q[key][0])
    except (KeyError, IndexError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


def parse_fire_url(url: str) -> FireUrl | None:
    """``hexsitl://fire/3?conf=0.9&temp_k=650&new=1&n=4`` -> FireUrl(3, 0.9, 650.0, True, 4)."""
    try:
        parts = urlsplit(url.strip())
    except ValueError:
        return None
    if parts.scheme != URL_SCHEME or parts.netloc != "fire":
        return None
    track = parts.path.strip("/")
    if not track.isdigit():
        return None
    q = parse_qs(parts.query)
    conf = _query_float(q, "conf")
    count = _query_float(q, "n")
    return FireUrl(
        track_id=int(track),
        confidence=_fraction(conf) if math.isfinite(conf) else math.nan,
        temperature_k=_query_float(q, "temp_k"),
        new=_query_float(q, "new") == 1.0,
        count=int(count) if math.isfinite(count) and count >= 0 else 0,
        uncertainty_m=_query_float(q, "unc_m"),
        merged_ids=_ids(q["merged"][0]) if q.get("merged") else (),
    )


def parse_photo_url(url: str) -> int | None:
    """``hexsitl://photo/12`` -> 12; anything else None."""
    try:
        parts = urlsplit(url.strip())
    except ValueError:
        return None
    index = parts.path.strip("/")
    if parts.scheme != URL_SCHEME or parts.netloc != "photo" or not index.isdigit():
        return None
    return int(index)


def offset_ne_m(
    from_lat_deg: float, from_lon_deg: float, lat_deg: float, lon_deg: float
) -> tuple[float, float]:
    """(north_m, east_m) of a point from another: the tangent plane with the WGS-84 radii
    of curvature at the first point (cm-accurate over a few km, as autopilot/lib/geodesy.py)."""
    s = math.sin(math.radians(from_lat_deg))
    d = 1.0 - WGS84_E2 * s * s
    r_meridian = WGS84_A_M * (1.0 - WGS84_E2) / (d * math.sqrt(d))
    r_east = WGS84_A_M / math.sqrt(d) * math.cos(math.radians(from_lat_deg))
    return (
        math.radians(lat_deg - from_lat_deg) * r_meridian,
        math.radians(lon_deg - from_lon_deg) * r_east,
    )


def distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Horizontal distance between two points a few km apart or less."""
    return math.hypot(*offset_ne_m(lat1_deg, lon1_deg, lat2_deg, lon2_deg))


@dataclass(slots=True)
class FireRecord:
    """What is known about one fire track: the latest position and the best confidence."""

    track_id: int
    lat_deg: float
    lon_deg: float
    confidence: float
    first_seen_s: float
    last_seen_s: float
    count: int = 1
    """Detections behind the track (the report's n=, or the reports heard)."""
    temperature_k: float = math.nan
    reports: int = 1
    """Messages heard about this track (STATUSTEXT and camera reports)."""
    uncertainty_m: float = math.nan
    """The latest report's uncertainty (its ``unc_m``)."""
    merged_ids: tuple[int, ...] = ()
    """Ids merged into this track: the same fire, reported earlier under another id."""


class DetectionLog:
    """Fire tracks merged from STATUSTEXT and camera reports; times are the caller's."""

    def __init__(self) -> None:
        self._records: dict[int, FireRecord] = {}
        self._alias: dict[int, int] = {}
        """Merged-away id -> the id it became (late or re-sent reports are redirected)."""
        self.photos = 0
        self.latest: FireRecord | None = None
        """The track of the most recent fire report (the fire to follow)."""

    @property
    def records(self) -> list[FireRecord]:
        return [self._records[k] for k in sorted(self._records)]

    def __len__(self) -> int:
        return len(self._records)

    def _update(
        self, track_id: int, lat: float, lon: float, conf: float, t_s: float
    ) -> tuple[FireRecord, bool]:
        track_id = self.resolve(track_id)
        rec = self._records.get(track_id)
        if rec is None:
            rec = FireRecord(track_id, lat, lon, conf, t_s, t_s, reports=0, count=0)
            self._records[track_id] = rec
            created = True
        else:
            created = False
            rec.lat_deg, rec.lon_deg = lat, lon
            rec.first_seen_s = min(rec.first_seen_s, t_s)
            rec.last_seen_s = max(rec.last_seen_s, t_s)
            if math.isfinite(conf):
                rec.confidence = conf if math.isnan(rec.confidence) else max(rec.confidence, conf)
        rec.reports += 1
        self.latest = rec
        return rec, created

    def resolve(self, track_id: int) -> int:
        """The id a track is known by now (itself unless it was merged away)."""
        seen: set[int] = set()
        while track_id in self._alias and track_id not in seen:
            seen.add(track_id)
            track_id = self._alias[track_id]
        return track_id

    def _merge(self, survivor: FireRecord, merged_ids: tuple[int, ...]) -> None:
        """Replace the merged ids' rows by the survivor's (earliest first seen, best
        confidence, reports summed)."""
        for gone in merged_ids:
            if gone == survivor.track_id:
                continue
            self._alias[gone] = survivor.track_id
            old = self._records.pop(gone, None)
            if old is not None:
                survivor.first_seen_s = min(survivor.first_seen_s, old.first_seen_s)
                survivor.last_seen_s = max(survivor.last_seen_s, old.last_seen_s)
                if math.isfinite(old.confidence) and not old.confidence <= survivor.confidence:
                    survivor.confidence = old.confidence
                survivor.reports += old.reports
                survivor.count = max(survivor.count, old.count)
                survivor.merged_ids += (gone, *old.merged_ids)
            elif gone not in survivor.merged_ids:
                survivor.merged_ids += (gone,)
        survivor.merged_ids = tuple(sorted(set(survivor.merged_ids)))

    def add_text(self, text: str, t_s: float) -> FireRecord | None:
        """A STATUSTEXT; the record when it was a fire report or a merge (None otherwise)."""
        merge = parse_merge_text(text)
        if merge is not None:
            rec, _ = self._update(merge.track_id, merge.lat_deg, merge.lon_deg, math.nan, t_s)
            rec.count = max(rec.count, 1)
            self._merge(rec, merge.merged_ids)
            return rec
        fire = parse_fire_text(text)
        if fire is None:
            return None
        rec, _ = self._update(fire.track_id, fire.lat_deg, fire.lon_deg, fire.confidence, t_s)
        rec.count = max(rec.count, 1)
        return rec

    def add_capture(self, lat_deg: float, lon_deg: float, file_url: str, t_s: float) -> bool:
        """A CAMERA_IMAGE_CAPTURED; True when it was a fire report (photos are counted)."""
        if parse_photo_url(file_url) is not None:
            self.photos += 1
            return False
        fire = parse_fire_url(file_url)
        if fire is None or not _latlon_ok(lat_deg, lon_deg):
            return False
        rec, _ = self._update(fire.track_id, lat_deg, lon_deg, fire.confidence, t_s)
        rec.count = max(rec.count, fire.count, 1)
        if math.isfinite(fire.temperature_k):
            rec.temperature_k = fire.temperature_k
        if math.isfinite(fire.uncertainty_m):
            rec.uncertainty_m = fire.uncertainty_m
        if fire.merged_ids:
            self._merge(rec, fire.merged_ids)
        return True

    def nearest(self, lat_deg: float, lon_deg: float) -> tuple[FireRecord, float] | None:
        """The track closest to a point, and its distance in metres."""
        best: tuple[FireRecord, float] | None = None
        for rec in self._records.values():
            d = distance_m(lat_deg, lon_deg, rec.lat_deg, rec.lon_deg)
            if best is None or d < best[1]:
                best = (rec, d)
        return best


def _f(v: float, spec: str) -> str:
    return format(v, spec) if math.isfinite(v) else "-"


TABLE_HEADER = "track      lat deg       lon deg  first seen s  conf %  count   temp K"


def format_table(records: list[FireRecord]) -> list[str]:
    """The detection table, one line per track (``first seen`` in the caller's clock)."""
    if not records:
        return ["no fire detected"]
    lines = [TABLE_HEADER]
    for r in records:
        lines.append(
            f"{r.track_id:5d} {r.lat_deg:12.7f} {r.lon_deg:13.7f} {_f(r.first_seen_s, '13.1f')} "
            f"{_f(100.0 * r.confidence, '7.0f')} {r.count:6d} {_f(r.temperature_k, '8.0f')}"
        )
    return lines


def format_panel(
    records: list[FireRecord],
    photos: int,
    lat_deg: float,
    lon_deg: float,
    now_s: float = math.nan,
    max_rows: int = 8,
) -> list[str]:
    """monitor's detections panel: a count line, then the most recent tracks with their
    distance from the vehicle at (lat, lon) and the report's age on the caller's clock."""
    head = f"fires     {len(records)} track(s), {photos} photo(s)"
    if not records:
        return [head.replace("0 track(s)", "none reported")]
    lines = [head]
    recent = sorted(records, key=lambda r: r.last_seen_s)[-max_rows:]
    for r in sorted(recent, key=lambda r: r.track_id):
        far = distance_m(lat_deg, lon_deg, r.lat_deg, r.lon_deg)
        lines.append(
            f"  fire {r.track_id:<3d} {r.lat_deg:.7f} {r.lon_deg:.7f}  "
            f"conf {_f(100.0 * r.confidence, '.0f')}%  n {r.count}  "
            f"temp {_f(r.temperature_k, '.0f')} K  {_f(far, '.0f')} m away  "
            f"seen {_f(now_s - r.last_seen_s, '.0f')} s ago"
        )
    if len(records) > len(recent):
        lines.append(f"  ... {len(records) - len(recent)} older track(s)")
    return lines


CSV_FIELDS = (
    "track_id",
    "lat_deg",
    "lon_deg",
    "first_seen_s",
    "last_seen_s",
    "confidence",
    "count",
    "temperature_k",
    "reports",
)


def write_csv(path: Path, records: list[FireRecord]) -> None:
    """One row per track; empty cells for unknown values."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_FIELDS)
        for r in records:
            w.writerow(
                [
                    r.track_id,
                    f"{r.lat_deg:.7f}",
                    f"{r.lon_deg:.7f}",
                    _cell(r.first_seen_s, ".2f"),
                    _cell(r.last_seen_s, ".2f"),
                    _cell(r.confidence, ".3f"),
                    r.count,
                    _cell(r.temperature_k, ".1f"),
                    r.reports,
                ]
            )


def _cell(v: float, spec: str) -> str:
    return format(v, spec) if math.isfinite(v) else ""
