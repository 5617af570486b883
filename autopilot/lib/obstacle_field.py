"""Obstacles and terrain as vertical prisms over footprints, with the line-of-sight query.

Pure geometry over plain data, shared by the simulator (its world blocks the receiver's
satellites) and the flight stack (its a-priori map predicts the same blocking for the
planner's HDOP cost): one implementation, so the prediction equals the simulated sky for
the same map. A :class:`ObstacleField` precomputes bounding boxes so that a ray test is a
few float comparisons for every obstacle the ray cannot reach.

Frame: local NED metres about home (``n``, ``e``, ``d``; ``d`` = -height above home's
ground). Terrain and obstacle heights are metres *up* from home's ground level.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

from autopilot.lib.polygon import (
    PolygonNE,
    distance_to_polygon_m,
    point_in_polygon,
    segment_meets_box,
    segments_cross,
)

Vec3 = tuple[float, float, float]

OBSTACLE_KINDS = ("building", "canopy", "ridge")
LOS_CLEAR: Final = 0
LOS_ATTENUATED: Final = 1
"""The ray passes only through tree canopy: the signal is weakened, not lost."""
LOS_BLOCKED: Final = 2


@dataclass(frozen=True, slots=True)
class TerrainGrid:
    """Heights on a regular grid; bilinear between nodes, clamped to the edge outside."""

    origin_n_m: float
    """North of the south-west node (row 0, column 0)."""
    origin_e_m: float
    spacing_m: float
    heights_m: tuple[tuple[float, ...], ...]
    """Rows from south to north, columns from west to east, metres up from home's ground."""


