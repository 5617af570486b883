"""A cooperative fire survey: N vehicles split the area in strips, fly at once, one table.

Each vehicle is a separate MAVSDK system on its own connection (PX4's multi-vehicle
numbering: vehicle k's API link sends to 14540+k, so the default URLs are
``udpin://0.0.0.0:14540``, ``...:14541``...; ``hexsitl run --vehicles N`` serves them).
The area (metres about the first vehicle's home, or degrees) is cut into N strips of
equal width along east; each vehicle gets the strip seen from its own home, and flies it
as gcs_scripts/fire_survey.py flies a whole area (lawnmower from ``hexsitl plan survey``,
upload, arm, fly, return, disarm) while its fire reports are collected. Then the reports
of all vehicles are merged: two fires reported by different vehicles are one when they
lie within their combined uncertainty (:func:`merge_reports`), and one table is printed.
Like every ground script it is a client over the wire: it imports neither the vehicle
nor the simulator.

    python -m gcs_scripts.cooperative_survey --vehicles 2 \\
        --area "125,-400;125,-200;275,-200;275,-400" --alt 40

Exit codes: 0 flown (with or without fires), 1 a vehicle missing or a failed step, 2 bad
arguments.
"""

from __future__ import annotations

import argparse
import asyncio
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from shapely.geometry import Polygon, box

from gcs_scripts.fire_reports import FireRecord, distance_m, offset_ne_m
from gcs_scripts.fire_survey import (
    FireListener,
    Say,
    SurveyOptions,
    SurveyResult,
    _fly_survey,
    connect,
    home_origin,
    new_mavsdk,
    options_from_args,
    vehicle_clock,
)
from gcs_scripts.fire_survey import build_parser as survey_parser
from gcs_scripts.fly_plan import FlightError, script_main
from gcs_scripts.survey_plan import Home, UsageError

API_PORT_BASE = 14540
DEFAULT_UNCERTAINTY_M = 5.0
"""A report's uncertainty when it states none (the STATUSTEXT form carries none): about
the geolocation error p95 of ``hexsitl bench fire`` plus the receiver's error."""
MAX_VEHICLES = 16


# --- the area split (no vehicle needed) ------------------------------------------------------


def split_strips(area_ne_m: Sequence[tuple[float, float]], n: int) -> list[Polygon]:
    """The area cut into ``n`` strips of equal east-west width (west first); a strip that
    falls apart (a concave area) keeps its largest piece."""
    poly = Polygon(area_ne_m)
    if not poly.is_valid or poly.area <= 0.0:
        raise UsageError("--area: the corners do not make a simple polygon")
    n_min, e_min, n_max, e_max = poly.bounds  # x = north, y = east
    w = (e_max - e_min) / n
    out = []
    for k in range(n):
        piece = poly.intersection(box(n_min, e_min + k * w, n_max, e_min + (k + 1) * w))
        if piece.geom_type == "MultiPolygon":
            piece = max(piece.geoms, key=lambda g: g.area)
        if not isinstance(piece, Polygon) or piece.area <= 0.0:
            raise UsageError(f"--area: strip {k + 1} of {n} is empty")
        out.append(piece)
    return out


def shifted(poly: Polygon, dn_m: float, de_m: float) -> tuple[tuple[float, float], ...]:
    """The polygon's corners moved by (-dn, -de): seen from a home (dn, de) away."""
    return tuple((n - dn_m, e - de_m) for n, e in list(poly.exterior.coords)[:-1])


# --- merging the vehicles' reports -------------------------------------------------------------


@dataclass(slots=True)
class MergedFire:
    """One fire as the fleet saw it: the reports of one or more vehicles combined."""

    fire_id: int
    lat_deg: float
    lon_deg: float
    confidence: float
    uncertainty_m: float
    first_seen_s: float
    last_seen_s: float
    detections: int
    seen_by: list[tuple[int, int]] = field(default_factory=list)
    """(sysid, that vehicle's track id) of every report merged here."""


def _unc(r: FireRecord) -> float:
    u = r.uncertainty_m
    return u if math.isfinite(u) and u > 0.0 else DEFAULT_UNCERTAINTY_M


