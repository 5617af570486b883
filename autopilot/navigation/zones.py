"""Fence zones in the local NED frame: the one shape type fences, planner and checks share.

A zone comes from one of three places — the MAVLink fence protocol (items 5001..5004),
a QGroundControl .plan's ``geoFence`` section (both end up as fence ``MissionItem``s) or
the scenario's ``no_fly_zones`` — and is reduced here to a shapely geometry in metres
north / east of home, so that distance, buffering by a margin and segment intersection
are a library call rather than hand-written geometry.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Final, Protocol

import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from autopilot.lib.geodesy import GeoOrigin
from autopilot.msg.mission_item import MISSION_TYPE_FENCE, MissionItem

FENCE_RETURN_POINT: Final = 5000
FENCE_POLYGON_INCLUSION: Final = 5001
FENCE_POLYGON_EXCLUSION: Final = 5002
FENCE_CIRCLE_INCLUSION: Final = 5003
FENCE_CIRCLE_EXCLUSION: Final = 5004

CIRCLE_QUAD_SEGS: Final = 16
"""Segments per quarter circle when a circle becomes a polygon (error < 0.5 % of r)."""


@dataclass(frozen=True)
class Zone:
    """One inclusion or exclusion area, from the ground up (fences have no floor/ceiling).

    ``geometry`` is a shapely Polygon in (north_m, east_m) coordinates: x = north,
    y = east, so that shapely's distances are metres.
    """

    name: str
    inclusion: bool
    geometry: Polygon
    source: str
    """'fence' (MAVLink / .plan) or 'scenario' (the world's no-fly zones)."""
    circle_center_ne_m: tuple[float, float] | None = None
    circle_radius_m: float = 0.0

    @property
    def is_circle(self) -> bool:
        return self.circle_center_ne_m is not None

    def contains_ne(self, n_m: float, e_m: float) -> bool:
        if self.circle_center_ne_m is not None:
            dn = n_m - self.circle_center_ne_m[0]
            de = e_m - self.circle_center_ne_m[1]
            return dn * dn + de * de <= self.circle_radius_m * self.circle_radius_m
        return bool(shapely.contains_xy(self.geometry, n_m, e_m))

    def distance_m(self, n_m: float, e_m: float) -> float:
        """Distance to the zone's boundary from outside (0 inside)."""
        if self.circle_center_ne_m is not None:
            dn = n_m - self.circle_center_ne_m[0]
            de = e_m - self.circle_center_ne_m[1]
            return max(0.0, (dn * dn + de * de) ** 0.5 - self.circle_radius_m)
        return float(self.geometry.distance(Point(n_m, e_m)))


def circle_zone(
    name: str, center_ne_m: tuple[float, float], radius_m: float, inclusion: bool, source: str
) -> Zone:
    geom = Point(center_ne_m).buffer(radius_m, quad_segs=CIRCLE_QUAD_SEGS)
    return Zone(name, inclusion, geom, source, (float(center_ne_m[0]), float(center_ne_m[1])),
                float(radius_m))  # fmt: skip


def polygon_zone(
    name: str, vertices_ne_m: Sequence[tuple[float, float]], inclusion: bool, source: str
) -> Zone:
    return Zone(name, inclusion, Polygon([(float(n), float(e)) for n, e in vertices_ne_m]), source)


class ZoneSpec(Protocol):
    """A zone as a world description declares it: a polygon, or a circle when it has none."""

    @property
    def name(self) -> str: ...
    @property
    def polygon_ne_m(self) -> Sequence[tuple[float, float]] | None: ...
    @property
    def center_ne_m(self) -> tuple[float, float] | None: ...
    @property
    def radius_m(self) -> float: ...
    @property
    def inclusion(self) -> bool: ...


class ZoneSource(Protocol):
    """Anything that declares no-fly zones and geofences (a scenario, by duck typing: the
    stack does not import the simulator)."""

    @property
    def no_fly_zones(self) -> Sequence[ZoneSpec]: ...
    @property
    def geofences(self) -> Sequence[ZoneSpec]: ...


def zones_from_scenario(scenario: ZoneSource) -> tuple[Zone, ...]:
    """The world's no-fly zones (exclusion) and geofences (inclusion or exclusion), named
    as in the scenario file."""
    out: list[Zone] = []
    for z in (*scenario.no_fly_zones, *scenario.geofences):
        if z.polygon_ne_m is not None:
            out.append(polygon_zone(z.name, z.polygon_ne_m, z.inclusion, "scenario"))
        else:
            assert z.center_ne_m is not None
            out.append(circle_zone(z.name, z.center_ne_m, z.radius_m, z.inclusion, "scenario"))
    return tuple(out)


def zones_from_fence_items(items: Iterable[MissionItem], origin: GeoOrigin) -> tuple[Zone, ...]:
    """Fence items (already validated: polygons complete) to zones named 'fence item N'.

    A polygon is named after its first vertex's sequence number, as PX4 and QGC number
    them; the return point (5000) is not a zone and is skipped.
    """
    out: list[Zone] = []
    run: list[MissionItem] = []
    for it in items:
        if it.mission_type != MISSION_TYPE_FENCE:
            continue
        cmd = it.command
        if cmd in (FENCE_POLYGON_INCLUSION, FENCE_POLYGON_EXCLUSION):
            run.append(it)
            if len(run) == int(run[0].param1):
                verts = [_ne(v, origin) for v in run]
                inc = cmd == FENCE_POLYGON_INCLUSION
                kind = "inclusion" if inc else "exclusion"
                out.append(polygon_zone(f"fence item {run[0].seq} ({kind} polygon)", verts,
                                        inc, "fence"))  # fmt: skip
                run = []
        elif cmd in (FENCE_CIRCLE_INCLUSION, FENCE_CIRCLE_EXCLUSION):
            inc = cmd == FENCE_CIRCLE_INCLUSION
            kind = "inclusion" if inc else "exclusion"
            out.append(circle_zone(f"fence item {it.seq} ({kind} circle)", _ne(it, origin),
                                   it.param1, inc, "fence"))  # fmt: skip
    return tuple(out)


def _ne(it: MissionItem, origin: GeoOrigin) -> tuple[float, float]:
    n, e, _ = origin.to_ned(it.lat_deg, it.lon_deg, origin.alt_m)
    return (n, e)


def union_of_exclusions(zones: Iterable[Zone], margin_m: float = 0.0) -> BaseGeometry:
    """All exclusion zones grown by ``margin_m``, as one shapely geometry."""
    geoms = [z.geometry.buffer(margin_m, quad_segs=CIRCLE_QUAD_SEGS) if margin_m > 0
             else z.geometry for z in zones if not z.inclusion]  # fmt: skip
    return shapely.union_all(geoms)


def fence_items_from_zones(zones: Iterable[Zone], origin: GeoOrigin) -> tuple[MissionItem, ...]:
    """Zones as fence-protocol items (5001..5004), the inverse of zones_from_fence_items:
    what a .plan's geoFence or a fence upload carries. Circles stay circles."""
    out: list[MissionItem] = []

    def add(cmd: int, p1: float, n: float, e: float) -> None:
        lat, lon, _ = origin.to_geodetic(n, e, 0.0)
        out.append(MissionItem(len(out), 0, cmd, 0, 1, p1, 0.0, 0.0, 0.0, round(lat * 1e7),
                               round(lon * 1e7), 0.0, MISSION_TYPE_FENCE))  # fmt: skip

    for z in zones:
        if z.circle_center_ne_m is not None:
            cmd = FENCE_CIRCLE_INCLUSION if z.inclusion else FENCE_CIRCLE_EXCLUSION
            add(cmd, z.circle_radius_m, *z.circle_center_ne_m)
        else:
            ring = list(z.geometry.exterior.coords)[:-1]
            cmd = FENCE_POLYGON_INCLUSION if z.inclusion else FENCE_POLYGON_EXCLUSION
            for n, e in ring:
                add(cmd, float(len(ring)), float(n), float(e))
    return tuple(out)