@dataclass(frozen=True, slots=True)
class Terrain:
    height_m: float = 0.0
    """Flat terrain height (used when ``grid`` is None)."""
    grid: TerrainGrid | None = None


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A vertical prism: ``polygon_ne_m`` from the ground up to ``height_m`` above it."""

    name: str
    kind: str
    """'building' and 'ridge' block a signal; 'canopy' attenuates it."""
    polygon_ne_m: PolygonNE
    height_m: float
    """Above the terrain at the polygon's first vertex (the prism's base)."""


@dataclass(frozen=True, slots=True)
class DegradedArea:
    """Where GNSS is worse than the sky view alone explains (interference, spoofing tests)."""

    name: str
    polygon_ne_m: PolygonNE
    extra_error_m: float = 0.0
    """Added root-sum-square to the horizontal and vertical 1-sigma position error."""
    jamming: bool = False
    """All satellites lost, and the receiver reports that it is being jammed."""
    outage: bool = False
    """All satellites lost (no signal, e.g. under a bridge or in a tunnel)."""

    def contains(self, n_m: float, e_m: float) -> bool:
        return point_in_polygon(n_m, e_m, self.polygon_ne_m)


class _Prism:
    __slots__ = ("edges", "emax", "emin", "is_box", "nmax", "nmin", "obstacle", "poly", "top_m")

    def __init__(self, obstacle: Obstacle, base_m: float) -> None:
        p = obstacle.polygon_ne_m
        self.obstacle = obstacle
        self.poly = p
        self.top_m = base_m + obstacle.height_m
        self.nmin = min(v[0] for v in p)
        self.nmax = max(v[0] for v in p)
        self.emin = min(v[1] for v in p)
        self.emax = max(v[1] for v in p)
        self.edges = tuple((p[i - 1][0], p[i - 1][1], p[i][0], p[i][1]) for i in range(len(p)))
        self.is_box = len(p) == 4 and all(
            (a[0] == b[0]) != (a[1] == b[1]) for a, b in zip(p, p[1:] + p[:1], strict=True)
        )
        """An axis-aligned rectangle: the box clip alone is the exact test."""

    def hit(self, n0: float, e0: float, n1: float, e1: float) -> bool:
        """Does the horizontal segment (n0, e0)-(n1, e1) touch the footprint?"""
        if not segment_meets_box(n0, e0, n1, e1, self.nmin, self.nmax, self.emin, self.emax):
            return False
        if self.is_box:
            return True
        if point_in_polygon(n0, e0, self.poly):
            return True
        for an, ae, bn, be in self.edges:  # noqa: SIM110 (a loop beats any() + generator)
            if segments_cross(n0, e0, n1, e1, an, ae, bn, be):
                return True
        return False


class ObstacleField:
    """Terrain and obstacle prisms with the queries a GNSS sky view and a map need."""

    __slots__ = (
        "_canopy",
        "_canopy_t",
        "_flat_m",
        "_grid",
        "_hard",
        "_hard_t",
        "_max_terrain_m",
        "_max_top_m",
    )

    def __init__(self, terrain: Terrain, obstacles: Sequence[Obstacle]) -> None:
        self._flat_m = terrain.height_m
        self._grid = terrain.grid
        if self._grid is None:
            self._max_terrain_m = terrain.height_m
        else:
            self._max_terrain_m = max(max(r) for r in self._grid.heights_m)
        prisms = [_Prism(o, self.terrain_height_m(*o.polygon_ne_m[0])) for o in obstacles]
        self._hard = tuple(p for p in prisms if p.obstacle.kind != "canopy")
        self._canopy = tuple(p for p in prisms if p.obstacle.kind == "canopy")
        # flat tuples for the ray loop (tuple unpacking beats five slot reads per prism)
        self._hard_t = tuple((p.top_m, p.nmin, p.nmax, p.emin, p.emax, p) for p in self._hard)
        self._canopy_t = tuple((p.top_m, p.nmin, p.nmax, p.emin, p.emax, p) for p in self._canopy)
        self._max_top_m = max([self._max_terrain_m] + [p.top_m for p in prisms])

    # terrain
    def terrain_height_m(self, n_m: float, e_m: float) -> float:
        """Ground height (up from home's ground level) at a point."""
        g = self._grid
        if g is None:
            return self._flat_m
        h = g.heights_m
        rows, cols = len(h), len(h[0])
        x = (e_m - g.origin_e_m) / g.spacing_m
        y = (n_m - g.origin_n_m) / g.spacing_m
        x = 0.0 if x < 0.0 else (cols - 1.0) if x > cols - 1.0 else x
        y = 0.0 if y < 0.0 else (rows - 1.0) if y > rows - 1.0 else y
        j = min(int(x), cols - 2) if cols > 1 else 0
        i = min(int(y), rows - 2) if rows > 1 else 0
        fx = x - j
        fy = y - i
        j1 = j + 1 if cols > 1 else j
        i1 = i + 1 if rows > 1 else i
        r0, r1 = h[i], h[i1]
        s = r0[j] + (r0[j1] - r0[j]) * fx
        t = r1[j] + (r1[j1] - r1[j]) * fx
        return s + (t - s) * fy

    def surface_height_m(self, n_m: float, e_m: float) -> float:
        """Top of whatever is under a point: terrain or the highest obstacle covering it."""
        top = self.terrain_height_m(n_m, e_m)
        for p in self._hard + self._canopy:
            if (
                p.top_m > top
                and p.nmin <= n_m <= p.nmax
                and p.emin <= e_m <= p.emax
                and point_in_polygon(n_m, e_m, p.poly)
            ):
                top = p.top_m
        return top

    # line of sight
    def sky_clear_from(self, p_ned: Vec3) -> bool:
        """True when no rising ray from ``p_ned`` can be blocked or attenuated (above every
        obstacle and the terrain, or nothing but flat ground): the sky view may skip the
        per-satellite ray tests, which equal LOS_CLEAR there."""
        if -p_ned[2] >= self._max_top_m:
            return True
        return not (self._hard_t or self._canopy_t) and self._grid is None

    def ray_obstruction(self, p_ned: Vec3, az_rad: float, el_rad: float) -> int:
        """LOS_CLEAR, LOS_ATTENUATED (canopy only) or LOS_BLOCKED for a ray from ``p_ned``
        toward azimuth ``az_rad`` (clockwise from north) and elevation ``el_rad``.

        A prism of top height H can only be met while the ray is below H, i.e. within the
        horizontal distance (H - up) / tan(el): that clipped segment is tested against the
        footprint's bounding box first and then against its edges."""
        if el_rad <= 0.0:
            return LOS_BLOCKED
        n0, e0, d0 = p_ned
        up0 = -d0
        if up0 >= self._max_top_m:
            return LOS_CLEAR  # above every obstacle and the terrain (a rising ray stays so)
        cot = 0.0 if el_rad >= 1.5707963 else math.cos(el_rad) / math.sin(el_rad)
        cn = math.cos(az_rad) * cot
        ce = math.sin(az_rad) * cot
        for top, nmin, nmax, emin, emax, p in self._hard_t:
            dh = top - up0
            if dh <= 0.0:
                continue
            n1 = n0 + cn * dh
            e1 = e0 + ce * dh
            if n0 < n1:
                if n1 < nmin or n0 > nmax:
                    continue
            elif n0 < nmin or n1 > nmax:
                continue
            if e0 < e1:
                if e1 < emin or e0 > emax:
                    continue
            elif e0 < emin or e1 > emax:
                continue
            if p.hit(n0, e0, n1, e1):
                return LOS_BLOCKED
        if (
            self._grid is not None
            and up0 < self._max_terrain_m
            and self._terrain_hit(n0, e0, up0, cn, ce)
        ):
            return LOS_BLOCKED
        for top, nmin, nmax, emin, emax, p in self._canopy_t:
            dh = top - up0
            if dh <= 0.0:
                continue
            n1 = n0 + cn * dh
            e1 = e0 + ce * dh
            if (
                (n1 if n1 > n0 else n0) >= nmin
                and (n0 if n1 > n0 else n1) <= nmax
                and (e1 if e1 > e0 else e0) >= emin
                and (e0 if e1 > e0 else e1) <= emax
                and p.hit(n0, e0, n1, e1)
            ):
                return LOS_ATTENUATED
        return LOS_CLEAR

    def line_of_sight_blocked(self, p_ned: Vec3, az_rad: float, el_rad: float) -> bool:
        """True if anything (building, ridge, canopy, terrain) is between the point and a
        satellite in direction (az, el)."""
        return self.ray_obstruction(p_ned, az_rad, el_rad) != LOS_CLEAR

    def _terrain_hit(self, n0: float, e0: float, up0: float, cn: float, ce: float) -> bool:
        """March the ray over the grid in half-spacing steps until it is above the highest
        node (cn, ce: horizontal metres per metre of climb)."""
        g = self._grid
        assert g is not None
        climb = self._max_terrain_m - up0
        horiz = math.hypot(cn, ce) * climb
        step = 0.5 * g.spacing_m
        k = 1
        while k * step <= horiz + step:
            f = min(1.0, k * step / horiz) if horiz > 0.0 else 1.0
            dh = f * climb
            if self.terrain_height_m(n0 + cn * dh, e0 + ce * dh) > up0 + dh:
                return True
            if f >= 1.0:
                break
            k += 1
        return False

    def multipath_exposure(self, p_ned: Vec3, decay_m: float) -> float:
        """0 in the open .. 1 against a wall: exp(-distance / decay) to the nearest building
        or ridge whose top is above the antenna (a reflector the antenna can see), canopy
        counting half (diffuse scattering)."""
        n, e, d = p_ned
        up = -d
        reach = 5.0 * decay_m
        best = 0.0
        for group, weight in ((self._hard, 1.0), (self._canopy, 0.5)):
            for p in group:
                if (
                    p.top_m <= up
                    or n < p.nmin - reach
                    or n > p.nmax + reach
                    or e < p.emin - reach
                    or e > p.emax + reach
                ):
                    continue
                bn = p.nmin - n if n < p.nmin else n - p.nmax if n > p.nmax else 0.0
                be = p.emin - e if e < p.emin else e - p.emax if e > p.emax else 0.0
                if weight * math.exp(-math.hypot(bn, be) / decay_m) <= best:
                    continue  # even the bounding box is farther than the best so far
                x = weight * math.exp(-distance_to_polygon_m(n, e, p.poly) / decay_m)
                if x > best:
                    best = x
        return best