def merge_reports(per_vehicle: dict[int, list[FireRecord]]) -> list[MergedFire]:
    """Fires of different vehicles within their combined uncertainty (u_a + u_b) are one
    fire; chains join (single linkage). A vehicle's own tracks are never joined here: its
    tracker already merged what it could. The merged position is the inverse-variance
    mean (weights 1/u^2), its uncertainty 1/sqrt(sum 1/u^2); confidence the best one."""
    recs = [(sysid, r) for sysid in sorted(per_vehicle) for r in per_vehicle[sysid]]
    parent = list(range(len(recs)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, (si, ri) in enumerate(recs):
        for j in range(i + 1, len(recs)):
            sj, rj = recs[j]
            if si == sj:
                continue
            if distance_m(ri.lat_deg, ri.lon_deg, rj.lat_deg, rj.lon_deg) <= _unc(ri) + _unc(rj):
                parent[root(j)] = root(i)
    groups: dict[int, list[int]] = {}
    for i in range(len(recs)):
        groups.setdefault(root(i), []).append(i)
    out: list[MergedFire] = []
    for members in sorted(groups.values(), key=lambda m: min(recs[i][1].first_seen_s for i in m)):
        rs = [recs[i][1] for i in members]
        w = [1.0 / (_unc(r) ** 2) for r in rs]
        sw = sum(w)
        lat0, lon0 = rs[0].lat_deg, rs[0].lon_deg
        # the mean in metres about the first report (degrees of longitude are not metres)
        offs = [offset_ne_m(lat0, lon0, r.lat_deg, r.lon_deg) for r in rs]
        dn = sum(wi * o[0] for wi, o in zip(w, offs, strict=True)) / sw
        de = sum(wi * o[1] for wi, o in zip(w, offs, strict=True)) / sw
        n1, e1 = offset_ne_m(lat0, lon0, lat0 + 1e-3, lon0 + 1e-3)
        out.append(
            MergedFire(
                fire_id=len(out) + 1,
                lat_deg=lat0 + dn / n1 * 1e-3,
                lon_deg=lon0 + de / e1 * 1e-3,
                confidence=max(r.confidence for r in rs),
                uncertainty_m=1.0 / math.sqrt(sw),
                first_seen_s=min(r.first_seen_s for r in rs),
                last_seen_s=max(r.last_seen_s for r in rs),
                detections=sum(r.count for r in rs),
                seen_by=[(recs[i][0], recs[i][1].track_id) for i in members],
            )
        )
    return out


def merged_table(fires: list[MergedFire]) -> list[str]:
    lines = [
        "fire      lat deg       lon deg  conf  unc m  first seen s  last seen s  detections"
        "  seen by (sysid:track)"
    ]
    for f in fires:
        by = " ".join(f"{s}:{t}" for s, t in f.seen_by)
        lines.append(
            f"{f.fire_id:4d}  {f.lat_deg:11.7f}  {f.lon_deg:12.7f}  {100 * f.confidence:3.0f}%"
            f"  {f.uncertainty_m:5.1f}  {f.first_seen_s:12.1f}  {f.last_seen_s:11.1f}"
            f"  {f.detections:10d}  {by}"
        )
    if not fires:
        lines.append("  (no fire reported)")
    return lines


# --- the flights ----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class CoopOptions:
    survey: SurveyOptions
    urls: tuple[str, ...]


def build_parser() -> argparse.ArgumentParser:
    p = survey_parser()
    p.prog = "cooperative_survey"
    p.description = (
        "Split a survey area among N vehicles (strips), fly them at once with MAVSDK, merge "
        "their fire reports and print one table."
    )
    p.add_argument("--vehicles", type=int, default=2, metavar="N", help="fleet size (2)")
    p.add_argument(
        "--urls",
        default=None,
        metavar="URL,URL,...",
        help="one MAVSDK URL per vehicle (default udpin://0.0.0.0:14540+k; --connect ignored)",
    )
    return p


def coop_options_from_args(ns: argparse.Namespace) -> CoopOptions:
    if not 1 <= ns.vehicles <= MAX_VEHICLES:
        raise UsageError(f"--vehicles: {ns.vehicles} out of range 1..{MAX_VEHICLES}")
    if ns.csv is not None or ns.plan_out is not None:
        raise UsageError("--csv / --plan-out: not supported by the cooperative survey")
    ns.plan_out = None
    survey = options_from_args(ns)
    if ns.urls is None:
        urls = tuple(f"udpin://0.0.0.0:{API_PORT_BASE + k}" for k in range(ns.vehicles))
    else:
        urls = tuple(u.strip() for u in ns.urls.split(",") if u.strip())
        if len(urls) != ns.vehicles:
            raise UsageError(f"--urls: {len(urls)} URLs for {ns.vehicles} vehicles")
    if survey.area_ne_m is not None:
        split_strips(survey.area_ne_m, ns.vehicles)  # an unusable area fails before flying
    return CoopOptions(survey, urls)


@dataclass(slots=True)
class VehicleRun:
    sysid: int
    drone: Any
    telemetry: Any
    home: Home
    result: SurveyResult | None = None
    error: str | None = None


def _strip_options(opts: SurveyOptions, strip: Polygon, lead: Home, home: Home) -> SurveyOptions:
    dn, de = offset_ne_m(lead.lat_deg, lead.lon_deg, home.lat_deg, home.lon_deg)
    return replace(opts, area_ne_m=shifted(strip, dn, de), area_latlon_deg=None)


async def _fly_one(run: VehicleRun, opts: SurveyOptions, say: Say) -> None:
    def tagged(line: str) -> None:
        say(f"[{run.sysid}] {line}")

    listener = FireListener(run.drone, run.telemetry, vehicle_clock(run.telemetry), tagged)
    listener.start()
    result = SurveyResult(detections=[])
    try:
        await _fly_survey(run.drone, opts, listener, result, tagged)
    except FlightError as exc:
        run.error = str(exc)
    finally:
        await listener.close()
    result.detections = listener.log.records
    result.photos = listener.log.photos
    result.camera_reports = listener.camera_reports
    run.result = result


async def cooperative_survey(opts: CoopOptions, say: Say = print) -> list[VehicleRun]:
    """Connect every vehicle, split the area, fly all strips at once."""
    systems = [new_mavsdk() for _ in opts.urls]
    runs: list[VehicleRun] = []
    try:
        for m, url in zip(systems, opts.urls, strict=True):
            drone = await connect(m, url, opts.survey.timeout_s, say)
            telemetry = TelemetryAsync(drone)
            home = await home_origin(telemetry)
            runs.append(VehicleRun(await drone.get_system_id(), drone, telemetry, home))
        sysids = [r.sysid for r in runs]
        if len(set(sysids)) != len(sysids):
            raise FlightError(f"two connections reach the same vehicle: sysids {sysids}")
        lead = runs[0].home
        s = opts.survey
        if s.area_ne_m is not None:
            area = s.area_ne_m
        else:
            assert s.area_latlon_deg is not None
            area = tuple(
                offset_ne_m(lead.lat_deg, lead.lon_deg, a, b) for a, b in s.area_latlon_deg
            )
        try:
            strips = split_strips(area, len(runs))
        except UsageError as exc:
            raise FlightError(str(exc)) from None
        for r, strip in zip(runs, strips, strict=True):
            n0, e0, n1, e1 = strip.bounds
            say(f"[{r.sysid}] strip n {n0:.0f}..{n1:.0f} m, e {e0:.0f}..{e1:.0f} m (lead's home)")
        await asyncio.gather(
            *(
                _fly_one(r, _strip_options(s, strip, lead, r.home), say)
                for r, strip in zip(runs, strips, strict=True)
            )
        )
        return runs
    finally:
        for r in runs:
            r.telemetry.destroy()
        for m in systems:
            m.destroy()


async def run(opts: CoopOptions, say: Say = print, err: Say | None = None) -> int:
    try:
        runs = await cooperative_survey(opts, say)
    except FlightError as exc:
        (err or say)(f"cooperative_survey: error: {exc}")
        return 1
    failed = [r for r in runs if r.error is not None]
    for r in runs:
        res = r.result
        n = len(res.detections) if res is not None else 0
        photos = res.photos if res is not None else 0
        state = f"failed: {r.error}" if r.error else "flown"
        say(f"vehicle {r.sysid}: {state}, {n} fire tracks, {photos} photos")
    per = {r.sysid: (r.result.detections if r.result else []) for r in runs}
    merged = merge_reports(per)
    total = sum(len(v) for v in per.values())
    say(f"merged: {total} reports from {len(runs)} vehicles -> {len(merged)} fires")
    for line in merged_table(merged):
        say(line)
    if failed:
        (err or say)(f"cooperative_survey: error: {len(failed)} of {len(runs)} vehicles failed")
        return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    return script_main(
        "cooperative_survey", argv, build_parser, coop_options_from_args, run, (UsageError,)
    )


if __name__ == "__main__":
    raise SystemExit(main())
