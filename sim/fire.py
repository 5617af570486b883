"""A burning world: surface-fire spread on a grid, as arrival times computed once.

Physics (docs/fire_model.md has the equations and sources):

* head rate of spread from Rothermel (1972) for the cell's fuel model (Anderson 1982's
  fire behaviour fuel models, reduced to their fine dead fuel and calibrated to Anderson's
  tabulated rate), with the wind factor phi_w at midflame height (scenario wind times the
  fuel's wind adjustment factor) and the slope factor phi_s, combined as vectors;
* the fire grows as an ellipse (Anderson 1983 length-to-breadth ratio from the effective
  midflame wind speed) with the ignition at the rear focus: the rate in a direction at
  angle a from the head is R(a) = R_head (1 - e) / (1 - e cos a);
* arrival time = minimum travel time over the cells (Dijkstra on an 80-move stencil,
  scipy.sparse.csgraph), so wind being constant in a scenario the whole fire is known
  after one precompute and any state(t) is a lookup: a cell burns from its arrival time
  for ``residence_time_s`` and is burned out after;
* Byram (1959) fireline intensity I = H w R per cell from the rate the front came in at,
  and an apparent brightness temperature for the thermal camera.

Grid: row index = north, column = east; cell (0, 0) has its south-west corner at
``origin_ne_m``. Non-fuel cells (buildings, roads, water, the take-off pad) never burn and
the stencil never jumps over one.

This module is the grid and its queries; the per-fuel physics is sim/fire_behaviour.py, the
stencil and the Dijkstra arrival times sim/fire_spread.py, fire.npz sim/fire_frames.py.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import shapely
from contourpy import FillType, LineType, contour_generator
from numpy.typing import NDArray
from shapely.geometry import MultiPolygon, Polygon

from sim.fire_behaviour import (
    BYRAM_HEAT_KJ_KG,
    CALIBRATION,
    FT_MIN_M_S,
    FUEL_MODELS,
    MPH_M_S,
    NON_FUEL,
    T_AC_LB_FT2,
    FuelModel,
    SpreadRates,
    byram_flame_length_m,
    eccentricity,
    ellipse_rates,
    length_to_breadth,
    nominal_rates,
    rothermel,
)
from sim.fire_frames import FireFrames, load_fire_npz, save_fire_npz
from sim.fire_spread import STENCIL_RADIUS, arrival_times, cached_stencil, stencil
from sim.world import Scenario, ScenarioError, World

if TYPE_CHECKING:
    from sim.fire_scenario import FireSpec

__all__ = [
    "BURNED",
    "BURNING",
    "CALIBRATION",
    "FLAME_MAX_K",
    "FLAME_MIN_K",
    "FLAME_REF_KW_M",
    "FUEL_MODELS",
    "NON_FUEL",
    "NON_FUEL_STATE",
    "SMOULDER_K",
    "STENCIL_RADIUS",
    "UNBURNED",
    "FireFrames",
    "FireModel",
    "FuelModel",
    "SpreadRates",
    "byram_flame_length_m",
    "eccentricity",
    "length_to_breadth",
    "load_fire_npz",
    "nominal_rates",
    "rothermel",
    "save_fire_npz",
    "stencil",
]
"""The fire's public names; the fuel physics (sim/fire_behaviour.py), the spread
(sim/fire_spread.py) and fire.npz (sim/fire_frames.py) are re-exported from here."""

NON_FUEL_STATE = 0
UNBURNED = 1
BURNING = 2
BURNED = 3

FLAME_MIN_K = 600.0
FLAME_MAX_K = 1000.0
FLAME_REF_KW_M = 1000.0
"""Apparent temperature of a flaming cell: 600 K + 400 K (1 - exp(-I / 1000 kW/m))."""
SMOULDER_K = 500.0
"""Apparent temperature of a cell after its flames, until the residence time ends."""


def _rows(a: NDArray[np.float64]) -> list[list[float]]:
    return cast("list[list[float]]", a.tolist())


class FireModel:
    """The fire of one scenario, computed once; every query is a lookup.

    ``rng`` varies each cell's fuel load (``spec.fuel_variation``); by default it is
    seeded from the scenario's seed so that a scenario always burns the same way."""

    def __init__(
        self,
        spec: FireSpec,
        scenario: Scenario,
        rng: np.random.Generator | None = None,
        stencil_radius: int = STENCIL_RADIUS,
    ) -> None:
        self.spec = spec
        self._stencil = cached_stencil(stencil_radius)
        self.cell_m = spec.cell_m
        self.origin_ne_m = (float(spec.south_west_ne_m[0]), float(spec.south_west_ne_m[1]))
        self.n_rows, self.n_cols = spec.shape
        if rng is None:
            rng = np.random.default_rng([scenario.seed, 0xF12E])
        c = self.cell_m
        self.north_m = self.origin_ne_m[0] + (np.arange(self.n_rows) + 0.5) * c
        """Cell-centre north coordinates, by row."""
        self.east_m = self.origin_ne_m[1] + (np.arange(self.n_cols) + 0.5) * c
        n_grid, e_grid = np.meshgrid(self.north_m, self.east_m, indexing="ij")

        names = list(FUEL_MODELS)
        fuel = self._rasterise_fuel(spec, scenario, n_grid, e_grid, names)
        self.fuel_index = fuel
        """Index into ``FUEL_MODELS`` (in its order) per cell, -1 for non-fuel."""

        factor = np.ones(fuel.shape)
        if spec.fuel_variation > 0.0:
            s = spec.fuel_variation
            factor = np.exp(s * rng.standard_normal(fuel.shape) - 0.5 * s * s)
        tan2, upslope = self._slope(scenario, n_grid, e_grid)

        shape = fuel.shape
        r0 = np.zeros(shape)
        head = np.zeros(shape)
        ecc = np.zeros(shape)
        bearing = np.zeros(shape)
        load_kg_m2 = np.zeros(shape)
        self._flame_s = np.zeros(shape)
        w = scenario.wind
        toward = math.radians(w.from_deg) + math.pi
        for k, name in enumerate(names):
            sel = fuel == k
            if not sel.any():
                continue
            m = FUEL_MODELS[name]
            load = m.load_t_ac * factor[sel]
            r = rothermel(m, load * T_AC_LB_FT2, spec.dead_fuel_moisture)
            u_ft_min = w.speed_m_s * m.wind_adjustment / FT_MIN_M_S
            phi_w = r.wind_coef * u_ft_min**r.wind_exp
            phi_s = r.slope_coef * tan2[sel]
            vn = phi_w * math.cos(toward) + phi_s * np.cos(upslope[sel])
            ve = phi_w * math.sin(toward) + phi_s * np.sin(upslope[sel])
            phi = np.hypot(vn, ve)
            u_eff_ft_min = (phi / r.wind_coef) ** (1.0 / r.wind_exp)
            lb = length_to_breadth(u_eff_ft_min * FT_MIN_M_S / MPH_M_S)
            base = r.no_wind_ft_min * FT_MIN_M_S * CALIBRATION[name]
            r0[sel] = base
            head[sel] = base * (1.0 + phi)
            ecc[sel] = eccentricity(lb)
            bearing[sel] = np.where(phi > 0.0, np.arctan2(ve, vn), 0.0)
            load_kg_m2[sel] = m.load_kg_m2 * factor[sel]
            self._flame_s[sel] = m.flame_residence_s
        self.burnable = (fuel >= 0) & (head > 0.0)
        """Fuel that can carry fire (dead fuel moisture below extinction)."""
        self.head_rate_grid_m_s = head
        self._ecc = ecc
        self._bearing = bearing

        arrival, ray_rate = arrival_times(
            self._stencil,
            self.cell_m,
            self.burnable,
            r0,
            head,
            ecc,
            bearing,
            self._ignition_cells(spec),
        )
        self.arrival_s = arrival
        """Time the front reaches each cell centre (inf: never)."""
        self.intensity_grid_kw_m = BYRAM_HEAT_KJ_KG * load_kg_m2 * ray_rate
        """Byram's I = H w R with R the rate the front came into the cell at."""
        self.residence_time_s = spec.residence_time_s
        self.ambient_k = spec.ambient_temperature_k
        self._flame_k = FLAME_MIN_K + (FLAME_MAX_K - FLAME_MIN_K) * (
            1.0 - np.exp(-self.intensity_grid_kw_m / FLAME_REF_KW_M)
        )
        # plain lists for the per-point queries (a list index beats a numpy scalar read)
        self._arrival_rows: list[list[float]] = _rows(arrival)
        self._intensity_rows: list[list[float]] = _rows(self.intensity_grid_kw_m)
        self._flame_k_rows: list[list[float]] = _rows(self._flame_k)
        self._flame_s_rows: list[list[float]] = _rows(self._flame_s)
        self._base_state = np.where(fuel >= 0, UNBURNED, NON_FUEL_STATE).astype(np.int8)
        self._head_nominal = self._nominal_head(spec, scenario)

    # --- construction --------------------------------------------------------------------

    @staticmethod
    def _rasterise_fuel(
        spec: FireSpec,
        scenario: Scenario,
        n_grid: NDArray[np.float64],
        e_grid: NDArray[np.float64],
        names: list[str],
    ) -> NDArray[np.int8]:
        """Fuel model per cell centre: default, then canopy, then the fuel areas in order,
        then buildings (never fuel)."""

        def code(name: str) -> int:
            return -1 if name == NON_FUEL else names.index(name)

        fuel = np.full(n_grid.shape, code(spec.default_fuel), dtype=np.int8)
        layers = [
            (o.polygon_ne_m, spec.canopy_fuel) for o in scenario.obstacles if o.kind == "canopy"
        ]
        layers += [(a.polygon_ne_m, a.model) for a in spec.fuels]
        layers += [(o.polygon_ne_m, NON_FUEL) for o in scenario.obstacles if o.kind == "building"]
        for poly, name in layers:
            inside = shapely.contains_xy(Polygon(poly), n_grid, e_grid)
            fuel[inside] = code(name)
        return fuel

    @staticmethod
    def _slope(
        scenario: Scenario, n_grid: NDArray[np.float64], e_grid: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """tan^2 of the slope and the upslope bearing per cell (flat terrain: zero)."""
        if scenario.terrain.grid is None or n_grid.shape[0] < 2 or n_grid.shape[1] < 2:
            return np.zeros(n_grid.shape), np.zeros(n_grid.shape)
        world = World(scenario)
        h = np.array(
            [
                [world.terrain_height_m(n, e) for n, e in zip(rn, re, strict=True)]
                for rn, re in zip(n_grid.tolist(), e_grid.tolist(), strict=True)
            ]
        )
        c = float(n_grid[1, 0] - n_grid[0, 0])
        dh_dn, dh_de = np.gradient(h, c)
        return dh_dn**2 + dh_de**2, np.arctan2(dh_de, dh_dn)

    def _ignition_cells(self, spec: FireSpec) -> dict[int, float]:
        """Flat cell index (row * cols + col) -> earliest ignition time there, s; an
        ignition on ground that cannot burn is a scenario error."""
        start: dict[int, float] = {}
        for k, ign in enumerate(spec.ignitions):
            i, j = self._cell_index(ign.ne_m[0], ign.ne_m[1])
            if not self.burnable[i, j]:
                raise ScenarioError(
                    f"fire.ignitions[{k}].ne_m: {list(ign.ne_m)} is on ground that cannot burn"
                )
            cell = i * self.n_cols + j
            start[cell] = min(start.get(cell, math.inf), ign.time_s)
        return start

    def _nominal_head(self, spec: FireSpec, scenario: Scenario) -> float:
        """Head rate of the first ignition's fuel on flat ground, mean fuel load."""
        if not spec.ignitions:
            return 0.0
        i, j = self._cell_index(*spec.ignitions[0].ne_m)
        k = int(self.fuel_index[i, j])
        if k < 0:
            return 0.0
        name = list(FUEL_MODELS)[k]
        return nominal_rates(name, spec.dead_fuel_moisture, scenario.wind.speed_m_s).head_m_s

    # --- queries -------------------------------------------------------------------------

    @property
    def head_rate_m_s(self) -> float:
        """Head rate of spread at the first ignition (its fuel, flat ground, mean load)."""
        return self._head_nominal

    def _cell_index(self, n_m: float, e_m: float) -> tuple[int, int]:
        i = math.floor((n_m - self.origin_ne_m[0]) / self.cell_m)
        j = math.floor((e_m - self.origin_ne_m[1]) / self.cell_m)
        return min(max(i, 0), self.n_rows - 1), min(max(j, 0), self.n_cols - 1)

    def cell_of(self, n_m: float, e_m: float) -> tuple[int, int] | None:
        """(row, column) of the cell holding a point, None outside the grid."""
        i = math.floor((n_m - self.origin_ne_m[0]) / self.cell_m)
        j = math.floor((e_m - self.origin_ne_m[1]) / self.cell_m)
        if 0 <= i < self.n_rows and 0 <= j < self.n_cols:
            return i, j
        return None

    def cell_center_ne_m(self, row: int, col: int) -> tuple[float, float]:
        return (
            self.origin_ne_m[0] + (row + 0.5) * self.cell_m,
            self.origin_ne_m[1] + (col + 0.5) * self.cell_m,
        )

    def rates_at(self, n_m: float, e_m: float) -> SpreadRates | None:
        """The spread ellipse of the cell at a point (None: outside or cannot burn)."""
        c = self.cell_of(n_m, e_m)
        if c is None or not self.burnable[c]:
            return None
        ecc = float(self._ecc[c])
        lb = 1.0 / math.sqrt(1.0 - ecc * ecc)
        return ellipse_rates(float(self.head_rate_grid_m_s[c]), ecc, float(self._bearing[c]), lb)

    def arrival_time_s(self, n_m: float, e_m: float) -> float:
        c = self.cell_of(n_m, e_m)
        return math.inf if c is None else self._arrival_rows[c[0]][c[1]]

    def is_burning(self, n_m: float, e_m: float, t_s: float) -> bool:
        c = self.cell_of(n_m, e_m)
        if c is None:
            return False
        a = self._arrival_rows[c[0]][c[1]]
        return a <= t_s < a + self.residence_time_s

    def intensity_kw_m(self, n_m: float, e_m: float, t_s: float) -> float:
        """Byram intensity of the cell while it burns, 0 otherwise."""
        c = self.cell_of(n_m, e_m)
        if c is None:
            return 0.0
        a = self._arrival_rows[c[0]][c[1]]
        if a <= t_s < a + self.residence_time_s:
            return self._intensity_rows[c[0]][c[1]]
        return 0.0

    def temperature_k(self, n_m: float, e_m: float, t_s: float) -> float:
        """Apparent brightness temperature of the ground at a point.

        Flaming for the fuel's flame residence time (600..1000 K with intensity), then
        decaying with that time constant toward 500 K smouldering until the residence time
        ends; ambient before the front and after burn-out."""
        c = self.cell_of(n_m, e_m)
        if c is None:
            return self.ambient_k
        i, j = c
        age = t_s - self._arrival_rows[i][j]
        if not 0.0 <= age < self.residence_time_s:
            return self.ambient_k
        flame = self._flame_k_rows[i][j]
        tf = self._flame_s_rows[i][j]
        if age < tf:
            return flame
        return SMOULDER_K + (flame - SMOULDER_K) * math.exp(-(age - tf) / tf)

    def temperature_grid_k(self, t_s: float) -> NDArray[np.float64]:
        """temperature_k for every cell at once."""
        with np.errstate(invalid="ignore"):
            age = t_s - self.arrival_s
            burning = (age >= 0.0) & (age < self.residence_time_s)
            tf = np.where(self._flame_s > 0.0, self._flame_s, 1.0)
            decay = SMOULDER_K + (self._flame_k - SMOULDER_K) * np.exp(
                -np.maximum(age - tf, 0.0) / tf
            )
        return np.where(burning, np.where(age < tf, self._flame_k, decay), self.ambient_k)

    @property
    def cell_size_m(self) -> float:
        return self.cell_m

    def burning_cells_in(
        self, n_min_m: float, n_max_m: float, e_min_m: float, e_max_m: float, t_s: float
    ) -> NDArray[np.float64]:
        """(k, 4) rows (n_m, e_m, intensity_kw_m, temperature_k) of the cells burning at
        ``t_s`` whose centres lie in the box: what the thermal camera looks at
        (sim/thermal_camera.FireField). Only the box's sub-grid is touched."""
        c = self.cell_m
        r0 = max(0, math.ceil((n_min_m - self.origin_ne_m[0]) / c - 0.5))
        r1 = min(self.n_rows, math.floor((n_max_m - self.origin_ne_m[0]) / c - 0.5) + 1)
        c0 = max(0, math.ceil((e_min_m - self.origin_ne_m[1]) / c - 0.5))
        c1 = min(self.n_cols, math.floor((e_max_m - self.origin_ne_m[1]) / c - 0.5) + 1)
        if r0 >= r1 or c0 >= c1:
            return np.zeros((0, 4))
        age = t_s - self.arrival_s[r0:r1, c0:c1]
        with np.errstate(invalid="ignore"):
            rows, cols = np.nonzero((age >= 0.0) & (age < self.residence_time_s))
        if rows.size == 0:
            return np.zeros((0, 4))
        a = age[rows, cols]
        rows = rows + r0
        cols = cols + c0
        flame = self._flame_k[rows, cols]
        tf = np.where(self._flame_s[rows, cols] > 0.0, self._flame_s[rows, cols], 1.0)
        temp = np.where(
            a < tf, flame, SMOULDER_K + (flame - SMOULDER_K) * np.exp(-np.maximum(a - tf, 0) / tf)
        )
        return np.column_stack(
            (self.north_m[rows], self.east_m[cols], self.intensity_grid_kw_m[rows, cols], temp)
        )

    def state_at(self, t_s: float) -> NDArray[np.int8]:
        """NON_FUEL_STATE / UNBURNED / BURNING / BURNED per cell (rows north, columns east)."""
        s = self._base_state.copy()
        s[self.arrival_s <= t_s] = BURNING
        s[self.arrival_s + self.residence_time_s <= t_s] = BURNED
        return s

    def burned_area_m2(self, t_s: float) -> float:
        """Area the front has passed over (burning or burned) by ``t_s``."""
        return float(np.count_nonzero(self.arrival_s <= t_s)) * self.cell_m * self.cell_m

    def _contours(self) -> Any:
        """Arrival times padded with a never-burning border, so every contour closes."""
        big = 1e12
        z = np.full((self.n_rows + 2, self.n_cols + 2), big)
        z[1:-1, 1:-1] = np.where(np.isfinite(self.arrival_s), self.arrival_s, big)
        c = self.cell_m
        y = np.concatenate(([self.north_m[0] - c], self.north_m, [self.north_m[-1] + c]))
        x = np.concatenate(([self.east_m[0] - c], self.east_m, [self.east_m[-1] + c]))
        gen = contour_generator(
            x, y, z, line_type=LineType.Separate, fill_type=FillType.OuterOffset
        )
        return gen

    def front_polyline(self, t_s: float) -> list[NDArray[np.float64]]:
        """The fire line at ``t_s``: closed (k, 2) arrays of (north, east) metres, the level
        set arrival == t_s interpolated between cell centres (stopped edges included)."""
        if not np.any(self.arrival_s <= t_s):
            return []
        gen = self._contours()
        lines = gen.lines(t_s)
        return [np.ascontiguousarray(seg[:, ::-1]) for seg in lines if len(seg) >= 2]

    def perimeter(self, t_s: float) -> MultiPolygon:
        """The area the fire has reached by ``t_s`` (x = north, y = east, like the zones)."""
        if not np.any(self.arrival_s <= t_s):
            return MultiPolygon()
        gen = self._contours()
        points, offsets = gen.filled(-1.0, t_s)
        polys = []
        for pts, off in zip(points, offsets, strict=True):
            rings = [pts[off[k] : off[k + 1], ::-1] for k in range(len(off) - 1)]
            polys.append(Polygon(rings[0], rings[1:]))
        return MultiPolygon(polys)
