"""The ``[fire]`` table of a scenario file: the fire grid, fuel areas and ignitions.

Plain validated data, read the same way as the rest of the scenario (every error names
the field by its path, unknown keys are refused); the spread model itself is sim/fire.py.
Field reference: docs/fire_model.md.

    [fire]
    cell_m = 5.0                                   # side of a square cell
    extent_ne_m = [[-50.0, -450.0], [850.0, 450.0]] # south-west and north-east corners
    default_fuel = "tall_grass"                    # fuel outside every polygon ("none")
    canopy_fuel = "forest"                         # fuel under 'canopy' obstacles ("none")
    dead_fuel_moisture = 0.06                      # fine dead fuel moisture, fraction
    fuel_variation = 0.1                           # relative 1-sigma of a cell's fuel load
    residence_time_s = 120.0                       # how long a reached cell stays hot
    ambient_temperature_k = 300.0
    [[fire.fuels]]                                 # later areas override earlier ones
    name = "road"
    model = "none"                                 # a fuel model name or "none"
    polygon_ne_m = [[...], ...]                    # or polygon_latlon_deg
    [[fire.ignitions]]
    ne_m = [250.0, -200.0]
    time_s = 0.0
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.lib.geodesy import GeoOrigin
from sim.fire_behaviour import FUEL_MODELS, NON_FUEL
from sim.world import Point, Polygon, ScenarioError, _Fields, _pair, _polygon

MAX_CELLS = 250_000
"""Refuse grids larger than this (a 2.5 km square at 5 m): the precompute's graph has
80 edges per cell."""
MAX_FUEL_VARIATION = 0.5

FUEL_NAMES = (*FUEL_MODELS, NON_FUEL)


@dataclass(frozen=True, slots=True)
class FuelArea:
    """A polygon of one fuel model ("none": roads, water, bare ground: no spread)."""

    name: str
    model: str
    polygon_ne_m: Polygon


@dataclass(frozen=True, slots=True)
class Ignition:
    name: str
    ne_m: Point
    time_s: float


@dataclass(frozen=True, slots=True)
class FireSpec:
    """Everything the fire model needs beyond the scenario's wind, terrain and obstacles."""

    south_west_ne_m: Point
    """South-west corner of the grid (of cell (0, 0)); row index = north, column = east."""
    north_east_ne_m: Point
    cell_m: float = 5.0
    fuels: tuple[FuelArea, ...] = ()
    ignitions: tuple[Ignition, ...] = ()
    default_fuel: str = NON_FUEL
    canopy_fuel: str = "forest"
    """Fuel under the scenario's 'canopy' obstacles (buildings are always non-fuel)."""
    dead_fuel_moisture: float = 0.06
    fuel_variation: float = 0.0
    residence_time_s: float = 120.0
    """Time a cell counts as burning after the front reaches it (flaming + smouldering)."""
    ambient_temperature_k: float = 300.0

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns) of the grid: the extent rounded up to whole cells."""
        return _cells(self.north_east_ne_m[0] - self.south_west_ne_m[0], self.cell_m), _cells(
            self.north_east_ne_m[1] - self.south_west_ne_m[1], self.cell_m
        )


def _cells(length_m: float, cell_m: float) -> int:
    n = length_m / cell_m
    k = int(n)
    return k if n - k < 1e-9 else k + 1


def _fuel_name(t: _Fields, key: str, default: str) -> str:
    v = t.string(key, default)
    if v not in FUEL_NAMES:
        raise ScenarioError(f"{t.name(key)}: must be one of {', '.join(FUEL_NAMES)}, got {v!r}")
    return v


def _fuel_area(t: _Fields, home: GeoOrigin, index: int) -> FuelArea:
    name = t.string("name", f"fuel area {index}")
    if not t.has("model"):
        raise ScenarioError(f"{t.name('model')}: missing")
    model = _fuel_name(t, "model", NON_FUEL)
    poly = _polygon(t, home)
    assert poly is not None
    t.done()
    return FuelArea(name, model, poly)


def _ignition(t: _Fields, index: int, sw: Point, ne: Point) -> Ignition:
    name = t.string("name", f"ignition {index}")
    if not t.has("ne_m"):
        raise ScenarioError(f"{t.name('ne_m')}: missing")
    p = _pair(t.name("ne_m"), t.get("ne_m"))
    if not (sw[0] <= p[0] < ne[0] and sw[1] <= p[1] < ne[1]):
        raise ScenarioError(f"{t.name('ne_m')}: {list(p)} is outside fire.extent_ne_m")
    time_s = t.non_negative("time_s", 0.0)
    t.done()
    return Ignition(name, p, time_s)


def fire_spec_from_table(t: _Fields, home: GeoOrigin) -> FireSpec:
    """Validate the ``[fire]`` table (``t`` reads it, naming fields ``fire.…``)."""
    cell = t.positive("cell_m", 5.0)
    ext = t.get("extent_ne_m")
    ename = t.name("extent_ne_m")
    if ext is None:
        raise ScenarioError(f"{ename}: missing (south-west and north-east corners)")
    if not isinstance(ext, list) or len(ext) != 2:
        raise ScenarioError(f"{ename}: expected [[south_m, west_m], [north_m, east_m]]")
    sw = _pair(f"{ename}[0]", ext[0])
    ne = _pair(f"{ename}[1]", ext[1])
    if not (ne[0] > sw[0] and ne[1] > sw[1]):
        raise ScenarioError(f"{ename}: the north-east corner must be north and east of the other")
    if not (cell <= ne[0] - sw[0] and cell <= ne[1] - sw[1]):
        raise ScenarioError(f"{t.name('cell_m')}: larger than the extent")
    rows, cols = _cells(ne[0] - sw[0], cell), _cells(ne[1] - sw[1], cell)
    if rows * cols > MAX_CELLS:
        raise ScenarioError(
            f"{t.name('cell_m')}: {rows} x {cols} cells is more than {MAX_CELLS}; use larger cells"
        )
    default_fuel = _fuel_name(t, "default_fuel", NON_FUEL)
    canopy_fuel = _fuel_name(t, "canopy_fuel", "forest")
    moisture = t.non_negative("dead_fuel_moisture", 0.06)
    if moisture > 1.0:
        raise ScenarioError(f"{t.name('dead_fuel_moisture')}: a fraction, must be <= 1")
    variation = t.non_negative("fuel_variation", 0.0)
    if variation > MAX_FUEL_VARIATION:
        raise ScenarioError(f"{t.name('fuel_variation')}: must be <= {MAX_FUEL_VARIATION}")
    residence = t.positive("residence_time_s", 120.0)
    ambient = t.positive("ambient_temperature_k", 300.0)
    fuels = tuple(_fuel_area(f, home, i) for i, f in enumerate(t.table_list("fuels")))
    igns = tuple(_ignition(f, i, sw, ne) for i, f in enumerate(t.table_list("ignitions")))
    t.done()
    return FireSpec(
        south_west_ne_m=sw,
        north_east_ne_m=ne,
        cell_m=cell,
        fuels=fuels,
        ignitions=igns,
        default_fuel=default_fuel,
        canopy_fuel=canopy_fuel,
        dead_fuel_moisture=moisture,
        fuel_variation=variation,
        residence_time_s=residence,
        ambient_temperature_k=ambient,
    )
