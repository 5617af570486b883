"""The world the vehicle flies in: a scenario file (TOML) and fast geometric queries on it.

A :class:`Scenario` is plain validated data: home, terrain, obstacles (buildings, tree
canopy, ridges as vertical prisms over polygons), no-fly zones, GPS-degraded areas, wind
and a seed. A :class:`World` wraps a scenario with precomputed bounding boxes so that the
GNSS receiver can ask, about ten times per satellite per fix, whether the line of sight
from the antenna toward a satellite is blocked. The file format is documented in
docs/gnss_model.md; a bad file raises :class:`ScenarioError` naming the field.

Frame: local NED metres about home (``n``, ``e``, ``d``; ``d`` = -height above home's
ground). Terrain and obstacle heights are metres *up* from home's ground level.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from autopilot.lib.geodesy import GeoOrigin

if TYPE_CHECKING:
    from sim.fire_scenario import FireSpec

Point = tuple[float, float]
"""(north, east) metres about home."""
Polygon = tuple[Point, ...]
Vec3 = tuple[float, float, float]

OBSTACLE_KINDS = ("building", "canopy", "ridge")
TURBULENCE_W20_M_S = {"none": 0.0, "light": 7.7, "moderate": 15.4, "severe": 23.1}
"""MIL-F-8785C low-altitude turbulence: wind speed at 20 ft, W20 = 15 / 30 / 45 kn."""

LOS_CLEAR = 0
LOS_ATTENUATED = 1
"""The ray passes only through tree canopy: the signal is weakened, not lost."""
LOS_BLOCKED = 2


class ScenarioError(ValueError):
    """A scenario file or value that is refused; the message names the field."""


# --- scenario data -------------------------------------------------------------------------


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
    polygon_ne_m: Polygon
    height_m: float
    """Above the terrain at the polygon's first vertex (the prism's base)."""


@dataclass(frozen=True, slots=True)
class NoFlyZone:
    """A polygon or a circle, from the ground to any height."""

    name: str
    polygon_ne_m: Polygon | None = None
    center_ne_m: Point | None = None
    radius_m: float = 0.0
    inclusion: bool = False
    """A ``[[geofences]]`` entry may be an inclusion fence (stay inside); no-fly zones never."""

    def contains(self, n_m: float, e_m: float) -> bool:
        if self.polygon_ne_m is not None:
            return point_in_polygon(n_m, e_m, self.polygon_ne_m)
        assert self.center_ne_m is not None
        dn = n_m - self.center_ne_m[0]
        de = e_m - self.center_ne_m[1]
        return dn * dn + de * de <= self.radius_m * self.radius_m


@dataclass(frozen=True, slots=True)
class DegradedArea:
    """Where GNSS is worse than the sky view alone explains (interference, spoofing tests)."""

    name: str
    polygon_ne_m: Polygon
    extra_error_m: float = 0.0
    """Added root-sum-square to the horizontal and vertical 1-sigma position error."""
    jamming: bool = False
    """All satellites lost, and the receiver reports that it is being jammed."""
    outage: bool = False
    """All satellites lost (no signal, e.g. under a bridge or in a tunnel)."""

    def contains(self, n_m: float, e_m: float) -> bool:
        return point_in_polygon(n_m, e_m, self.polygon_ne_m)


@dataclass(frozen=True, slots=True)
class Wind:
    """Wind parameters (the wind model itself lives elsewhere)."""

    speed_m_s: float = 0.0
    from_deg: float = 0.0
    """Meteorological direction the wind blows *from*, clockwise from north."""
    turbulence: str = "none"
    """MIL-F-8785C intensity: none, light, moderate, severe."""
    gust_m_s: float = 0.0
    """Peak of a discrete (1 - cos) gust."""
    gust_interval_s: float = 0.0
    """Mean time between gusts (0: no gusts)."""

    @property
    def velocity_ned_m_s(self) -> Vec3:
        """Air velocity the wind carries (it blows toward from_deg + 180)."""
        a = math.radians(self.from_deg)
        return (-self.speed_m_s * math.cos(a), -self.speed_m_s * math.sin(a), 0.0)

    @property
    def w20_m_s(self) -> float:
        return TURBULENCE_W20_M_S[self.turbulence]


@dataclass(frozen=True, slots=True)
class Scenario:
    name: str
    home: GeoOrigin
    terrain: Terrain
    obstacles: tuple[Obstacle, ...]
    no_fly_zones: tuple[NoFlyZone, ...]
    degraded_areas: tuple[DegradedArea, ...]
    wind: Wind
    seed: int
    fire: FireSpec | None = None
    geofences: tuple[NoFlyZone, ...] = ()
    """``[[geofences]]``: inclusion or exclusion fences enforced like an uploaded fence."""
    """The ``[fire]`` table (sim/fire_scenario.py), None when the scenario has no fire."""


# --- geometry helpers ----------------------------------------------------------------------


def point_in_polygon(n_m: float, e_m: float, poly: Polygon) -> bool:
    """Even-odd rule (a point on an edge may fall either way)."""
    inside = False
    pn, pe = poly[-1]
    for qn, qe in poly:
        if (qe > e_m) != (pe > e_m) and n_m < pn + (e_m - pe) * (qn - pn) / (qe - pe):
            inside = not inside
        pn, pe = qn, qe
    return inside


def _segments_cross(
    an: float, ae: float, bn: float, be: float, cn: float, ce: float, dn: float, de: float
) -> bool:
    """Do segments AB and CD intersect (touching counts)?"""
    d1 = (dn - cn) * (ae - ce) - (de - ce) * (an - cn)
    d2 = (dn - cn) * (be - ce) - (de - ce) * (bn - cn)
    if (d1 > 0.0 and d2 > 0.0) or (d1 < 0.0 and d2 < 0.0):
        return False
    d3 = (bn - an) * (ce - ae) - (be - ae) * (cn - an)
    d4 = (bn - an) * (de - ae) - (be - ae) * (dn - an)
    if (d3 > 0.0 and d4 > 0.0) or (d3 < 0.0 and d4 < 0.0):
        return False
    if d1 == 0.0 and d2 == 0.0:  # collinear: overlap of the projections
        return max(min(an, bn), min(cn, dn)) <= min(max(an, bn), max(cn, dn)) and max(
            min(ae, be), min(ce, de)
        ) <= min(max(ae, be), max(ce, de))
    return True


def _segment_meets_box(
    n0: float, e0: float, n1: float, e1: float, nmin: float, nmax: float, emin: float, emax: float
) -> bool:
    """Liang–Barsky: does segment (n0, e0)-(n1, e1) meet the box [nmin, nmax] x [emin, emax]?"""
    t0, t1 = 0.0, 1.0
    for d, lo, hi, x in ((n1 - n0, nmin, nmax, n0), (e1 - e0, emin, emax, e0)):
        if d == 0.0:
            if x < lo or x > hi:
                return False
            continue
        a = (lo - x) / d
        b = (hi - x) / d
        if a > b:
            a, b = b, a
        if a > t0:
            t0 = a
        if b < t1:
            t1 = b
        if t0 > t1:
            return False
    return True


def distance_to_polygon_m(n_m: float, e_m: float, poly: Polygon) -> float:
    """Horizontal distance to the polygon (0 inside)."""
    if point_in_polygon(n_m, e_m, poly):
        return 0.0
    best = math.inf
    pn, pe = poly[-1]
    for qn, qe in poly:
        dn, de = qn - pn, qe - pe
        ll = dn * dn + de * de
        t = ((n_m - pn) * dn + (e_m - pe) * de) / ll if ll > 0.0 else 0.0
        t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
        x, y = pn + t * dn - n_m, pe + t * de - e_m
        d2 = x * x + y * y
        if d2 < best:
            best = d2
        pn, pe = qn, qe
    return math.sqrt(best)


def _polygon_area_m2(poly: Polygon) -> float:
    s = 0.0
    pn, pe = poly[-1]
    for qn, qe in poly:
        s += pn * qe - qn * pe
        pn, pe = qn, qe
    return 0.5 * abs(s)


def _is_simple(poly: Polygon) -> bool:
    """No two non-adjacent edges intersect (O(n^2), load time only)."""
    m = len(poly)
    edges = [(poly[i], poly[(i + 1) % m]) for i in range(m)]
    for i in range(m):
        for j in range(i + 1, m):
            if j == i + 1 or (i == 0 and j == m - 1):
                continue
            (a, b), (c, d) = edges[i], edges[j]
            if _segments_cross(a[0], a[1], b[0], b[1], c[0], c[1], d[0], d[1]):
                return False
    return True


# --- the world: fast queries ---------------------------------------------------------------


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
        if not _segment_meets_box(n0, e0, n1, e1, self.nmin, self.nmax, self.emin, self.emax):
            return False
        if self.is_box:
            return True
        if point_in_polygon(n0, e0, self.poly):
            return True
        for an, ae, bn, be in self.edges:  # noqa: SIM110 (a loop beats any() + generator)
            if _segments_cross(n0, e0, n1, e1, an, ae, bn, be):
                return True
        return False


class World:
    """A scenario with the geometric queries the GNSS receiver and the map need."""

    __slots__ = (
        "_canopy",
        "_canopy_t",
        "_grid",
        "_hard",
        "_hard_t",
        "_max_terrain_m",
        "_max_top_m",
        "origin",
        "scenario",
    )

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.origin = scenario.home
        self._grid = scenario.terrain.grid
        if self._grid is None:
            self._max_terrain_m = scenario.terrain.height_m
        else:
            self._max_terrain_m = max(max(r) for r in self._grid.heights_m)
        prisms = [_Prism(o, self.terrain_height_m(*o.polygon_ne_m[0])) for o in scenario.obstacles]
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
            return self.scenario.terrain.height_m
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

    # areas
    def degraded_area_at(self, n_m: float, e_m: float) -> DegradedArea | None:
        """The first GPS-degraded area containing the point, if any."""
        for a in self.scenario.degraded_areas:
            if a.contains(n_m, e_m):
                return a
        return None

    def no_fly_zone_at(self, n_m: float, e_m: float) -> NoFlyZone | None:
        for z in self.scenario.no_fly_zones:
            if z.contains(n_m, e_m):
                return z
        return None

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


# --- loading and validation ----------------------------------------------------------------


class _Fields:
    """Reads one TOML table, naming every field by its path in errors, refusing unknown keys."""

    def __init__(self, data: object, path: str) -> None:
        if not isinstance(data, dict):
            raise ScenarioError(f"{path}: must be a table")
        self.data: dict[str, Any] = data
        self.path = path
        self.used: set[str] = set()

    def name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def get(self, key: str) -> Any:
        self.used.add(key)
        return self.data.get(key)

    def has(self, key: str) -> bool:
        return key in self.data

    def number(self, key: str, default: float | None = None) -> float:
        v = self.get(key)
        if v is None:
            if default is None:
                raise ScenarioError(f"{self.name(key)}: missing")
            return default
        return _as_number(self.name(key), v)

    def positive(self, key: str, default: float | None = None) -> float:
        v = self.number(key, default)
        if not v > 0.0:
            raise ScenarioError(f"{self.name(key)}: must be > 0")
        return v

    def non_negative(self, key: str, default: float | None = None) -> float:
        v = self.number(key, default)
        if not v >= 0.0:
            raise ScenarioError(f"{self.name(key)}: must be >= 0")
        return v

    def boolean(self, key: str, default: bool) -> bool:
        v = self.get(key)
        if v is None:
            return default
        if not isinstance(v, bool):
            raise ScenarioError(f"{self.name(key)}: expected true or false, got {v!r}")
        return v

    def string(self, key: str, default: str) -> str:
        v = self.get(key)
        if v is None:
            return default
        if not isinstance(v, str):
            raise ScenarioError(f"{self.name(key)}: expected a string, got {v!r}")
        return v

    def table_list(self, key: str) -> list[_Fields]:
        v = self.get(key)
        if v is None:
            return []
        if not isinstance(v, list):
            raise ScenarioError(f"{self.name(key)}: must be an array of tables ([[{key}]])")
        return [_Fields(x, f"{self.name(key)}[{i}]") for i, x in enumerate(v)]

    def done(self) -> None:
        for k in self.data:
            if k not in self.used:
                raise ScenarioError(f"{self.name(k)}: unknown field")


def _as_number(name: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ScenarioError(f"{name}: expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ScenarioError(f"{name}: must be finite")
    return f


def _pair(name: str, v: object) -> Point:
    if not isinstance(v, list) or len(v) != 2:
        raise ScenarioError(f"{name}: expected a pair [a, b], got {v!r}")
    return _as_number(f"{name}[0]", v[0]), _as_number(f"{name}[1]", v[1])


def _polygon(t: _Fields, home: GeoOrigin, required: bool = True) -> Polygon | None:
    """``polygon_ne_m`` (local metres) or ``polygon_latlon_deg`` (converted about home)."""
    has_ne, has_ll = t.has("polygon_ne_m"), t.has("polygon_latlon_deg")
    if has_ne and has_ll:
        raise ScenarioError(f"{t.path}: give polygon_ne_m or polygon_latlon_deg, not both")
    if not (has_ne or has_ll):
        if required:
            raise ScenarioError(f"{t.name('polygon_ne_m')}: missing (or polygon_latlon_deg)")
        return None
    key = "polygon_ne_m" if has_ne else "polygon_latlon_deg"
    raw = t.get(key)
    if not isinstance(raw, list) or len(raw) < 3:
        raise ScenarioError(f"{t.name(key)}: needs at least 3 vertices")
    pts = [_pair(f"{t.name(key)}[{i}]", v) for i, v in enumerate(raw)]
    if has_ll:
        for i, (lat, lon) in enumerate(pts):
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                raise ScenarioError(f"{t.name(key)}[{i}]: not a latitude/longitude")
        pts = [home.to_ned(lat, lon, home.alt_m)[:2] for lat, lon in pts]
    if len(pts) > 3 and pts[0] == pts[-1]:
        pts = pts[:-1]  # a closed ring: drop the repeated vertex
    poly = tuple(pts)
    if not _is_simple(poly):
        raise ScenarioError(f"{t.name(key)}: edges cross each other")
    if _polygon_area_m2(poly) < 1e-6:
        raise ScenarioError(f"{t.name(key)}: has no area")
    return poly


def _home(t: _Fields) -> GeoOrigin:
    lat = t.number("lat_deg")
    lon = t.number("lon_deg")
    alt = t.number("alt_m")
    if not -90.0 < lat < 90.0:
        raise ScenarioError(f"{t.name('lat_deg')}: must be in (-90, 90)")
    if not -180.0 <= lon <= 180.0:
        raise ScenarioError(f"{t.name('lon_deg')}: must be in [-180, 180]")
    t.done()
    return GeoOrigin(lat, lon, alt)


def _terrain(t: _Fields) -> Terrain:
    kind = t.string("kind", "flat")
    if kind == "flat":
        h = t.number("height_m", 0.0)
        t.done()
        return Terrain(height_m=h)
    if kind != "grid":
        raise ScenarioError(f"{t.name('kind')}: must be 'flat' or 'grid', got {kind!r}")
    on, oe = _pair(t.name("origin_ne_m"), t.get("origin_ne_m"))
    spacing = t.positive("spacing_m")
    raw = t.get("heights_m")
    hname = t.name("heights_m")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(f"{hname}: expected rows of heights (south to north)")
    rows: list[tuple[float, ...]] = []
    for i, row in enumerate(raw):
        if not isinstance(row, list) or not row:
            raise ScenarioError(f"{hname}[{i}]: expected a row of heights")
        rows.append(tuple(_as_number(f"{hname}[{i}][{j}]", v) for j, v in enumerate(row)))
        if len(rows[-1]) != len(rows[0]):
            raise ScenarioError(f"{hname}[{i}]: has {len(row)} heights, row 0 has {len(raw[0])}")
    t.done()
    return Terrain(grid=TerrainGrid(on, oe, spacing, tuple(rows)))


def _obstacle(t: _Fields, home: GeoOrigin, index: int) -> Obstacle:
    kind = t.string("kind", "building")
    if kind not in OBSTACLE_KINDS:
        raise ScenarioError(f"{t.name('kind')}: must be one of {', '.join(OBSTACLE_KINDS)}")
    name = t.string("name", f"{kind} {index}")
    height = t.positive("height_m")
    poly = _polygon(t, home)
    assert poly is not None
    t.done()
    return Obstacle(name, kind, poly, height)


def _no_fly_zone(t: _Fields, home: GeoOrigin, index: int, fence: bool = False) -> NoFlyZone:
    name = t.string("name", f"{'geofence' if fence else 'no-fly zone'} {index}")
    inclusion = t.boolean("inclusion", False) if fence else False
    poly = _polygon(t, home, required=False)
    if poly is not None:
        if t.has("center_ne_m") or t.has("radius_m"):
            raise ScenarioError(f"{t.path}: give a polygon or a circle, not both")
        t.done()
        return NoFlyZone(name, polygon_ne_m=poly, inclusion=inclusion)
    if not t.has("center_ne_m"):
        raise ScenarioError(f"{t.path}: needs polygon_ne_m, polygon_latlon_deg or center_ne_m")
    center = _pair(t.name("center_ne_m"), t.get("center_ne_m"))
    radius = t.positive("radius_m")
    t.done()
    return NoFlyZone(name, center_ne_m=center, radius_m=radius, inclusion=inclusion)


def _degraded(t: _Fields, home: GeoOrigin, index: int) -> DegradedArea:
    name = t.string("name", f"degraded area {index}")
    poly = _polygon(t, home)
    assert poly is not None
    extra = t.non_negative("extra_error_m", 0.0)
    jam = t.boolean("jamming", False)
    outage = t.boolean("outage", False)
    t.done()
    return DegradedArea(name, poly, extra, jam, outage)


def _wind(t: _Fields) -> Wind:
    speed = t.non_negative("speed_m_s", 0.0)
    from_deg = t.number("from_deg", 0.0)
    if not 0.0 <= from_deg < 360.0:
        raise ScenarioError(f"{t.name('from_deg')}: must be in [0, 360)")
    turb = t.string("turbulence", "none")
    if turb not in TURBULENCE_W20_M_S:
        raise ScenarioError(
            f"{t.name('turbulence')}: must be one of {', '.join(TURBULENCE_W20_M_S)}"
        )
    gust = t.non_negative("gust_m_s", 0.0)
    interval = t.non_negative("gust_interval_s", 0.0)
    t.done()
    return Wind(speed, from_deg, turb, gust, interval)


def scenario_from_mapping(data: dict[str, Any]) -> Scenario:
    """Validate a mapping as read from TOML (see docs/gnss_model.md for the fields)."""
    top = _Fields(data, "")
    name = top.string("name", "unnamed")
    seed_v = top.get("seed")
    if seed_v is None:
        seed = 0
    elif isinstance(seed_v, bool) or not isinstance(seed_v, int) or seed_v < 0:
        raise ScenarioError(f"seed: must be an integer >= 0, got {seed_v!r}")
    else:
        seed = seed_v
    if not top.has("home"):
        raise ScenarioError("home: missing")
    home = _home(_Fields(top.get("home"), "home"))
    terrain = _terrain(_Fields(top.get("terrain") or {}, "terrain"))
    obstacles = tuple(_obstacle(t, home, i) for i, t in enumerate(top.table_list("obstacles")))
    nfz = tuple(_no_fly_zone(t, home, i) for i, t in enumerate(top.table_list("no_fly_zones")))
    fences = tuple(
        _no_fly_zone(t, home, i, fence=True) for i, t in enumerate(top.table_list("geofences"))
    )
    deg = tuple(_degraded(t, home, i) for i, t in enumerate(top.table_list("gps_degraded")))
    wind = _wind(_Fields(top.get("wind") or {}, "wind"))
    fire = None
    if top.has("fire"):
        from sim.fire_scenario import fire_spec_from_table  # imports this module: load late

        fire = fire_spec_from_table(_Fields(top.get("fire"), "fire"), home)
    top.done()
    return Scenario(name, home, terrain, obstacles, nfz, deg, wind, seed, fire, fences)


def _parse(text: str, where: str) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"scenario file {where}: {e}") from None
    return scenario_from_mapping(data)


def load_scenario(path: Path | str) -> Scenario:
    """Read and validate a scenario TOML file; any problem raises :class:`ScenarioError`."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError(f"scenario file {path}: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"scenario file {path}: not UTF-8 text ({e.reason})") from None
    return _parse(text, str(path))


def default_scenario() -> Scenario:
    """The scenario shipped with the package (sim/scenarios/default.toml)."""
    text = resources.files("sim.scenarios").joinpath("default.toml").read_text(encoding="utf-8")
    return _parse(text, "sim/scenarios/default.toml")


def map_grid(extent_m: float, step_m: float) -> Sequence[float]:
    """Cell-centre coordinates -extent .. +extent (inclusive when it falls on a step)."""
    if not (extent_m > 0.0 and step_m > 0.0):
        raise ValueError("map_grid: extent_m and step_m must be > 0")
    k = math.floor(extent_m / step_m + 1e-9)
    return [i * step_m for i in range(-k, k + 1)]
