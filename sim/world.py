"""The world the vehicle flies in: a scenario file (TOML) and fast geometric queries on it.

A :class:`Scenario` is plain validated data: home, terrain, obstacles (buildings, tree
canopy, ridges as vertical prisms over polygons), no-fly zones, GPS-degraded areas, wind
and a seed. A :class:`World` wraps a scenario with precomputed bounding boxes so that the
GNSS receiver can ask, about ten times per satellite per fix, whether the line of sight
from the antenna toward a satellite is blocked. The file format is documented in
docs/gnss_model.md; a bad file raises :class:`ScenarioError` naming the field.

The geometry itself (polygons, prisms, the ray test) is pure and lives in
:mod:`autopilot.lib.polygon` and :mod:`autopilot.lib.obstacle_field`, so that the flight
stack's a-priori map predicts the same sky as the simulated receiver sees; the names are
re-exported here for the simulator's users.

Frame: local NED metres about home (``n``, ``e``, ``d``; ``d`` = -height above home's
ground). Terrain and obstacle heights are metres *up* from home's ground level.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from autopilot.lib.geodesy import GeoOrigin
from autopilot.lib.gnss_geometry import map_grid
from autopilot.lib.obstacle_field import (
    LOS_ATTENUATED,
    LOS_BLOCKED,
    LOS_CLEAR,
    OBSTACLE_KINDS,
    DegradedArea,
    Obstacle,
    ObstacleField,
    Terrain,
    TerrainGrid,
)
from autopilot.lib.polygon import distance_to_polygon_m, point_in_polygon, segments_cross

if TYPE_CHECKING:
    from sim.fire_scenario import FireSpec

__all__ = [
    "GNSS_SYSTEMS",
    "LOS_ATTENUATED",
    "LOS_BLOCKED",
    "LOS_CLEAR",
    "OBSTACLE_KINDS",
    "DegradedArea",
    "NoFlyZone",
    "Obstacle",
    "Scenario",
    "ScenarioError",
    "Terrain",
    "TerrainGrid",
    "Wind",
    "World",
    "default_scenario",
    "distance_to_polygon_m",
    "load_scenario",
    "map_grid",
    "point_in_polygon",
    "resolve_scenario",
    "scenario_from_mapping",
    "shipped_scenario_names",
]

Point = tuple[float, float]
"""(north, east) metres about home."""
Polygon = tuple[Point, ...]
Vec3 = tuple[float, float, float]

GNSS_SYSTEMS = ("gps", "galileo", "glonass", "beidou")
"""Constellations a scenario's ``[gnss] constellations`` may list; the default is all four,
a modern multi-constellation receiver (u-blox M9/F9). ``["gps"]`` is the GPS-only receiver."""
DEFAULT_SCENARIO: Final = "open_field"
"""The shipped scenario flown without ``--scenario``: open sky, as PX4 SITL's empty world."""

TURBULENCE_W20_M_S = {"none": 0.0, "light": 7.7, "moderate": 15.4, "severe": 23.1}
"""MIL-F-8785C low-altitude turbulence: wind speed at 20 ft, W20 = 15 / 30 / 45 kn."""


class ScenarioError(ValueError):
    """A scenario file or value that is refused; the message names the field."""


# --- scenario data -------------------------------------------------------------------------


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
    """The ``[fire]`` table (sim/fire_scenario.py), None when the scenario has no fire."""
    geofences: tuple[NoFlyZone, ...] = ()
    """``[[geofences]]``: inclusion or exclusion fences enforced like an uploaded fence."""
    gnss_constellations: tuple[str, ...] = GNSS_SYSTEMS
    """``[gnss] constellations``: the systems the receiver tracks (names of GNSS_SYSTEMS)."""


# --- geometry helpers (load-time validation) -------------------------------------------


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
            if segments_cross(a[0], a[1], b[0], b[1], c[0], c[1], d[0], d[1]):
                return False
    return True


# --- the world: fast queries ---------------------------------------------------------------


class World(ObstacleField):
    """A scenario with the geometric queries the GNSS receiver and the map need (the ray
    test and terrain come from :class:`ObstacleField`, inherited so they cost no extra call)."""

    __slots__ = ("origin", "scenario")

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario.terrain, scenario.obstacles)
        self.scenario = scenario
        self.origin = scenario.home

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


def _gnss(t: _Fields) -> tuple[str, ...]:
    raw = t.get("constellations")
    if raw is None:
        t.done()
        return GNSS_SYSTEMS
    key = t.name("constellations")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(f"{key}: expected a non-empty list of {', '.join(GNSS_SYSTEMS)}")
    for v in raw:
        if v not in GNSS_SYSTEMS:
            raise ScenarioError(f"{key}: {v!r} is not one of {', '.join(GNSS_SYSTEMS)}")
    if len(set(raw)) != len(raw):
        raise ScenarioError(f"{key}: lists a constellation twice")
    t.done()
    return tuple(sorted(raw, key=GNSS_SYSTEMS.index))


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
    gnss = _gnss(_Fields(top.get("gnss") or {}, "gnss"))
    fire = None
    if top.has("fire"):
        from sim.fire_scenario import fire_spec_from_table  # imports this module: load late

        fire = fire_spec_from_table(_Fields(top.get("fire"), "fire"), home)
    top.done()
    return Scenario(name, home, terrain, obstacles, nfz, deg, wind, seed, fire, fences, gnss)


def _parse(text: str, where: str) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"scenario file {where}: {e}") from None
    try:
        return scenario_from_mapping(data)
    except ScenarioError as e:  # a field's error names the file too
        raise ScenarioError(f"scenario file {where}: {e}") from None


def shipped_scenario_names() -> tuple[str, ...]:
    """Names of the scenarios shipped in sim/scenarios (file stems), sorted."""
    files = resources.files("sim.scenarios").iterdir()
    return tuple(sorted(f.name[:-5] for f in files if f.name.endswith(".toml")))


def resolve_scenario(spec: Path | str) -> Path:
    """The file a ``--scenario`` value means: an existing file, else a shipped scenario's
    name (``urban``, ``fire_survey``, ...). A bare word that is neither raises
    :class:`ScenarioError` listing the shipped names; a path (with a directory or a
    suffix) is returned as given, so that reading it reports what is wrong with it."""
    p = Path(spec)
    if p.is_file():
        return p
    text = str(spec)
    names = shipped_scenario_names()
    if text in names:
        return Path(str(resources.files("sim.scenarios").joinpath(f"{text}.toml")))
    if p.suffix or len(p.parts) > 1 or "/" in text or "\\" in text:
        return p
    raise ScenarioError(
        f"no scenario file or shipped scenario named {text!r} (shipped: {', '.join(names)})"
    )


def load_scenario(path: Path | str) -> Scenario:
    """Read and validate a scenario TOML file, or a shipped scenario given by name (see
    :func:`resolve_scenario`); any problem raises :class:`ScenarioError`."""
    path = resolve_scenario(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError(f"scenario file {path}: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"scenario file {path}: not UTF-8 text ({e.reason})") from None
    return _parse(text, str(path))


def default_scenario() -> Scenario:
    """The scenario flown without ``--scenario``: the shipped open field (DEFAULT_SCENARIO)."""
    return load_scenario(DEFAULT_SCENARIO)
